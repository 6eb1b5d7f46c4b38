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
core.box_centre.target_ray_one, the node's one-box path, against its first form.

target_ray_one was rearranged for speed (one square root per half-angle, the cross rays'
length known, the lens's constants made once per camera); `_reference` below is the form
it replaced, unchanged. On every lens model both agree within 1e-12 (of max(1, |ray|)) on
boxes inside the image, the features within 1e-9 deg out to its corners, and they refuse
the same corrections.
"""

import math
import struct

from fuzzy_yaw_ros.core import camera as camera_module
from fuzzy_yaw_ros.core.box_centre import (_pixels, distort_one, lens_one, MIN_FORWARD,
                                           target_ray_one)
from fuzzy_yaw_ros.core.camera import (attitude_features_one, camera_features_one, CameraModel,
                                       rays_one)
from fuzzy_yaw_ros.errors import InputError
import numpy as np
import pytest

CAMERAS = {
    'pinhole': CameraModel(640, 480, 554.26, 554.26, 320, 240, pitch_deg=25.0),
    'plumb_bob': CameraModel(640, 480, 554.26, 550.0, 322, 238, (-0.25, 0.06, 0.0005, -0.0005),
                             pitch_deg=25.0),
    'barrel': CameraModel(1280, 800, 369.5, 369.5, 640, 400, (-0.25, 0.06, 0.0, 0.0, -0.006),
                          pitch_deg=40.0),
    'rational': CameraModel(800, 600, 420.0, 421.0, 401, 299,
                            (0.1, -0.05, 0.0005, 0.0002, 0.01, 0.02, -0.01, 0.005),
                            'rational_polynomial', 30.0),
    'fisheye': CameraModel(640, 480, 244.5, 244.5, 320, 240, (0.02, -0.01, 0.003, 0.0),
                           'equidistant', 35.0),
}
PLATFORM = (3.0, -4.0, (0.1, 0.0, -0.05), 1.5)    # roll, pitch, lever arm, height


def _reference(x0, y0, xl, yl, xr, yr, xt, yt, xb, yb, u0, v0, camera):
    """target_ray_one as it was first written (plain Python, three roots per half-angle)."""
    k = 1.0 / math.sqrt(x0 * x0 + y0 * y0 + 1.0)
    vx, vy, vz = x0 * k, y0 * k, k
    kl, kr = 1.0 / math.sqrt(xl * xl + yl * yl + 1.0), 1.0 / math.sqrt(xr * xr + yr * yr + 1.0)
    kt, kb = 1.0 / math.sqrt(xt * xt + yt * yt + 1.0), 1.0 / math.sqrt(xb * xb + yb * yb + 1.0)
    ca = (xl * xr + yl * yr + 1.0) * kl * kr
    cb = (xt * xb + yt * yb + 1.0) * kt * kb
    ta = math.sqrt(max(1.0 - ca, 0.0) / max(1.0 + ca, 1e-300))
    tb = math.sqrt(max(1.0 - cb, 0.0) / max(1.0 + cb, 1e-300))
    k = math.sqrt(vz * vz + vx * vx)
    ex, ez = vz / k, -vx / k
    eyx, eyy, eyz = vy * ez, vz * ex - vx * ez, -vy * ex
    q = ((vx + ta * ex, vy, vz + ta * ez), (vx - ta * ex, vy, vz - ta * ez),
         (vx + tb * eyx, vy + tb * eyy, vz + tb * eyz),
         (vx - tb * eyx, vy - tb * eyy, vz - tb * eyz))
    for px, py, pz in q:
        if not pz > MIN_FORWARD * math.sqrt(px * px + py * py + pz * pz):
            return x0, y0
    norm = [(px / pz, py / pz) for px, py, pz in q]
    if camera._distorted:
        pix = [distort_one(nx, ny, camera) for nx, ny in norm]
    else:
        pix = [(nx * camera.fx + camera.cx, ny * camera.fy + camera.cy) for nx, ny in norm]
    k = _solve_bias([c for p in pix for c in p], u0, v0)
    if k is None:
        return x0, y0
    k0, k1 = k
    sx = (norm[0][0] - norm[1][0]) * k0 + (norm[2][0] - norm[3][0]) * k1
    sy = (norm[0][1] - norm[1][1]) * k0 + (norm[2][1] - norm[3][1]) * k1
    if not (math.isfinite(sx) and math.isfinite(sy)):
        return x0, y0
    return x0 - sx, y0 - sy


def _solve_bias(pix, u0, v0):
    """Return (k0, k1): the four pixels' box centre less (u0, v0) through their map, or None."""
    p0u, p0v, p1u, p1v, p2u, p2v, p3u, p3v = pix
    bu = (min(p0u, p1u, p2u, p3u) + max(p0u, p1u, p2u, p3u)) / 2.0 - u0
    bv = (min(p0v, p1v, p2v, p3v) + max(p0v, p1v, p2v, p3v)) / 2.0 - v0
    a00, a10, a01, a11 = p0u - p1u, p0v - p1v, p2u - p3u, p2v - p3v
    det = a00 * a11 - a01 * a10
    if not abs(det) > 1e-12:
        return None
    return (a11 * bu - a01 * bv) / det, (a00 * bv - a10 * bu) / det


def _before_comparisons(x0, y0, xl, yl, xr, yr, xt, yt, xb, yb, u0, v0, camera):
    """target_ray_one as it was before min() and max() were written as comparisons."""
    sqrt = math.sqrt
    # tan(angle / 2) between rays a and b: sqrt((|a||b| - a.b) / (|a||b| + a.b))
    m = sqrt((xl * xl + yl * yl + 1.0) * (xr * xr + yr * yr + 1.0))
    dot = xl * xr + yl * yr + 1.0
    ta = sqrt(max(m - dot, 0.0) / max(m + dot, 1e-300))
    m = sqrt((xt * xt + yt * yt + 1.0) * (xb * xb + yb * yb + 1.0))
    dot = xt * xb + yt * yb + 1.0
    tb = sqrt(max(m - dot, 0.0) / max(m + dot, 1e-300))
    k = 1.0 / sqrt(x0 * x0 + y0 * y0 + 1.0)
    vx, vy, vz = x0 * k, y0 * k, k
    ex = 1.0 / sqrt(1.0 + x0 * x0)        # ex = (0, 1, 0) x v, normalised: (1, 0, -x0) ex
    ez = -x0 * ex
    eyx, eyy, eyz = vy * ez, vz * ex - vx * ez, -vy * ex       # ey = v x ex
    ax, az, bx, by, bz = ta * ex, ta * ez, tb * eyx, tb * eyy, tb * eyz
    z0, z1, z2, z3 = vz + az, vz - az, vz + bz, vz - bz
    lim_a, lim_b = MIN_FORWARD * sqrt(1.0 + ta * ta), MIN_FORWARD * sqrt(1.0 + tb * tb)
    if not (z0 > lim_a and z1 > lim_a and z2 > lim_b and z3 > lim_b):
        return x0, y0
    n0x, n0y, n1x, n1y = (vx + ax) / z0, vy / z0, (vx - ax) / z1, vy / z1
    n2x, n2y, n3x, n3y = (vx + bx) / z2, (vy + by) / z2, (vx - bx) / z3, (vy - by) / z3
    lens = camera._lens
    if lens is None:     # pixels = (fx x + cx, fy y + cy): the bias's ray shift is bias / f
        fx, fy = camera.fx, camera.fy
        det = ((n0x - n1x) * (n2y - n3y) - (n2x - n3x) * (n0y - n1y)) * (fx * fy)
        if not abs(det) > 1e-12:
            return x0, y0
        sx = ((min(n0x, n1x, n2x, n3x) + max(n0x, n1x, n2x, n3x)) / 2.0 * fx + camera.cx
              - u0) / fx
        sy = ((min(n0y, n1y, n2y, n3y) + max(n0y, n1y, n2y, n3y)) / 2.0 * fy + camera.cy
              - v0) / fy
    else:
        p0u, p0v, p1u, p1v, p2u, p2v, p3u, p3v = _pixels(lens, n0x, n0y, n1x, n1y, n2x, n2y,
                                                         n3x, n3y)
        k = _solve_bias((p0u, p0v, p1u, p1v, p2u, p2v, p3u, p3v), u0, v0)
        if k is None:
            return x0, y0
        k0, k1 = k
        sx = (n0x - n1x) * k0 + (n2x - n3x) * k1
        sy = (n0y - n1y) * k0 + (n2y - n3y) * k1
    if not (math.isfinite(sx) and math.isfinite(sy)):
        return x0, y0
    return x0 - sx, y0 - sy


def _boxes(camera, n, seed, inner=False):
    """Return random boxes over the whole image, or its inner part (as test_box_centre's)."""
    rng = np.random.default_rng(seed)
    w, h = camera.width, camera.height
    if inner:
        x1, y1 = rng.uniform(0.15 * w, 0.7 * w, n), rng.uniform(0.15 * h, 0.6 * h, n)
        x2, y2 = x1 + rng.uniform(10, 0.15 * w, n), y1 + rng.uniform(10, 0.2 * h, n)
    else:
        x1, y1 = rng.uniform(0, 0.98 * w, n), rng.uniform(0, 0.98 * h, n)
        x2 = np.minimum(x1 + rng.uniform(2, 0.5 * w, n), w)
        y2 = np.minimum(y1 + rng.uniform(2, 0.5 * h, n), h)
    return np.column_stack([x1, y1, x2, y2]).tolist()


def _accepted(camera, boxes):
    """Return the boxes the node's features accept (not behind, beyond nadir or folded)."""
    out = []
    for box in boxes:
        try:
            camera_features_one(*box, camera)
            attitude_features_one(*box, camera, *PLATFORM)
        except InputError:
            continue
        out.append(box)
    return out


@pytest.mark.parametrize('name', list(CAMERAS))
def test_the_one_box_target_ray_equals_its_first_form(name):
    camera = CAMERAS[name]
    moved = 0
    boxes = _accepted(camera, _boxes(camera, 1500, 7, inner=True))
    assert len(boxes) > 1000
    for box in boxes:
        rays = rays_one(*box, camera)
        centre = ((box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0)
        new, old = target_ray_one(*rays, *centre, camera), _reference(*rays, *centre, camera)
        assert new == pytest.approx(old, abs=1e-12, rel=1e-12), box   # of max(1, |ray|)
        moved += new != (rays[0], rays[1])
    assert moved > 0.9 * len(boxes)          # the correction ran, not only its fallbacks


@pytest.mark.parametrize('name', list(CAMERAS))
def test_to_the_image_corners_the_target_bearing_is_the_same(name, monkeypatch):
    """
    Over the whole image the features (degrees) agree within 1e-9.

    Near a wide lens's corners the rays reach 85-90 deg (normalised x of 10 to 1000)
    and the map is ill-conditioned: there both forms lose about 1e-9 of the ray
    (checked against 60-digit arithmetic: neither is the closer one throughout).
    """
    camera = CAMERAS[name]
    boxes = _accepted(camera, _boxes(camera, 1500, 11))
    new = [(camera_features_one(*b, camera), attitude_features_one(*b, camera, *PLATFORM))
           for b in boxes]
    monkeypatch.setattr(camera_module, 'target_ray_one', _reference)
    for box, (plain, levelled) in zip(boxes, new):
        assert plain[:5] == camera_features_one(*box, camera)[:5]
        assert plain[5] == pytest.approx(camera_features_one(*box, camera)[5], abs=1e-9, rel=0)
        old = attitude_features_one(*box, camera, *PLATFORM)
        assert levelled[:5] == old[:5]
        assert levelled[5] == pytest.approx(old[5], abs=1e-9, rel=0)


def test_the_plumb_bob_lens_constants():
    for name in ('plumb_bob', 'barrel', 'rational'):
        lens = lens_one(CAMERAS[name])
        assert lens[1] == (name == 'rational')    # the denominator only when it is not 1
        d = CAMERAS[name].coefficients
        assert lens[6][2:4] == (2 * d[2], 2 * d[3])
    assert lens_one(CAMERAS['pinhole']) is None
    assert CAMERAS['fisheye']._lens == lens_one(CAMERAS['fisheye'])


@pytest.mark.parametrize('name', ['pinhole', 'barrel', 'fisheye'])
def test_refused_corrections_stay_refused(name):
    """A zero-size box (singular map) and a box edge at 90 deg keep the centre ray."""
    camera = CAMERAS[name]
    x0, y0 = 0.1, -0.05
    flat = (x0, y0, x0, y0, x0, y0, x0, y0, x0, y0, 0.0, 0.0)        # no angular size
    assert target_ray_one(*flat, camera) == _reference(*flat, camera) == (x0, y0)
    wide = (0.0, 0.0, -1e9, 0.0, 1e9, 0.0, 0.0, -0.1, 0.0, 0.1, 320.0, 240.0)  # 180 deg wide
    assert target_ray_one(*wide, camera) == _reference(*wide, camera) == (0.0, 0.0)


EDGES = (0.0, -0.0, 1e-300, -1e-300, 1e300, math.inf, -math.inf, math.nan, 0.5, -0.5)


@pytest.mark.parametrize('name', list(CAMERAS))
def test_the_comparisons_give_the_bits_min_and_max_gave(name):
    """Bit for bit the form before, on boxes, ties, zeros of both signs, inf and NaN."""
    camera = CAMERAS[name]
    rng = np.random.default_rng(13)
    cases = []
    for box in _boxes(camera, 400, 17):
        try:
            rays = tuple(rays_one(*box, camera))
        except InputError:
            continue
        cases.append(rays + ((box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0))
    for _ in range(3000):       # odd rays: one to three coordinates an edge value
        case = rng.uniform(-0.6, 0.6, 10).tolist() + [320.0, 240.0]
        for i in rng.choice(12, rng.integers(1, 4), replace=False):
            case[i] = EDGES[rng.integers(len(EDGES))]
        cases.append(tuple(case))
    ties = (0.1, 0.0, 0.1, 0.0, 0.1, 0.0, 0.0, -0.0, 0.0, 0.0, 0.0, 0.0)   # equal rays
    cases.append(ties)

    def bits(pair):
        return tuple(struct.pack('<d', v) for v in pair)
    for case in cases:
        assert bits(target_ray_one(*case, camera)) == \
            bits(_before_comparisons(*case, camera)), case
