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

"""What the fast decoders give, from deserialized messages (big-endian data, other definitions)."""

from collections.abc import Callable
from typing import Any

from .records import CameraInfoFields, Hypothesis, StampedPose, StaticTransform
from ...detection_types import BY_MSGTYPE
from ...msgtypes import (CAMERA_INFO, DETECTION_ARRAY, POSE_STAMPED, ROI, TF_MESSAGE,
                         TRANSFORM_STAMPED)


def _stamp_ns(header):
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def generic_pose(msg: Any) -> StampedPose:
    """(stamp_ns, x, y, z, qx, qy, qz, qw) of a PoseStamped or TransformStamped."""
    if hasattr(msg, 'transform'):
        p, q = msg.transform.translation, msg.transform.rotation
    else:
        p, q = msg.pose.position, msg.pose.orientation
    return (_stamp_ns(msg.header), p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def generic_camera_info(msg: Any) -> CameraInfoFields:
    """Return the CameraInfoFields of a deserialized CameraInfo."""
    return CameraInfoFields(_stamp_ns(msg.header), int(msg.width), int(msg.height),
                            str(msg.distortion_model), tuple(float(v) for v in msg.d),
                            tuple(float(v) for v in msg.k), str(msg.header.frame_id))


def generic_roi(msg: Any) -> tuple[int, int, int, int]:
    """(x_offset, y_offset, width, height) of a RegionOfInterest."""
    return int(msg.x_offset), int(msg.y_offset), int(msg.width), int(msg.height)


def generic_detection2d_array(msg: Any) -> tuple[int, list[Hypothesis]]:
    """(stamp_ns, candidates) of a Detection2DArray, vision_msgs 4.x or 3.x."""
    cands: list[Hypothesis] = []
    for det in msg.detections:
        center = det.bbox.center
        pos = getattr(center, 'position', center)  # vision_msgs 4.x vs 3.x
        cx, cy = float(pos.x), float(pos.y)
        sx, sy = float(det.bbox.size_x), float(det.bbox.size_y)
        box = (cx - sx / 2.0, cy - sy / 2.0, cx + sx / 2.0, cy + sy / 2.0)
        hyps = []
        for res in det.results:
            hyp = getattr(res, 'hypothesis', res)
            cls = getattr(hyp, 'class_id', getattr(hyp, 'id', ''))
            hyps.append((str(cls), float(hyp.score)))
        cands.extend((c, s, box) for c, s in hyps) if hyps else cands.append(('', 0.0, box))
    return _stamp_ns(msg.header), cands


def generic_tf_message(msg: Any) -> tuple[StaticTransform, ...]:
    """Return the StaticTransforms of a deserialized tf2_msgs/TFMessage, in message order."""
    out = []
    for tf in msg.transforms:
        p, q = tf.transform.translation, tf.transform.rotation
        out.append(StaticTransform(str(tf.header.frame_id), str(tf.child_frame_id),
                                   (float(p.x), float(p.y), float(p.z)),
                                   (float(q.x), float(q.y), float(q.z), float(q.w))))
    return tuple(out)


def _stamped_candidates(convert):
    def extract(msg):
        return _stamp_ns(msg.header), convert(msg)
    return extract


GENERIC_EXTRACTORS: dict[str, Callable[[Any], Any]] = {
    POSE_STAMPED: generic_pose,
    TRANSFORM_STAMPED: generic_pose,
    CAMERA_INFO: generic_camera_info,
    ROI: generic_roi,
    DETECTION_ARRAY: generic_detection2d_array,
    TF_MESSAGE: generic_tf_message,  # rare (latched, a few per bag): no fast decoder
}
# The other detection types of the registry: (header stamp, candidates) by their conversion.
GENERIC_EXTRACTORS.update({t.msgtype: _stamped_candidates(t.candidates)
                           for t in BY_MSGTYPE.values()
                           if t.candidates is not None and t.msgtype not in GENERIC_EXTRACTORS})
