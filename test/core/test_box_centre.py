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

"""core.box_centre: the target's centre from its box, without perspective and lens bias."""

import math

from fuzzy_yaw_ros.core.box_centre import target_ray_one, target_rays
from fuzzy_yaw_ros.core.camera import (attitude_features_one, camera_features,
                                       camera_features_checked, camera_features_one,
                                       CameraModel, distort_points, rays_one, TARGET_BEARING,
                                       undistort_points)
import numpy as np
import pytest

VGA = CameraModel(640, 480, 554.26, 554.26, 320, 240, pitch_deg=25.0)
FISHEYE = CameraModel(640, 480, 244.5, 244.5, 320, 240, (0.02, -0.01, 0.003, 0.0),
                      'equidistant', 35.0)
BARREL = CameraModel(1280, 800, 369.5, 369.5, 640, 400, (-0.25, 0.06, 0.0, 0.0, -0.006),
                     pitch_deg=40.0)


def _sphere(camera, bearing_deg, down_deg, distance, radius, n=4000):
    """(box of the sphere's exact outline, its centre's pixel), optical directions given."""
    b, d = math.radians(bearing_deg), math.radians(down_deg)
    axis = np.array([math.sin(b) * math.cos(d), math.sin(d), math.cos(b) * math.cos(d)])
    ex = np.cross([0.0, 1.0, 0.0], axis)
    ex /= np.linalg.norm(ex)
    ey = np.cross(axis, ex)
    half = math.asin(radius / distance)
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.cos(phi)[:, None] * ex + np.sin(phi)[:, None] * ey
    limb = math.cos(half) * axis + math.sin(half) * ring
    pix = distort_points(limb[:, :2] / limb[:, 2:], camera)
    centre = distort_points(axis[None, :2] / axis[2], camera)[0]
    return np.concatenate([pix.min(axis=0), pix.max(axis=0)]), centre


def _five_rays(box, camera):
    x1, y1, x2, y2 = box
    xc, yc = (x1 + x2) / 2, (y1 + y2) / 2
    pts = np.array([(xc, yc), (x1, yc), (x2, yc), (xc, y1), (xc, y2)])
    return undistort_points(pts, camera).reshape(1, 5, 2)


def _found(box, camera):
    """Return the pixel of the target centre that target_rays finds behind `box`."""
    centre = ((box[:2] + box[2:]) / 2)[None]
    return distort_points(target_rays(_five_rays(box, camera), centre, camera), camera)[0]


@pytest.mark.parametrize('where', [(25.0, 12.0), (-25.0, 20.0), (5.0, -8.0)])
def test_a_spheres_centre_is_found_where_the_box_centre_misses_it(where):
    box, centre = _sphere(VGA, *where, distance=1.6, radius=0.35)
    box_centre = (box[:2] + box[2:]) / 2
    found = _found(box, VGA)
    bias = np.linalg.norm(box_centre - centre)
    assert bias > 4.0                                          # perspective's bias ...
    assert np.linalg.norm(found - centre) < 0.15 * bias        # ... mostly taken off


def test_through_a_fisheye_the_bias_is_small_and_made_smaller():
    for where in [(25.0, 12.0), (-25.0, 20.0), (5.0, -8.0)]:
        box, centre = _sphere(FISHEYE, *where, distance=1.6, radius=0.35)
        box_centre = (box[:2] + box[2:]) / 2
        found = _found(box, FISHEYE)
        assert np.linalg.norm(found - centre) < np.linalg.norm(box_centre - centre)


def test_the_target_bearing_column_is_the_centres_bearing_the_box_bearing_is_not():
    boxes, truth = [], []
    for bearing in (-18.0, -8.0, 0.0, 10.0, 18.0):
        box, centre = _sphere(VGA, bearing, 8.0, 1.5, 0.2)
        boxes.append(box)
        truth.append(camera_features(np.r_[centre - 0.5, centre + 0.5][None], VGA)[0, 0])
    F = camera_features(np.array(boxes), VGA)
    assert np.abs(F[:, 0] - truth).max() > 0.05
    assert np.abs(F[:, TARGET_BEARING] - truth).max() < 0.15 * np.abs(F[:, 0] - truth).max()
    # A box far smaller than its distance has no bias to take off.
    tiny = camera_features(np.array([[300.0, 200.0, 302.0, 201.5]]), VGA)[0]
    assert tiny[TARGET_BEARING] == pytest.approx(tiny[0], abs=1e-4)


@pytest.mark.parametrize('camera', [VGA, FISHEYE, BARREL], ids=['pinhole', 'fisheye', 'barrel'])
def test_the_live_one_box_paths_give_the_batch_target_bearing(camera):
    rng = np.random.default_rng(3)
    w, h = camera.width, camera.height
    x1, y1 = rng.uniform(0.15 * w, 0.7 * w, 40), rng.uniform(0.15 * h, 0.6 * h, 40)
    boxes = np.column_stack([x1, y1, x1 + rng.uniform(10, 0.15 * w, 40),
                             y1 + rng.uniform(10, 0.2 * h, 40)])
    boxes = boxes[camera_features_checked(boxes, camera)[1] == '']   # (a lens's fold: dropped)
    batch = camera_features(boxes, camera)
    platform = np.column_stack([rng.normal(0, 4, (len(boxes), 2)),
                                np.tile([0.2, 0.05, -0.05], (len(boxes), 1)),
                                rng.uniform(1.0, 2.5, len(boxes))])
    levelled = camera_features(boxes, camera, platform)
    for k, box in enumerate(boxes.tolist()):
        rays = rays_one(*box, camera)
        centre = ((box[0] + box[2]) / 2, (box[1] + box[3]) / 2)
        assert target_ray_one(*rays, *centre, camera) == pytest.approx(
            tuple(target_rays(np.array(rays).reshape(1, 5, 2), np.array([centre]), camera)[0]),
            abs=1e-12)
        assert camera_features_one(*box, camera)[TARGET_BEARING] == pytest.approx(
            batch[k, TARGET_BEARING], abs=1e-10)
        p = platform[k]
        assert attitude_features_one(*box, camera, p[0], p[1], tuple(p[2:5]), p[5])[
            TARGET_BEARING] == pytest.approx(levelled[k, TARGET_BEARING], abs=1e-10)
    assert np.abs(levelled[:, TARGET_BEARING] - batch[:, TARGET_BEARING]).max() > 0.1
