# Copyright 2026 fuzzy_yaw_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Which topic of a recording plays which role (detections, poses, CameraInfo, /tf_static)."""

from .config import RecordingConfig
from ..bag import Bag, CAMERA_INFO, POSE_STAMPED, TF_MESSAGE, TRANSFORM_STAMPED
from ...detection_types import BY_MSGTYPE, msgtypes_text
from ...errors import DataFileError

POSE_TYPES = (POSE_STAMPED, TRANSFORM_STAMPED)
DETECTION_TYPES = tuple(BY_MSGTYPE)  # every type of the registry (detection_types.py)


def resolve_topics(bag: Bag, config: RecordingConfig) -> dict[str, tuple[str, str]]:
    """{role: (topic, msgtype)} for this bag or DataFileError listing what it has."""
    topics = {t.name: t for t in bag.topics()}
    roles: dict[str, tuple[str, str]] = {}
    missing: list[str] = []
    wrong: list[str] = []
    for name in (config.detections_topic, config.roi_topic):
        if name and name in topics:
            if topics[name].msgtype in DETECTION_TYPES:
                roles['detections'] = (name, topics[name].msgtype)
                break
            wrong.append(f'{name} has type {topics[name].msgtype}, expected '
                         f'{" or ".join(DETECTION_TYPES)}')
    else:
        if not wrong:
            missing.append(f'{config.detections_topic} ({msgtypes_text(True)}) or '
                           f'{config.roi_topic} ({msgtypes_text(False)})')
    for role, name in (('uav', config.uav_pose_topic), ('ugv', config.ugv_pose_topic)):
        if name not in topics:
            missing.append(f'{name} ({POSE_STAMPED} or {TRANSFORM_STAMPED})')
        elif topics[name].msgtype not in POSE_TYPES:
            wrong.append(f'{name} has type {topics[name].msgtype}, expected {POSE_STAMPED} '
                         f'or {TRANSFORM_STAMPED}')
        else:
            roles[role] = (name, topics[name].msgtype)
    cam = config.camera_info_topic
    if config.image_size is None:
        if cam not in topics:
            missing.append(f'{cam} ({CAMERA_INFO}) or --image-size W H')
        elif topics[cam].msgtype != CAMERA_INFO:
            wrong.append(f'{cam} has type {topics[cam].msgtype}, expected {CAMERA_INFO}')
        else:
            roles['camera_info'] = (cam, CAMERA_INFO)
    tf = config.tf_static_topic
    if 'camera_info' in roles and tf and tf in topics:  # optional: the camera mount
        if topics[tf].msgtype == TF_MESSAGE:
            roles['tf_static'] = (tf, TF_MESSAGE)
        elif config.camera_pitch_deg is None:
            wrong.append(f'{tf} has type {topics[tf].msgtype}, expected {TF_MESSAGE} '
                         f'(or give --camera-pitch DEG)')
    problems = []
    if missing:
        problems.append('required topic missing: ' + '; '.join(missing))
    if wrong:
        problems.append('wrong topic type: ' + '; '.join(wrong))
    if problems:  # (names and types from a damaged bag may hold line breaks)
        text = f'{"; ".join(problems)}; the bag has: {bag.describe_topics()}'
        raise DataFileError(f'{bag.name}: ' + text.replace('\r', '\\r').replace('\n', '\\n'))
    return roles
