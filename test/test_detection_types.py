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

"""The detection-type registry: every reader (node, replay, extract) takes every type in it."""

from pathlib import Path

from bagkit import DETECTIONS, quat_yaw, scene, write_bag
from fuzzy_yaw_ros import live
from fuzzy_yaw_ros.data.bag import GENERIC_EXTRACTORS
from fuzzy_yaw_ros.data.recording import extract_samples, RecordingConfig
from fuzzy_yaw_ros.data.recording.topics import DETECTION_TYPES
from fuzzy_yaw_ros.data.typestore import default_typestore
from fuzzy_yaw_ros.detection_types import BY_MSGTYPE, REGISTRY
from fuzzy_yaw_ros.msgtypes import YOLO_ARRAY
from fuzzy_yaw_ros.ros.replay_plan import NODE_DETECTION_TYPE
import numpy as np
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import StoragePlugin
from rosbags.typesys import get_types_from_msg, get_typestore, Stores

REPO = Path(__file__).resolve().parents[1]


def test_every_reader_takes_every_registered_type():
    assert set(live.DETECTION_MSGTYPES) == set(live.DETECTION_TYPES) == set(REGISTRY)
    assert set(live.DETECTION_MSGTYPES.values()) == set(BY_MSGTYPE) == set(DETECTION_TYPES)
    assert set(NODE_DETECTION_TYPE.values()) == set(REGISTRY)
    assert {t.msgtype for t in REGISTRY.values()} <= set(GENERIC_EXTRACTORS)
    assert YOLO_ARRAY in DETECTION_TYPES


def _yolo_store():
    store = get_typestore(Stores.ROS2_JAZZY)
    for msg in sorted((REPO / 'test/yolo_msgs_compat/msg').glob('*.msg')):
        store.register(get_types_from_msg(msg.read_text(), f'yolo_msgs/msg/{msg.stem}'))
    return store


def _as_yolo(store, msg):
    """Return a yolo_msgs DetectionArray with the boxes, classes, scores of a Detection2DArray."""
    T = store.types
    point = T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0)
    dets = []
    for det in msg.detections:
        hyp = det.results[0].hypothesis
        dets.append(T['yolo_msgs/msg/Detection'](
            class_id=0, class_name=hyp.class_id, score=hyp.score, id='',
            bbox=T['yolo_msgs/msg/BoundingBox2D'](
                center=T['yolo_msgs/msg/Pose2D'](
                    position=T['yolo_msgs/msg/Point2D'](x=det.bbox.center.position.x,
                                                        y=det.bbox.center.position.y),
                    theta=0.0),
                size=T['yolo_msgs/msg/Vector2'](x=det.bbox.size_x, y=det.bbox.size_y)),
            bbox3d=T['yolo_msgs/msg/BoundingBox3D'](
                center=T['geometry_msgs/msg/Pose'](position=point, orientation=quat_yaw(0.0)),
                size=T['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0), frame_id=''),
            mask=T['yolo_msgs/msg/Mask'](height=0, width=0, data=[]),
            keypoints=T['yolo_msgs/msg/KeyPoint2DArray'](data=[]),
            keypoints3d=T['yolo_msgs/msg/KeyPoint3DArray'](data=[], frame_id='')))
    return T[YOLO_ARRAY](header=msg.header, detections=dets)


def _write_yolo_bag(path, messages):
    """Write scene messages with every Detection2DArray as the equal yolo_msgs DetectionArray."""
    store = _yolo_store()
    default = default_typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        cons = {}
        for topic, log_ns, msg in messages:
            msgtype = YOLO_ARRAY if msg.__msgtype__ == DETECTIONS else msg.__msgtype__
            if topic not in cons:
                cons[topic] = writer.add_connection(topic, msgtype, typestore=store)
            if msgtype == YOLO_ARRAY:
                data = store.serialize_cdr(_as_yolo(store, msg), YOLO_ARRAY)
            else:
                data = default.serialize_cdr(msg, msgtype)
            writer.write(cons[topic], log_ns, data)
    return path


def test_extract_reads_yolo_ros_recordings_like_detection2d_array(tmp_path):
    boxes = (('ugv', 0.8, 400.0, 240.0, 80.0, 60.0), ('person', 0.9, 200.0, 250.0, 30.0, 70.0))
    messages = scene(seconds=2.0, ugv=(3.0, -1.0), boxes=boxes, ugv_velocity=(0.0, 0.5))
    plain = write_bag(tmp_path / 'plain', messages)
    yolo = _write_yolo_bag(tmp_path / 'yolo', messages)
    config = RecordingConfig()
    want, _ = extract_samples([plain], config, progress=False)
    got, summary = extract_samples([yolo], config, progress=False)
    assert summary.bags[0].types['detections'] == YOLO_ARRAY
    assert len(got) == len(want) > 50        # the ugv of every frame, never the person
    np.testing.assert_array_equal(got.features, want.features)
    np.testing.assert_array_equal(got.yaw_deg, want.yaw_deg)
    np.testing.assert_array_equal(got.stamp_ns, want.stamp_ns)
