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

"""Camera geometry: hand-computed bearings, lens round trips, scale-free features."""

import math
import subprocess
import sys

from fuzzy_yaw_ros.core.camera import (camera_features, camera_from_info, CameraModel,
                                       distort_points, level_coordinates, pinhole_bearing_deg,
                                       pinhole_bearing_one, undistort_points)
from fuzzy_yaw_ros.errors import InputError
import numpy as np
import pytest

PINHOLE = CameraModel(640, 480, 500.0, 500.0, 320.0, 240.0)
LENSES = (
    CameraModel(640, 480, 300.0, 302.0, 318.0, 243.0, (-0.28, 0.07, 0.001, -0.0015, -0.01),
                'plumb_bob', 20.0),
    CameraModel(1280, 720, 700.0, 700.0, 641.0, 359.0,
                (0.1, -0.05, 0.0005, 0.0002, 0.01, 0.02, -0.01, 0.005), 'rational_polynomial',
                10.0),
    CameraModel(800, 800, 280.0, 281.0, 400.0, 401.0, (0.05, -0.01, 0.002, -0.0005),
                'equidistant', 35.0),
)


def _box_around(u, v, half=2.0):
    return np.array([[u - half, v - half, u + half, v + half]])


def test_pinhole_bearing_matches_hand_computed_values():
    # x = (570 - 320) / 500 = 0.5: atan(0.5) level, atan2(0.5, cos 30) = 30 deg pitched.
    assert pinhole_bearing_deg(_box_around(570, 240), PINHOLE)[0] == pytest.approx(
        math.degrees(math.atan(0.5)), abs=1e-12)
    pitched = PINHOLE.with_pitch(30.0)
    got = pinhole_bearing_deg(_box_around(570, 240), pitched)[0]
    assert got == pytest.approx(30.0, abs=1e-12)
    # y = -0.2 (above the axis): forward = cos 30 + 0.2 sin 30.
    expected = math.degrees(math.atan2(0.5, math.cos(math.radians(30)) + 0.1))
    got = pinhole_bearing_deg(_box_around(570, 140), pitched)[0]
    assert got == pytest.approx(expected, abs=1e-12)
    # Left of the principal point is negative (model space: positive = right).
    assert pinhole_bearing_deg(_box_around(70, 240), PINHOLE)[0] == pytest.approx(
        -math.degrees(math.atan(0.5)), abs=1e-12)
    assert pinhole_bearing_one(570.0, 140.0, pitched) == pytest.approx(expected, abs=1e-12)


def test_pitch_brings_a_point_below_the_axis_to_the_level_frame():
    # A ray 30 deg below the axis of a camera pitched 30 deg down... is 60 deg down.
    y = math.tan(math.radians(30.0))
    xl, yl, forward = level_coordinates([[0.0, y]], 30.0)
    assert math.degrees(math.atan(yl[0])) == pytest.approx(60.0, abs=1e-12)
    assert xl[0] == 0.0 and forward[0] > 0


@pytest.mark.parametrize('camera', LENSES, ids=lambda c: c.distortion_model)
def test_distorted_lens_round_trip(camera):
    rng = np.random.default_rng(3)
    xy = rng.uniform(-0.6, 0.6, size=(200, 2))
    pix = distort_points(xy, camera)
    assert np.abs(pix - undistort_points(pix, camera)).max() > 1e-3  # the lens does something
    np.testing.assert_allclose(undistort_points(pix, camera), xy, atol=1e-8)


@pytest.mark.parametrize('camera', LENSES, ids=lambda c: c.distortion_model)
def test_the_same_ray_has_the_same_bearing_through_any_lens(camera):
    rays = np.array([[0.3, -0.1], [-0.45, 0.2], [0.0, 0.0], [0.1, 0.4]])
    reference = CameraModel(320, 240, 160.0, 160.0, 160.0, 120.0, pitch_deg=camera.pitch_deg)
    for x, y in rays:
        u, v = distort_points([[x, y]], camera)[0]
        ur, vr = reference.fx * x + reference.cx, reference.fy * y + reference.cy
        b = pinhole_bearing_deg(_box_around(u, v, 0.5), camera)[0]
        assert b == pytest.approx(pinhole_bearing_deg(_box_around(ur, vr, 0.5), reference)[0],
                                  abs=1e-7)
        assert pinhole_bearing_one(u, v, camera) == pytest.approx(b, abs=1e-9)


def test_features_of_a_level_pinhole_camera_are_focal_normalised():
    boxes = np.array([[100.0, 200.0, 180.0, 260.0], [300.0, 50.0, 330.0, 140.0]])
    cam = CameraModel(640, 480, 500.0, 400.0, 320.0, 240.0)
    f = camera_features(boxes, cam)
    w, h = boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]
    np.testing.assert_allclose(f[:, 2], w * h / (500.0 * 400.0), rtol=1e-12)
    np.testing.assert_allclose(f[:, 3], (h / 400.0) / (w / 500.0), rtol=1e-12)
    # Scaling the whole camera (resolution and focal) leaves every feature unchanged.
    big = CameraModel(1280, 960, 1000.0, 800.0, 640.0, 480.0)
    np.testing.assert_allclose(camera_features(boxes * 2.0, big), f, rtol=1e-12, atol=1e-12)


def test_bad_boxes_and_rays_are_named():
    with pytest.raises(InputError, match='degenerate box') as err:
        camera_features([[10, 10, 20, 20], [30, 30, 30, 40]], PINHOLE)
    assert err.value.row == 1
    steep = CameraModel(640, 480, 100.0, 100.0, 320.0, 240.0, pitch_deg=80.0)
    with pytest.raises(InputError, match='no level-frame bearing') as err:
        camera_features([[300, 400, 340, 470]], steep)     # y = 1.95: behind the horizon
    assert err.value.row == 0


def test_camera_info_decoding_and_validation():
    k = [500.0, 0, 320, 0, 500.0, 240, 0, 0, 1]
    cam = camera_from_info(640, 480, k, [0.1, 0, 0, 0, 0], 'plumb_bob', 12.0)
    assert (cam.fx, cam.cy, cam.d, cam.pitch_deg) == (500.0, 240.0, (0.1, 0, 0, 0, 0), 12.0)
    assert camera_from_info(640, 480, [0.0] * 9) is None                # uncalibrated
    assert camera_from_info(640, 480, k, (), '').distorted is False     # no model: pinhole
    with pytest.raises(InputError, match='K must be'):
        camera_from_info(640, 480, [500.0, 1.0, 320, 0, 500.0, 240, 0, 0, 1])
    with pytest.raises(InputError, match='distortion_model'):
        camera_from_info(640, 480, k, [0.1], 'kannala')
    with pytest.raises(InputError, match='at most 4'):
        camera_from_info(640, 480, k, [0.1] * 5, 'equidistant')
    with pytest.raises(InputError, match='fx'):
        CameraModel(640, 480, float('nan'), 500.0, 320.0, 240.0)
    assert CameraModel.from_dict(cam.to_dict()) == cam


def test_image_feature_mismatch_uses_two_percent():
    cam = PINHOLE
    assert not cam.differs_for_image_features(CameraModel(640, 480, 509.0, 509.0, 320, 240))
    assert cam.differs_for_image_features(CameraModel(640, 480, 511.0, 511.0, 320, 240))
    assert cam.differs_for_image_features(CameraModel(1280, 960, 1000.0, 1000.0, 640, 480))
    assert cam.differs_for_image_features(LENSES[0])


def test_core_stays_numpy_only_for_pinhole_cameras():
    code = ('import sys; import fuzzy_yaw_ros.core.camera as c; '
            'c.camera_features([[1, 2, 30, 40]], c.CameraModel(64, 48, 50, 50, 32, 24)); '
            "print('cv2' in sys.modules)")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == 'False'


@pytest.mark.parametrize('camera', (PINHOLE.with_pitch(25.0),) + LENSES,
                         ids=lambda c: c.distortion_model + str(c.distorted))
def test_one_box_path_equals_the_batch(camera):
    from fuzzy_yaw_ros.core.camera_one import camera_features_one
    camera = camera.with_pitch(min(camera.pitch_deg, 25.0))   # rays above the horizon
    rng = np.random.default_rng(1)
    # Inside the part of the image where the lens models invert: at the side edges of the
    # strongest one (LENSES[0]) the radial factor turns, and OpenCV 4.6 and 5.x answer there
    # differently (neither is an inverse; docs/camera.md).
    x1 = rng.uniform(camera.width * 0.15, camera.width * 0.65, 50)
    y1 = rng.uniform(camera.height * 0.2, camera.height * 0.5, 50)
    boxes = np.column_stack([x1, y1, x1 + rng.uniform(3, camera.width * 0.2, 50),
                             y1 + rng.uniform(3, camera.height * 0.15, 50)])
    boxes[0] = (camera.width * 0.45, 0.0, camera.width * 0.55, camera.height * 0.1)  # border
    batch = camera_features(boxes, camera)
    one = np.array([camera_features_one(*map(float, b), camera) for b in boxes])
    np.testing.assert_allclose(one, batch, rtol=1e-12, atol=1e-12)
    assert one[0, 4] == 1.0
