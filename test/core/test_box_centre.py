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

"""core.box_centre: the flat cross finds a sphere's centre from its box (a bench's comparison)."""

import math

from fuzzy_yaw_ros.core.box_centre import target_rays
from fuzzy_yaw_ros.core.camera import CameraModel, distort_points, undistort_points
import numpy as np
import pytest

VGA = CameraModel(640, 480, 554.26, 554.26, 320, 240, pitch_deg=25.0)
FISHEYE = CameraModel(640, 480, 244.5, 244.5, 320, 240, (0.02, -0.01, 0.003, 0.0),
                      'equidistant', 35.0)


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
