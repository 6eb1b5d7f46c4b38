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

"""
The detection message types: one registry for the node, replay and the recording reader.

An entry maps the node's detection_type to its message type, input topic and candidates(msg)
(for rclpy and bag messages alike). Adding one: docs/architecture.md, detection message types.
"""

import functools
from typing import Any, Callable, NamedTuple

from .core.selection import Candidate
from .msgtypes import DETECTION_ARRAY, ROI, YOLO_ARRAY

DETECTIONS_TOPIC = 'detections'
ROI_TOPIC = 'detections/roi'

# Per-frame constructor from one tuple: NamedTuple's own __new__ is a Python-level call
# that costs about as much as the rest of a record's use on the node's path.
_candidate = functools.partial(tuple.__new__, Candidate)


def candidates_from_detections(msg: Any) -> list[Candidate]:
    """
    Make the candidates of a vision_msgs 4.x Detection2DArray message object.

    One candidate per hypothesis, as the recording reader makes them, so node
    and trainer choose the same target; a detection without results is one
    candidate of class '' and score 0.
    """
    out: list[Candidate] = []
    for det in msg.detections:
        b = det.bbox
        cx, cy = b.center.position.x, b.center.position.y
        hw, hh = b.size_x / 2.0, b.size_y / 2.0
        box = (cx - hw, cy - hh, cx + hw, cy + hh)
        if det.results:
            out.extend(_candidate((r.hypothesis.class_id, float(r.hypothesis.score), box))
                       for r in det.results)
        else:
            out.append(_candidate(('', 0.0, box)))
    return out


def candidates_from_yolo(msg: Any) -> list[Candidate]:
    """
    Make the candidates of a yolo_ros yolo_msgs DetectionArray message object.

    One candidate per detection; its class_name is the class id that
    target_class_id is matched against (yolo's class_id is a model index).
    """
    out = []
    for det in msg.detections:
        b = det.bbox
        cx, cy = b.center.position.x, b.center.position.y
        hw, hh = b.size.x / 2.0, b.size.y / 2.0
        out.append(_candidate((det.class_name, float(det.score),
                               (cx - hw, cy - hh, cx + hw, cy + hh))))
    return out


def candidates_from_roi(x_offset: int, y_offset: int, width: int, height: int,
                        class_id: str) -> list[Candidate]:
    """One candidate from a RegionOfInterest: it carries no class, so it is the target's."""
    x1, y1 = float(x_offset), float(y_offset)
    return [_candidate((class_id, 1.0, (x1, y1, x1 + width, y1 + height)))]


class DetectionType(NamedTuple):
    """One detection message type the package reads."""

    name: str           # the node's detection_type parameter value
    msgtype: str        # the ROS message type
    topic: str          # the node's input topic (relative: remap it)
    candidates: Callable | None  # message object -> [Candidate]; None: RegionOfInterest
    has_header: bool    # False: stamped by its receive time (RegionOfInterest)
    description: str    # for people: the detection_type parameter's text


REGISTRY = {t.name: t for t in (
    DetectionType('detection2d_array', DETECTION_ARRAY, DETECTIONS_TOPIC,
                  candidates_from_detections, True, 'vision_msgs Detection2DArray'),
    DetectionType('roi', ROI, ROI_TOPIC, None, False, 'sensor_msgs RegionOfInterest'),
    DetectionType('yolo', YOLO_ARRAY, DETECTIONS_TOPIC, candidates_from_yolo, True,
                  'yolo_ros yolo_msgs DetectionArray'),
)}
BY_MSGTYPE = {t.msgtype: t for t in REGISTRY.values()}
# detection_type -> the message type the node subscribes to.
DETECTION_MSGTYPES = {name: t.msgtype for name, t in REGISTRY.items()}


def detection_stamp_ns(msg: Any) -> int:
    """Return the header stamp (ns) of a detection message object that has a header."""
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def msgtypes_text(has_header: bool) -> str:
    """Return 'A or B': the message types with (or without) a header, for error lines."""
    return ' or '.join(t.msgtype for t in REGISTRY.values() if t.has_header == has_header)
