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

"""Target choice shared by the node and the trainer."""

from fuzzy_yaw_ros.core.selection import LOW_SCORE, NO_DETECTIONS, select_target, WRONG_CLASS
import pytest

FRAME = [
    ('person', 0.99, (0, 0, 50, 100)),
    ('ugv', 0.70, (100, 100, 300, 200)),     # largest ugv
    ('ugv', 0.90, (400, 100, 450, 130)),     # best-scored ugv
    ('ugv', 0.20, (10, 300, 40, 320)),
]


def test_highest_score_of_the_configured_class():
    assert select_target(FRAME) == (2, None)


def test_largest_area_and_nearest_previous():
    assert select_target(FRAME, policy='largest_area') == (1, None)
    assert select_target(FRAME, policy='nearest_previous', previous_center=(30, 310)) == (3, None)
    assert select_target(FRAME, policy='nearest_previous', previous_center=(30, 310),
                         min_score=0.5) == (1, None)
    # no previous target yet: highest score
    assert select_target(FRAME, policy='nearest_previous') == (2, None)


def test_reasons_when_nothing_qualifies():
    assert select_target([]) == (None, NO_DETECTIONS)
    assert select_target(FRAME[:1]) == (None, WRONG_CLASS)
    assert select_target(FRAME, min_score=0.95) == (None, LOW_SCORE)
    assert select_target(FRAME, class_id='', min_score=0.95) == (0, None)


def test_ties_go_to_the_first():
    frame = [('ugv', 0.5, (0, 0, 10, 10)), ('ugv', 0.5, (20, 0, 30, 10))]
    assert select_target(frame) == (0, None)
    assert select_target(frame, policy='largest_area') == (0, None)


def test_unknown_policy():
    with pytest.raises(ValueError, match='unknown selection policy'):
        select_target(FRAME, policy='random')
