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
core.undistort (numpy) against the installed OpenCV, and core.camera with and without OpenCV.

scripts/test.sh runs this file twice: with the pinned OpenCV and numpy, and in a second venv
with Ubuntu 24.04's (OpenCV 4.6.0, numpy 1.26), where 4.6's undistortPoints refuses a
termination criterion.
"""

from fuzzy_yaw_ros.core import camera as cam_mod
from fuzzy_yaw_ros.core.camera import (camera_features, CameraModel, distort_points,
                                       undistort_points)
from fuzzy_yaw_ros.core.camera_one import camera_features_one
from fuzzy_yaw_ros.core.undistort import distort_normalised, undistort_pixels
import numpy as np
import pytest
from test_camera import LENSES

SAMPLE_LENS = CameraModel(640, 480, 554.2562584220408, 554.2562584220408, 320.0, 240.0,
                          (-0.25, 0.06, 0.0005, -0.0005, 0.0), 'plumb_bob', 25.0)
ALL_LENSES = LENSES + (SAMPLE_LENS,)
TOLERANCE_PX = 1e-6   # the contract; measured: 0 (plumb_bob, rational), < 1e-12 (equidistant)


def _grid(camera, n=81):
    gx, gy = np.meshgrid(np.linspace(0, camera.width, n), np.linspace(0, camera.height, n))
    rng = np.random.default_rng(5)
    return np.column_stack([np.r_[gx.ravel(), rng.uniform(0, camera.width, 2000)],
                            np.r_[gy.ravel(), rng.uniform(0, camera.height, 2000)]])


def _opencv_undistort(pts, camera):
    cv2 = pytest.importorskip('cv2')
    src = np.ascontiguousarray(pts.reshape(-1, 1, 2))
    k, d, crit = camera.K, np.array(camera.coefficients), (3, 100, 1e-8)
    if camera.distortion_model == 'equidistant':
        return cv2.fisheye.undistortPoints(src, k, d, criteria=crit).reshape(-1, 2)
    if hasattr(cv2, 'undistortPointsIter'):       # 4.x
        return cv2.undistortPointsIter(src, k, d, None, None, crit).reshape(-1, 2)
    return cv2.undistortPoints(src, k, d, criteria=crit).reshape(-1, 2)


@pytest.mark.parametrize('camera', ALL_LENSES, ids=lambda c: c.distortion_model)
def test_the_packages_opencv_call_is_the_documented_one(camera):
    """core.camera's one call (positional criteria on 5.x) gives the keyword form's bits."""
    pts = _grid(camera)
    ref = _opencv_undistort(pts, camera)
    got = cam_mod._undistort(np.ascontiguousarray(pts.reshape(-1, 1, 2)), camera)
    assert np.array_equal(got.reshape(-1, 2), ref, equal_nan=True)


@pytest.fixture
def no_opencv(monkeypatch):
    """core.camera as on a machine without OpenCV."""
    monkeypatch.setattr(cam_mod, '_cv2', False)


@pytest.mark.parametrize('camera', ALL_LENSES, ids=lambda c: c.distortion_model)
def test_numpy_undistortion_matches_opencv_where_the_lens_model_is_valid(camera):
    """Where OpenCV's answer re-distorts to the pixel (not where a strong lens model folds)."""
    pts = _grid(camera)
    ref = _opencv_undistort(pts, camera)
    u, v = distort_normalised(ref[:, 0], ref[:, 1], camera.fx, camera.fy, camera.cx,
                              camera.cy, camera.d, camera.distortion_model)
    valid = np.hypot(u - pts[:, 0], v - pts[:, 1]) < 1e-6
    assert valid.mean() > 0.7
    x, y = undistort_pixels(pts[:, 0], pts[:, 1], camera.fx, camera.fy, camera.cx, camera.cy,
                            camera.d, camera.distortion_model)
    diff_px = np.maximum(np.abs(x - ref[:, 0]) * camera.fx, np.abs(y - ref[:, 1]) * camera.fy)
    assert diff_px[valid].max() <= TOLERANCE_PX
    if camera.distortion_model != 'equidistant':      # the very same floating-point steps
        assert np.array_equal(x[valid], ref[valid, 0]) and np.array_equal(y[valid], ref[valid, 1])


@pytest.mark.parametrize('camera', ALL_LENSES, ids=lambda c: c.distortion_model)
def test_numpy_distortion_matches_opencv_projection(camera):
    cv2 = pytest.importorskip('cv2')
    xy = np.random.default_rng(2).uniform(-0.6, 0.6, size=(500, 2))
    obj = np.column_stack([xy, np.ones(len(xy))]).reshape(-1, 1, 3)
    d = np.array(camera.coefficients)
    if camera.distortion_model == 'equidistant':
        ref, _ = cv2.fisheye.projectPoints(obj, np.zeros((3, 1)), np.zeros((3, 1)), camera.K, d)
    else:
        ref, _ = cv2.projectPoints(obj, np.zeros(3), np.zeros(3), camera.K, d)
    np.testing.assert_allclose(distort_points(xy, camera), ref.reshape(-1, 2), rtol=0,
                               atol=1e-9)


@pytest.mark.parametrize('camera', ALL_LENSES, ids=lambda c: c.distortion_model)
def test_without_opencv_the_round_trip_and_both_feature_paths_hold(camera, no_opencv):
    xy = np.random.default_rng(3).uniform(-0.5, 0.5, size=(200, 2))
    pix = distort_points(xy, camera)
    np.testing.assert_allclose(undistort_points(pix, camera), xy, atol=1e-8)
    camera = camera.with_pitch(min(camera.pitch_deg, 25.0))
    rng = np.random.default_rng(1)
    x1 = rng.uniform(0, camera.width * 0.8, 30)
    y1 = rng.uniform(camera.height * 0.2, camera.height * 0.5, 30)
    boxes = np.column_stack([x1, y1, x1 + rng.uniform(3, camera.width * 0.2, 30),
                             y1 + rng.uniform(3, camera.height * 0.15, 30)])
    batch = camera_features(boxes, camera)
    one = np.array([camera_features_one(*map(float, b), camera) for b in boxes])
    np.testing.assert_allclose(one, batch, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize('camera', ALL_LENSES, ids=lambda c: c.distortion_model)
def test_camera_features_with_and_without_opencv_agree(camera, monkeypatch):
    pytest.importorskip('cv2')
    boxes = np.array([[100.0, 150.0, 180.0, 210.0], [300.0, 200.0, 330.0, 260.0]])
    boxes *= camera.width / 640.0
    with_cv = camera_features(boxes, camera.with_pitch(10.0))
    monkeypatch.setattr(cam_mod, '_cv2', False)
    without = camera_features(boxes, camera.with_pitch(10.0))
    np.testing.assert_allclose(without, with_cv, rtol=1e-9, atol=1e-12)
