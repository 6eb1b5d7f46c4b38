"""Target choice shared by the node and the trainer."""

import pytest

from fuzzy_yaw_ros.core.selection import (LOW_SCORE, NO_DETECTIONS, WRONG_CLASS,
                                          select_target)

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
