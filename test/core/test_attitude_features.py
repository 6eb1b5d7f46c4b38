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

from fuzzy_yaw_ros.core.camera import (attitude_features_one, BEYOND_NADIR,
                                       camera_features_checked, camera_features_one, CameraModel)
from fuzzy_yaw_ros.errors import InputError
import numpy as np
import pytest

PINHOLE = CameraModel(640, 480, 400.0, 400.0, 320.0, 240.0, (0.0,) * 5, 'plumb_bob', 20.0)
BARREL = CameraModel(640, 480, 300.0, 300.0, 330.0, 236.0, (-0.25, 0.06, 0.001, -0.001, 0.0),
                     'plumb_bob', 30.0)


def _random_boxes(rng, n):
    """N random boxes 6-40 px wide, 0.7 as tall as wide, inside the 640x480 image."""
    x, y = rng.uniform(0, 600, n), rng.uniform(60, 420, n)
    w = rng.uniform(6, 40, n)
    return np.column_stack([x, y, x + w, y + 0.7 * w])


@pytest.mark.parametrize('camera', [PINHOLE, BARREL], ids=['pinhole', 'barrel'])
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


@pytest.mark.parametrize('camera', [PINHOLE, BARREL], ids=['pinhole', 'barrel'])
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
        for camera in (PINHOLE, BARREL):
            assert attitude_features_one(*box, camera, 0.0, 0.0) == pytest.approx(
                camera_features_one(*box, camera), rel=1e-12, abs=1e-12)


def test_airframe_pitch_adds_to_the_mount_pitch_and_can_pass_nadir():
    box = (300, 400, 340, 430)
    assert attitude_features_one(*box, PINHOLE, 0.0, 15.0) == pytest.approx(
        camera_features_one(*box, PINHOLE.with_pitch(35.0)), rel=1e-12, abs=1e-12)
    with pytest.raises(InputError) as err:
        attitude_features_one(*box, PINHOLE, 0.0, 75.0)
    assert err.value.reason == BEYOND_NADIR
