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
One frame's candidates to its target (the message conversions: detection_types.py).

A candidate is core.selection's Candidate (class_id, score, box in pixels); every box is
guarded (core.features' reason codes) before the target is chosen (core.selection).
"""

import functools
from typing import NamedTuple, Optional, Tuple

from ..core.features import box_features_one
from ..core.selection import select_target
from ..errors import InputError

ALL_BOXES_INVALID = 'all_boxes_invalid'


class TargetDecision(NamedTuple):
    """What one frame's candidates gave: the target's features, or why there is none."""

    features: Optional[Tuple[float, float, float, float]]  # c_x, c_y, area, aspect_ratio
    reason: Optional[str]       # why no target (None when there is one)
    rejected: list              # the guard reason of every rejected candidate
    box: Optional[Tuple[float, float, float, float]]       # the chosen box


# Per-frame constructor from one tuple: NamedTuple's own __new__ is a Python-level call
# that costs about as much as the rest of a record's use on the node's path.
_decision = functools.partial(tuple.__new__, TargetDecision)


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
