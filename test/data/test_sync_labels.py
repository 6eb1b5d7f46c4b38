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

"""Sync and label sign on hand-placed poses (docs/conventions.md, angles and signs)."""

import math

import bagkit
from fuzzy_yaw_ros.data.recording import extract_samples, RecordingConfig
from fuzzy_yaw_ros.data.sync import (AFTER_POSES, BEFORE_POSES, INVALID_POSE, POSE_GAP, PoseTrack,
                                     slerp, wrap_to_180, yaw_label, yaw_of_quaternion)
from fuzzy_yaw_ros.errors import DataFileError
import numpy as np
import pytest


def _extract(tmp_path, msgs, storage='mcap', **cfg):
    bag = bagkit.write_bag(tmp_path / f'bag_{storage}', msgs, storage=storage)
    return extract_samples([bag], RecordingConfig(**cfg), progress=False)


def test_wrap_and_quaternion_yaw():
    assert wrap_to_180(190.0) == pytest.approx(-170.0)
    assert wrap_to_180(-180.0) == pytest.approx(-180.0)
    q = (0.0, 0.0, math.sin(0.35), math.cos(0.35))
    assert yaw_of_quaternion(*q) == pytest.approx(0.7)


def test_label_sign_target_right_is_positive():
    # UAV at the origin facing +x; UGV ahead and to the right (negative y).
    q0 = (0.0, 0.0, 0.0, 1.0)
    assert yaw_label((0, 0), q0, (3.0, -1.0)) == pytest.approx(math.degrees(math.atan2(1, 3)))
    assert yaw_label((0, 0), q0, (3.0, 1.0)) < 0


def test_label_with_heading_and_camera_offset():
    psi = math.radians(90.0)  # facing world +y
    q = (0.0, 0.0, math.sin(psi / 2), math.cos(psi / 2))
    # Target at world (+1, +5): ahead and to the right of a UAV facing +y.
    right = yaw_label((0, 0), q, (1.0, 5.0))
    assert right == pytest.approx(math.degrees(math.atan2(1, 5)))
    # A camera turned 10 deg left (CCW) sees the target 10 deg further right.
    assert yaw_label((0, 0), q, (1.0, 5.0), camera_yaw_offset_deg=10.0) == \
        pytest.approx(right + 10.0)
    # paper mode: the world bearing, whatever the heading.
    assert yaw_label((0, 0), q, (1.0, 5.0), mode='paper') == \
        pytest.approx(math.degrees(math.atan2(5, 1)))


def test_slerp_halfway():
    a = (0.0, 0.0, 0.0, 1.0)
    b = (0.0, 0.0, math.sin(math.radians(45)), math.cos(math.radians(45)))
    assert yaw_of_quaternion(*slerp(a, b, 0.5)) == pytest.approx(math.radians(45))


def test_pose_track_interpolation_and_gaps():
    tr = PoseTrack('/p', max_gap_ns=50_000_000)
    q = (0.0, 0.0, 0.0, 1.0)
    tr.push(0, (0.0, 0.0, 0.0) + q)
    tr.push(10_000_000, (1.0, 2.0, 0.0) + q)
    tr.push(200_000_000, (5.0, 2.0, 0.0) + q)
    (pos, _), reason = tr.interpolate(5_000_000)
    assert reason is None and pos[:2] == pytest.approx((0.5, 1.0))
    assert tr.interpolate(-1) == (None, BEFORE_POSES)
    assert tr.interpolate(300_000_000) == (None, AFTER_POSES)
    assert tr.interpolate(100_000_000) == (None, POSE_GAP)
    assert tr.push(150_000_000, (0.0,) * 7) == 'backwards'
    assert tr.push(200_000_000, (0.0,) * 7) == 'duplicate'


@pytest.mark.parametrize('pose_kind', ['pose', 'transform'])
def test_bag_labels_right_positive_heading_and_offset(tmp_path, pose_kind):
    psi = math.radians(30.0)
    # UGV 4 m ahead along the heading, then 1 m to the right of it.
    ahead = (4 * math.cos(psi), 4 * math.sin(psi))
    right = (math.sin(psi), -math.cos(psi))
    ugv = (ahead[0] + right[0], ahead[1] + right[1])
    msgs = bagkit.scene(seconds=1.0, uav=(0.0, 0.0, psi), ugv=ugv, pose_kind=pose_kind)
    samples, summary = _extract(tmp_path, msgs)
    expected = math.degrees(math.atan2(1, 4))
    assert len(samples) == 29 and summary.used == 29
    assert np.allclose(samples.yaw_deg, expected)
    samples, _ = _extract(tmp_path / 'b', msgs, camera_yaw_offset_deg=-5.0)
    assert np.allclose(samples.yaw_deg, expected - 5.0)
    samples, _ = _extract(tmp_path / 'c', msgs, label_mode='paper')
    assert np.allclose(samples.yaw_deg, math.degrees(math.atan2(ugv[1], ugv[0])))
    if pose_kind == 'transform':
        assert summary.bags[0].types['uav'] == bagkit.TRANSFORM


def test_sync_at_header_stamp_not_receive_time(tmp_path):
    # The UGV moves +1 m/s in y (to the left); detections arrive 200 ms late.
    msgs = bagkit.scene(seconds=2.0, ugv=(4.0, 0.0), ugv_velocity=(0.0, 1.0),
                        latency_ns=200_000_000)
    samples, _ = _extract(tmp_path, msgs)
    t = (samples.stamp_ns - bagkit.T0) / 1e9
    assert np.allclose(samples.yaw_deg, -np.degrees(np.arctan2(t, 4.0)), atol=1e-9)
    assert np.allclose(samples.stamp, samples.stamp_ns / 1e9)


def test_multi_detection_frame_picks_class_then_score(tmp_path):
    boxes = [('person', 0.99, 100.0, 240.0, 40.0, 80.0),
             ('ugv', 0.60, 200.0, 240.0, 60.0, 40.0),
             ('ugv', 0.80, 500.0, 240.0, 80.0, 60.0),
             (None, 0.0, 300.0, 240.0, 10.0, 10.0)]
    samples, summary = _extract(tmp_path, bagkit.scene(seconds=0.5, boxes=boxes))
    assert np.allclose(samples.boxes[0], [460.0, 210.0, 540.0, 270.0])
    assert summary.bags[0].choices['frames_with_several_candidates'] == len(samples)
    samples, _ = _extract(tmp_path / 'b', bagkit.scene(seconds=0.5, boxes=boxes), class_id='')
    assert np.allclose(samples.boxes[0], [80.0, 200.0, 120.0, 280.0])  # any class: the person
    # No ugv reaches 0.95: every frame is dropped as low_score -> nothing usable.
    with pytest.raises(DataFileError, match='low_score'):
        _extract(tmp_path / 'c', bagkit.scene(seconds=0.5, boxes=boxes[:3]),
                 min_score=0.95)


def test_drops_counted_gap_and_outside(tmp_path):
    msgs = bagkit.scene(seconds=2.0)
    t_hole0, t_hole1 = bagkit.T0 + 800_000_000, bagkit.T0 + 1_000_000_000
    msgs = [m for m in msgs if not (m[0] == '/vicon/ugv/ugv'
                                    and t_hole0 < m[1] - 3_000_000 < t_hole1)]
    # A detection before the poses begin.
    msgs.append(('/detections', bagkit.T0 - 400_000_000 + 1,
                 bagkit.detection_array(bagkit.T0 - 500_000_000,
                                        [('ugv', 0.9, 400.0, 240.0, 80.0, 60.0)])))
    msgs.sort(key=lambda m: m[1])
    samples, summary = _extract(tmp_path, msgs, max_gap=0.05, image_size=(640, 480))
    dropped = summary.bags[0].dropped
    assert dropped[BEFORE_POSES] == 1, dropped
    assert dropped[POSE_GAP] >= 4
    assert summary.bags[0].detection_frames == len(samples) + sum(dropped.values())


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_pose_without_a_unit_quaternion_labels_nothing(tmp_path, storage):
    """
    An all-zero pose (an occluded VICON subject.

    What a salvaged, zero-padded message decodes to) must not become a label: the fuzzing found a
    salvaged sqlite3 bag labelling a frame 3.2 deg instead of 18.4 from one such pose.
    """
    msgs = bagkit.scene(seconds=1.0)
    zeroed = [i for i, m in enumerate(msgs) if m[0] == '/vicon/ugv/ugv'][50]
    topic, t_log, pose = msgs[zeroed]
    pose.pose.position.y = pose.pose.position.z = 0.0
    pose.pose.orientation.x = pose.pose.orientation.y = pose.pose.orientation.z = 0.0
    pose.pose.orientation.w = 0.0
    good, _ = _extract(tmp_path / 'good', bagkit.scene(seconds=1.0), storage,
                       image_size=(640, 480))
    samples, summary = _extract(tmp_path, msgs, storage, image_size=(640, 480))
    dropped = summary.bags[0].dropped
    assert dropped == {INVALID_POSE: 1}, dropped
    assert len(samples) == len(good) - 1
    assert np.allclose(samples.yaw_deg, good.yaw_deg[0], atol=1e-9)  # a static scene
