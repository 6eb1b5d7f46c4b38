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

"""The live node's one-box attitude path (core.camera.attitude_features_one) is training's."""

import math

from fuzzy_yaw_ros.core.camera import (BEYOND_NADIR, camera_features_checked, CameraModel,
                                       distort_points, pinhole_bearing_one)
from fuzzy_yaw_ros.core.camera_one import attitude_features_one, camera_features_one
from fuzzy_yaw_ros.errors import InputError
import numpy as np
import pytest

PINHOLE = CameraModel(640, 480, 400.0, 400.0, 320.0, 240.0, (0.0,) * 5, 'plumb_bob', 20.0)
BARREL = CameraModel(640, 480, 300.0, 300.0, 330.0, 236.0, (-0.25, 0.06, 0.001, -0.001, 0.0),
                     'plumb_bob', 30.0)
# A camera rolled about its optical axis and yawed on the body (a side-looking mount).
MOUNTED = CameraModel(640, 480, 300.0, 300.0, 330.0, 236.0, (-0.25, 0.06, 0.001, -0.001, 0.0),
                      'plumb_bob', 25.0, 7.0, -35.0)


def _random_boxes(rng, n):
    """N random boxes 6-40 px wide, 0.7 as tall as wide, inside the 640x480 image."""
    x, y = rng.uniform(0, 600, n), rng.uniform(60, 420, n)
    w = rng.uniform(6, 40, n)
    return np.column_stack([x, y, x + w, y + 0.7 * w])


@pytest.mark.parametrize('camera', [PINHOLE, BARREL, MOUNTED],
                         ids=['pinhole', 'barrel', 'rolled_yawed'])
def test_one_box_with_attitude_equals_the_batch_features_with_a_platform_row(camera):
    rng = np.random.default_rng(4)
    n = 400
    boxes = _random_boxes(rng, n)
    att = np.column_stack([rng.uniform(-8, 8, n), rng.uniform(-8, 8, n)])
    platform = np.column_stack([att, np.full((n, 4), np.nan)])
    batch, reasons = camera_features_checked(boxes, camera, platform)
    compared = 0
    for box, (roll, pitch), want, why in zip(boxes, att, batch, reasons):
        if why:
            with pytest.raises(InputError) as err:
                attitude_features_one(*box, camera, roll, pitch)
            assert err.value.reason == why
            continue
        got = attitude_features_one(*box, camera, roll, pitch)
        assert got == pytest.approx(tuple(want), rel=1e-9, abs=1e-9)
        compared += 1
    assert compared > 300


@pytest.mark.parametrize('camera', [PINHOLE, BARREL, MOUNTED],
                         ids=['pinhole', 'barrel', 'rolled_yawed'])
def test_one_box_with_the_lever_arm_and_height_equals_the_batch_features(camera):
    """The full platform row (attitude, camera offset, height): the node's path is training's."""
    rng = np.random.default_rng(7)
    n = 400
    boxes = _random_boxes(rng, n)
    platform = np.column_stack([rng.uniform(-8, 8, (n, 2)), rng.uniform(-0.3, 0.3, (n, 3)),
                                rng.uniform(1.0, 2.6, n)])
    batch, reasons = camera_features_checked(boxes, camera, platform)
    attitude_only = np.column_stack([platform[:, :2], np.full((n, 4), np.nan)])
    level, _ = camera_features_checked(boxes, camera, attitude_only)
    compared = moved = 0
    for box, row, want, own, why in zip(boxes, platform, batch, level, reasons):
        if why:
            continue
        roll, pitch, cx, cy, cz, z = row
        got = attitude_features_one(*box, camera, roll, pitch, (cx, cy, cz), z)
        assert got == pytest.approx(tuple(want), rel=1e-12, abs=1e-12)
        moved += abs(want[0] - own[0]) > 0.05     # the lever arm moves the bearing
        compared += 1
    assert compared > 300 and moved > 100


def test_a_level_airframe_gives_the_pitch_only_features():
    for box in ((100, 200, 160, 260), (300, 180, 380, 300), (500, 220, 560, 250)):
        for camera in (PINHOLE, BARREL, MOUNTED):
            assert attitude_features_one(*box, camera, 0.0, 0.0) == pytest.approx(
                camera_features_one(*box, camera), rel=1e-12, abs=1e-12)


def test_airframe_pitch_adds_to_the_mount_pitch_and_can_pass_nadir():
    box = (300, 400, 340, 430)
    assert attitude_features_one(*box, PINHOLE, 0.0, 15.0) == pytest.approx(
        camera_features_one(*box, PINHOLE.with_pitch(35.0)), rel=1e-12, abs=1e-12)
    with pytest.raises(InputError) as err:
        attitude_features_one(*box, PINHOLE, 0.0, 75.0)
    assert err.value.reason == BEYOND_NADIR


def _rzyx(yaw, pitch, roll):
    """Return Rz(yaw) Ry(pitch) Rx(roll) (degrees; FLU, positive pitch = nose down)."""
    (cy, sy), (cp, sp), (cr, sr) = ((math.cos(math.radians(a)), math.sin(math.radians(a)))
                                    for a in (yaw, pitch, roll))
    return (np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
            @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
            @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]]))


@pytest.mark.parametrize('lens', [(0.0,) * 5, (-0.25, 0.06, 0.001, -0.001, 0.0)],
                         ids=['pinhole', 'barrel'])
def test_a_rolled_and_yawed_mount_on_a_tilted_airframe_gives_the_true_bearing(lens):
    """
    Exact geometry: a ground point seen through a mount Rz(yaw) Ry(pitch) Rx(roll).

    The bearing (positive right) from the body origin, relative to the camera's heading
    (the labels' reference with --camera-yaw-offset = the mount's yaw), batch and one box.
    """
    rng = np.random.default_rng(11)
    offset, height = np.array([0.12, 0.05, -0.04]), 2.0
    for _ in range(40):
        m_pitch, m_roll, m_yaw = rng.uniform(20, 35), rng.uniform(-20, 20), rng.uniform(-90, 90)
        roll, pitch = rng.uniform(-5, 5, 2)
        cam = CameraModel(640, 480, 400.0, 400.0, 320.0, 240.0, lens, 'plumb_bob', m_pitch,
                          m_roll, m_yaw)
        x, y = rng.uniform(-0.2, 0.2), rng.uniform(-0.12, 0.12)     # the centre's ray
        body = _rzyx(0.0, pitch, roll)                              # body -> heading-level
        ray = body @ _rzyx(m_yaw, m_pitch, m_roll) @ np.array([1.0, -x, -y])
        origin = body @ offset + np.array([0.0, 0.0, height])
        ground = origin + (0.125 - origin[2]) / ray[2] * ray        # the target centre's height
        truth = m_yaw - math.degrees(math.atan2(ground[1], ground[0]))
        own = m_yaw - math.degrees(math.atan2(ray[1], ray[0]))      # the camera's own bearing
        u, v = distort_points([[x, y]], cam)[0]
        box = (u - 0.5, v - 0.5, u + 0.5, v + 0.5)
        row = np.array([[roll, pitch, *offset, height]])
        batch, _ = camera_features_checked(np.array([box]), cam, row)
        assert batch[0, 0] == pytest.approx(truth, abs=1e-8)
        assert attitude_features_one(*box, cam, roll, pitch, tuple(offset), height)[0] == \
            pytest.approx(truth, abs=1e-8)
        assert attitude_features_one(*box, cam, roll, pitch)[0] == pytest.approx(own, abs=1e-8)
        assert abs(truth - camera_features_checked(np.array([box]), cam.with_mount(
            m_pitch), row)[0][0, 0]) > 0.05                     # ignoring roll and yaw: off


def test_a_mount_roll_on_a_level_airframe_is_turned_out_of_the_rays():
    """Without attitude: the one-box paths equal the batch, and the bearing is the true one."""
    cam = CameraModel(640, 480, 400.0, 400.0, 320.0, 240.0, (), 'plumb_bob', 25.0, 12.0)
    rng = np.random.default_rng(5)
    for x, y in rng.uniform(-0.3, 0.3, (30, 2)):
        ray = _rzyx(0.0, 25.0, 12.0) @ np.array([1.0, -x, -y])
        u, v = 320.0 + 400.0 * x, 240.0 + 400.0 * y
        box = (u - 10.0, v - 8.0, u + 10.0, v + 8.0)
        want = -math.degrees(math.atan2(ray[1], ray[0]))
        batch, _ = camera_features_checked(np.array([box]), cam)
        assert batch[0, 0] == pytest.approx(want, abs=1e-9)
        assert camera_features_one(*box, cam) == pytest.approx(tuple(batch[0]), abs=1e-12)
        assert pinhole_bearing_one(u, v, cam) == pytest.approx(want, abs=1e-9)
    level = cam.with_mount(25.0)
    assert camera_features_one(*box, level)[0] != pytest.approx(want, abs=1e-3)


def test_roll_and_yaw_are_recorded_only_when_the_mount_has_them():
    """Model files of a level, straight-ahead mount stay as they were; a turned one keeps both."""
    assert 'roll_deg' not in PINHOLE.to_dict() and 'yaw_deg' not in PINHOLE.to_dict()
    assert CameraModel.from_dict(MOUNTED.to_dict()) == MOUNTED
    assert (MOUNTED.to_dict()['roll_deg'], MOUNTED.to_dict()['yaw_deg']) == (7.0, -35.0)
    assert MOUNTED.describe().endswith('pitch 25 roll 7 yaw -35 deg')
    assert MOUNTED.with_pitch(10.0).yaw_deg == -35.0
    with pytest.raises(InputError, match='camera yaw must be within'):
        MOUNTED.with_mount(25.0, 0.0, 181.0)
