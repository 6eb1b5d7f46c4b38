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
Which detection in a frame is the target: one rule for node and trainer.

Candidates (class_id, score, (x1, y1, x2, y2)) are filtered by class id ('' = any) and score,
then picked by policy; ties go to the earliest candidate.
"""

from collections.abc import Sequence
import functools
from typing import NamedTuple

POLICIES = ('highest_score', 'largest_area', 'nearest_previous')


class Candidate(NamedTuple):
    """One detection hypothesis: what select_target chooses among (a plain tuple fits too)."""

    class_id: str
    score: float
    box: tuple[float, float, float, float]  # x1, y1, x2, y2 in pixels


# Why a frame produced no target.
NO_DETECTIONS = 'no_detections'
WRONG_CLASS = 'wrong_class'
LOW_SCORE = 'low_score'


@functools.lru_cache(maxsize=16)
def class_ids(class_id: str) -> frozenset:
    """Return the classes 'ugv,car,truck' names (comma-separated; '' = any class: empty)."""
    return frozenset(part.strip() for part in class_id.split(',') if part.strip())


def select_target(candidates: Sequence[Candidate], class_id: str = 'ugv',
                  min_score: float = 0.0, policy: str = 'highest_score',
                  previous_center: tuple[float, float] | None = None,
                  ) -> tuple[int, None] | tuple[None, str]:
    """
    Return (index, None) of the chosen candidate or (None, reason).

    `class_id` is one class id or several, comma-separated ('' = any class).
    `nearest_previous` without a previous centre falls back to highest score.
    """
    if policy not in POLICIES:
        raise ValueError(f'unknown selection policy {policy!r}; expected one of {POLICIES}')
    if not candidates:
        return None, NO_DETECTIONS
    if policy == 'highest_score' or (policy == 'nearest_previous' and previous_center is None):
        return _highest_score(candidates, class_id, min_score)
    wanted = class_ids(class_id)
    of_class = [i for i, c in enumerate(candidates) if not wanted or c[0] in wanted]
    if not of_class:
        return None, WRONG_CLASS
    eligible = [i for i in of_class if candidates[i][1] >= min_score]
    if not eligible:
        return None, LOW_SCORE
    if policy == 'largest_area':
        return max(eligible, key=lambda i: (_area(candidates[i][2]), -i)), None
    assert previous_center is not None    # (the policy fell back above otherwise)
    px, py = previous_center
    return min(eligible, key=lambda i: (_dist2(candidates[i][2], px, py), i)), None


def _highest_score(candidates, class_id, min_score):
    """
    Return the default policy in one pass (the trainer calls it per frame).

    Same result as filtering by class, then score, then max by (score, -index).
    """
    best = best_score = None
    any_of_class = False
    wanted = class_ids(class_id)
    for i, cand in enumerate(candidates):
        if wanted and cand[0] not in wanted:
            continue
        any_of_class = True
        score = cand[1]
        if score >= min_score and (best is None or score > best_score):
            best, best_score = i, score
    if best is not None:
        return best, None
    return None, (LOW_SCORE if any_of_class else WRONG_CLASS)


def _area(box):
    x1, y1, x2, y2 = box
    return (x2 - x1) * (y2 - y1)


def _dist2(box, px, py):
    x1, y1, x2, y2 = box
    return ((x1 + x2) / 2 - px) ** 2 + ((y1 + y2) / 2 - py) ** 2
