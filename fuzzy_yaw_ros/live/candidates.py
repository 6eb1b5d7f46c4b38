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

"""One frame's candidates to its target: every box guarded, then core.selection."""

import functools
from typing import Any, NamedTuple, Optional, Tuple

from ..core.features import box_features_one, OUTSIDE_TOLERANCE
from ..core.selection import Candidate, select_target
from ..errors import InputError

ALL_BOXES_INVALID = 'all_boxes_invalid'
# A box overhanging the image by more than OUTSIDE_TOLERANCE is clipped to it when at least
# this share of its area is inside (counted: clipped_boxes); one mostly outside is dropped.
MIN_INSIDE_FRACTION = 0.5


class TargetDecision(NamedTuple):
    """What one frame's candidates gave: the target's features, or why there is none."""

    features: Optional[Tuple[float, float, float, float]]  # c_x, c_y, area, aspect_ratio
    reason: Optional[str]       # why no target (None when there is one)
    rejected: list              # the guard reason of every rejected candidate
    box: Optional[Tuple[float, float, float, float]]       # the chosen box
    clipped: int                # boxes clipped to the image (partly outside)


# Per-frame constructors from one tuple: NamedTuple's own __new__ is a Python-level call
# that costs about as much as the rest of a record's use on the node's path.
_candidate = functools.partial(tuple.__new__, Candidate)
_decision = functools.partial(tuple.__new__, TargetDecision)


def decide_target(candidates, width, height, class_id, min_score, policy,
                  previous_center=None):
    """Guard every candidate's box, then choose the target (core.selection)."""
    valid, feats, rejected, clipped = [], [], [], 0
    tol_x, tol_y = OUTSIDE_TOLERANCE * width, OUTSIDE_TOLERANCE * height
    for cand in candidates:
        x1, y1, x2, y2 = cand[2]
        if x1 < -tol_x or y1 < -tol_y or x2 > width + tol_x or y2 > height + tol_y:
            box = clip_box(cand[2], width, height)
            if box is not None:
                cand, clipped = _candidate((cand[0], cand[1], box)), clipped + 1
        try:
            f = box_features_one(*cand[2], width, height)
        except InputError as err:
            rejected.append(err.reason)
            continue
        valid.append(cand)
        feats.append(f)
    if candidates and not valid:
        return _decision((None, ALL_BOXES_INVALID, rejected, None, clipped))
    index, reason = select_target(valid, class_id, min_score, policy, previous_center)
    if index is None:
        return _decision((None, reason, rejected, None, clipped))
    return _decision((feats[index], None, rejected, valid[index][2], clipped))


def clip_box(box: Any, width: Any, height: Any) -> Any:
    """Return `box` clipped to the image, or None when less than half of it is inside."""
    x1, y1, x2, y2 = box
    cx1, cy1, cx2, cy2 = max(x1, 0.0), max(y1, 0.0), min(x2, float(width)), min(y2, float(height))
    area = (x2 - x1) * (y2 - y1)
    if not (cx2 > cx1 and cy2 > cy1 and area > 0):
        return None
    if (cx2 - cx1) * (cy2 - cy1) < MIN_INSIDE_FRACTION * area:
        return None
    return (cx1, cy1, cx2, cy2)
