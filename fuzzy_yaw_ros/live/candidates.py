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
Detection messages to candidates, and one frame's candidates to its target.

A candidate is core.selection's Candidate (class_id, score, box in pixels); every box is
guarded (core.features' reason codes) before the target is chosen (core.selection).
"""

import functools
from typing import NamedTuple, Optional, Tuple

from ..core.features import box_features_one
from ..core.selection import Candidate, select_target
from ..errors import InputError

ALL_BOXES_INVALID = 'all_boxes_invalid'


class TargetDecision(NamedTuple):
    """What one frame's candidates gave: the target's features, or why there is none."""

    features: Optional[Tuple[float, float, float, float]]  # c_x, c_y, area, aspect_ratio
    reason: Optional[str]       # why no target (None when there is one)
    rejected: list              # the guard reason of every rejected candidate
    box: Optional[Tuple[float, float, float, float]]       # the chosen box


# Per-frame constructors from one tuple: NamedTuple's own __new__ is a Python-level call
# that costs about as much as the rest of a record's use on the node's path.
_candidate = functools.partial(tuple.__new__, Candidate)
_decision = functools.partial(tuple.__new__, TargetDecision)


def candidates_from_detections(msg):
    """
    Make the candidates of a vision_msgs 4.x Detection2DArray message object.

    One candidate per hypothesis, as the recording reader makes them, so node
    and trainer choose the same target; a detection without results is one
    candidate of class '' and score 0.
    """
    out = []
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


def candidates_from_yolo(msg):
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


def candidates_from_roi(x_offset, y_offset, width, height, class_id):
    """One candidate from a RegionOfInterest: it carries no class, so it is the target's."""
    x1, y1 = float(x_offset), float(y_offset)
    return [_candidate((class_id, 1.0, (x1, y1, x1 + width, y1 + height)))]


def decide_target(candidates, width, height, class_id, min_score, policy,
                  previous_center=None):
    """Guard every candidate's box, then choose the target (core.selection)."""
    valid, feats, rejected = [], [], []
    for cand in candidates:
        try:
            f = box_features_one(*cand[2], width, height)
        except InputError as err:
            rejected.append(err.reason)
            continue
        valid.append(cand)
        feats.append(f)
    if candidates and not valid:
        return _decision((None, ALL_BOXES_INVALID, rejected, None))
    index, reason = select_target(valid, class_id, min_score, policy, previous_center)
    if index is None:
        return _decision((None, reason, rejected, None))
    return _decision((feats[index], None, rejected, valid[index][2]))
