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
The node's camera path, written for speed, gives the bits of its earlier forms (kept here).

rays_one's points through a per-thread buffer, attitude_features_one's tail, roll_pitch_deg's
clamp and AttitudeState's newest-sample path and unit test: the same values, the same errors.
"""

from bisect import bisect_left
import math
import threading

from fuzzy_yaw_ros.core import camera as camera_module
from fuzzy_yaw_ros.core.airframe import (levelling_coefficients, lever_arm_bearing_one,
                                         roll_pitch_deg)
from fuzzy_yaw_ros.core.camera import (BEHIND_CAMERA, BEYOND_NADIR, CameraModel, LENS_FOLD,
                                       ray_error)
from fuzzy_yaw_ros.core.camera_one import attitude_features_one, rays_one
from fuzzy_yaw_ros.core.cuboid import cuboid_table, half_height
from fuzzy_yaw_ros.data.sync import slerp, UNIT_QUATERNION_TOLERANCE
from fuzzy_yaw_ros.errors import InputError
from fuzzy_yaw_ros.live.mount import AttitudeState
import numpy as np
import pytest

LENSES = {
    'pinhole': CameraModel(640, 480, 400.0, 400.0, 320.0, 240.0, (0.0,) * 5, 'plumb_bob', 20.0),
    'barrel': CameraModel(640, 480, 554.2562584220408, 554.2562584220408, 320.0, 240.0,
                          (-0.25, 0.06, 0.0005, -0.0005, 0.0), 'plumb_bob', 25.0),
    'rolled_yawed': CameraModel(640, 480, 300.0, 300.0, 330.0, 236.0,
                                (-0.25, 0.06, 0.001, -0.001, 0.0), 'plumb_bob', 25.0, 7.0, -35.0),
    'fisheye': CameraModel(640, 480, 260.0, 260.0, 322.0, 241.0, (0.02, -0.01, 0.003, -0.001),
                           'equidistant', 40.0),
    'rational': CameraModel(640, 480, 420.0, 420.0, 318.0, 242.0,
                            (0.3, -0.2, 0.001, 0.0005, 0.05, 0.6, -0.1, 0.06),
                            'rational_polynomial', 15.0),
}


def _rays_before(x1, y1, x2, y2, camera):
    """rays_one as it was: a new array of the ten coordinates for every box."""
    xc, yc = (x1 + x2) / 2.0, (y1 + y2) / 2.0
    fx, fy, cx, cy = camera.fx, camera.fy, camera.cx, camera.cy
    if camera.distorted:
        rays = camera_module._undistort(np.array((xc, yc, x1, yc, x2, yc, xc, y1, xc, y2))
                                        .reshape(5, 1, 2), camera).ravel().tolist()
        x0, y0, xl, yl, xr, yr, xt, yt, xb, yb = rays
        u0, ul, ur, v0, vt, vb = ((xc - cx) / fx, (x1 - cx) / fx, (x2 - cx) / fx,
                                  (yc - cy) / fy, (y1 - cy) / fy, (y2 - cy) / fy)
        if not (u0 * x0 + v0 * y0 >= 0 and ul * xl + v0 * yl >= 0 and ur * xr + v0 * yr >= 0
                and u0 * xt + vt * yt >= 0 and u0 * xb + vb * yb >= 0):
            raise ray_error((x1, y1, x2, y2), camera, BEHIND_CAMERA)
        return rays
    x0, y0 = (xc - cx) / fx, (yc - cy) / fy
    return x0, y0, (x1 - cx) / fx, y0, (x2 - cx) / fx, y0, x0, (y1 - cy) / fy, x0, (y2 - cy) / fy


def _attitude_before(x1, y1, x2, y2, camera, roll_deg, pitch_deg, offset=None, uav_z=math.nan):
    """attitude_features_one's tail as it was (math.* looked up, the target ray's NaN)."""
    rays = _rays_before(x1, y1, x2, y2, camera)
    sx, sy, scale = cuboid_table(camera).one((x1 + x2) / 2.0, (y1 + y2) / 2.0, x2 - x1)
    rays = tuple(rays) + (rays[0] - sx, rays[1] - sy)
    if camera._roll is not None:
        rays = camera_module._roll_one(rays, camera)
    x0, y0, xl, yl, xr, yr, xt, yt, xb, yb, xg, yg = rays
    yaw = camera.yaw_deg
    if yaw:
        (f0_, fx_, fy_), (r0_, rx_, ry_), (d0_, dx_, dy_) = \
            levelling_coefficients(camera.pitch_deg, roll_deg, pitch_deg, yaw)
    else:
        c, s = camera._cos_sin
        r, p = math.radians(roll_deg), math.radians(pitch_deg)
        cr, sr, cp, sp = math.cos(r), math.sin(r), math.cos(p), math.sin(p)
        f0_, fx_, fy_ = cp * c - sp * cr * s, -sp * sr, -(cp * s + sp * cr * c)
        r0_, rx_, ry_ = -sr * s, cr, -sr * c
        d0_, dx_, dy_ = sp * c + cp * cr * s, cp * sr, cp * cr * c - sp * s
    f0, fl, fr = f0_ + fx_ * x0 + fy_ * y0, f0_ + fx_ * xl + fy_ * yl, f0_ + fx_ * xr + fy_ * yr
    ft, fb = f0_ + fx_ * xt + fy_ * yt, f0_ + fx_ * xb + fy_ * yb
    if not (f0 > 0 and fl > 0 and fr > 0 and ft > 0 and fb > 0):
        raise ray_error((x1, y1, x2, y2), camera, BEYOND_NADIR)
    w = (r0_ + rx_ * xr + ry_ * yr) / fr - (r0_ + rx_ * xl + ry_ * yl) / fl
    h = (d0_ + dx_ * xb + dy_ * yb) / fb - (d0_ + dx_ * xt + dy_ * yt) / ft
    if not (w > 0 and h > 0):
        raise ray_error((x1, y1, x2, y2), camera, LENS_FOLD)
    right, down = r0_ + rx_ * x0 + ry_ * y0, d0_ + dx_ * x0 + dy_ * y0
    bearing = (math.degrees(math.atan2(right, f0)) if offset is None else
               lever_arm_bearing_one(f0, right, down, roll_deg, pitch_deg, offset, uav_z, yaw))
    fg, rg, dg = f0_ + fx_ * xg + fy_ * yg, r0_ + rx_ * xg + ry_ * yg, d0_ + dx_ * xg + dy_ * yg
    target = math.nan
    if fg > 0:
        target = (math.degrees(math.atan2(rg, fg)) if offset is None else
                  lever_arm_bearing_one(fg, rg, dg, roll_deg, pitch_deg, offset, uav_z, yaw,
                                        half_height(scale)))
    left, top, edge_r, edge_b = camera._border
    return (bearing, math.degrees(math.atan(down / f0)), w * h, h / w,
            1.0 if x1 <= left or y1 <= top or x2 >= edge_r or y2 >= edge_b else 0.0,
            target if math.isfinite(target) else bearing)


def _outcome(fn, *args):
    """Return fn's result, or the reason of the InputError it raised."""
    try:
        return fn(*args)
    except InputError as err:
        return err.reason


def _same(a, b):
    """Equal to the bit (the sign of zero too), NaN as NaN; or the same error reason."""
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    return len(a) == len(b) and all(
        (x == y and math.copysign(1.0, x) == math.copysign(1.0, y)) or (x != x and y != y)
        for x, y in zip(a, b))


def _boxes(n, seed):
    """Boxes over the whole 640x480 image (edges, corners) and a few beyond it."""
    rng = np.random.default_rng(seed)
    x1, y1 = rng.uniform(-20, 630, n), rng.uniform(-20, 470, n)
    w, h = rng.uniform(1, 320, n), rng.uniform(1, 240, n)
    out = np.column_stack([x1, y1, x1 + w, y1 + h]).tolist()
    return out + [[0.0, 0.0, 640.0, 480.0], [319.0, 239.0, 321.0, 241.0], [0, 0, 1, 1]]


@pytest.mark.parametrize('name', list(LENSES))
def test_rays_and_attitude_features_are_their_earlier_forms_bit_for_bit(name):
    camera = LENSES[name]
    rng = np.random.default_rng(7)
    outcomes = set()
    for box in _boxes(1500, 3):
        assert _same(_outcome(rays_one, *box, camera), _outcome(_rays_before, *box, camera))
        roll, pitch = rng.uniform(-40, 40, 2)
        for args in ((roll, pitch), (roll, pitch, (0.08, 0.01, -0.05), 1.6),
                     (roll, pitch, (0.08, 0.01, -0.05), math.nan), (0.0, -0.0)):
            got = _outcome(attitude_features_one, *box, camera, *args)
            assert _same(got, _outcome(_attitude_before, *box, camera, *args)), (box, args)
            outcomes.add(got if isinstance(got, str) else 'ok')
    assert 'ok' in outcomes and len(outcomes) >= 2     # errors compared too


def test_rays_one_from_many_threads_gives_each_its_own_boxes():
    """Each thread packs its boxes into a buffer of its own (OpenCV lets the others run)."""
    camera = LENSES['barrel']
    boxes = [box for box in _boxes(400, 5) if not isinstance(_outcome(rays_one, *box, camera),
                                                             str)]
    want = [_rays_before(*box, camera) for box in boxes]
    wrong = []

    def work(k):
        order = boxes[k:] + boxes[:k]
        for _ in range(5):
            for box, expected in zip(order, want[k:] + want[:k]):
                if rays_one(*box, camera) != expected:
                    wrong.append(box)
    threads = [threading.Thread(target=work, args=(k * 50,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not wrong and len(boxes) > 200


def _roll_pitch_before(x, y, z, w):
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    return math.degrees(roll), math.degrees(pitch)


def test_roll_pitch_clamp_is_min_and_max_bit_for_bit():
    rng = np.random.default_rng(2)
    qs = rng.normal(size=(3000, 4))
    qs[:1000] /= np.linalg.norm(qs[:1000], axis=1)[:, None]     # unit, and not (clamped)
    extra = [(0.0, 0.7071067811865476, 0.0, 0.7071067811865476),   # pitch 90: s at 1
             (0.0, -0.7071067811865476, 0.0, 0.7071067811865476), (0.0, 0.8, 0.0, 0.8),
             (math.nan, 0.0, 0.0, 1.0), (0.0, math.inf, 0.0, 1.0), (-0.0, -0.0, -0.0, 1.0)]
    for q in qs.tolist() + extra:
        assert _same(roll_pitch_deg(*q), _roll_pitch_before(*q)), q


class _AttitudeBefore(AttitudeState):
    """AttitudeState's take and at as they were."""

    def take(self, stamp_ns, x, y, z, w, height=math.nan):
        self.received += 1
        n2 = x * x + y * y + z * z + w * w
        stamps = self._stamps
        if (not (math.isfinite(n2) and abs(n2 - 1.0) <= UNIT_QUATERNION_TOLERANCE)
                or (stamps and stamp_ns <= stamps[-1])):
            self.rejected += 1
            return False
        stamps.append(stamp_ns)
        self._samples.append(((x, y, z, w), height if math.isfinite(height) else math.nan))
        self.stamp_ns, self._roll_pitch = stamp_ns, None
        self.height = height if math.isfinite(height) else math.nan
        return True

    def at(self, stamp_ns, max_age_s):
        stamps, samples = self._stamps, self._samples
        i = bisect_left(stamps, stamp_ns)
        n, limit = len(stamps), max_age_s * 1e9
        if i < n and stamps[i] == stamp_ns:
            newest = self.roll_pitch
            if i == n - 1 and newest is not None:
                self.used += 1
                return newest + (self.height,)
            q, height = samples[i]
        elif 0 < i < n and stamp_ns - stamps[i - 1] <= limit and stamps[i] - stamp_ns <= limit:
            (q0, h0), (q1, h1) = samples[i - 1], samples[i]
            f = (stamp_ns - stamps[i - 1]) / (stamps[i] - stamps[i - 1])
            q, height = slerp(q0, q1, f), h0 + f * (h1 - h0)
        else:
            near = [k for k in (i - 1, i) if 0 <= k < n and abs(stamps[k] - stamp_ns) <= limit]
            if not near:
                self.stale += 1
                return None
            q, height = samples[min(near, key=lambda k: abs(stamps[k] - stamp_ns))]
        self.used += 1
        return roll_pitch_deg(*q) + (height,)


def test_attitude_samples_are_taken_and_asked_as_before():
    rng = np.random.default_rng(9)
    new, old = AttitudeState('odom'), _AttitudeBefore('odom')
    tol = UNIT_QUATERNION_TOLERANCE
    stamp = 1_000_000_000
    for k in range(600):
        q = rng.normal(size=4)
        q = (q / np.linalg.norm(q)).tolist()
        kind = k % 7
        if kind == 1:
            q[3] *= 1.0 + tol * rng.uniform(0.5, 2.0)       # near the unit test's bound
        elif kind == 2:
            q[0] = (math.nan, math.inf, -math.inf)[k % 3]
        stamp += int(rng.integers(-2, 40)) * 1_000_000      # now and then not after the last
        height = (1.5, math.nan, math.inf)[k % 3]
        assert new.take(stamp, *q, height) == old.take(stamp, *q, height)
        for asked in (stamp, stamp - 5_000_000, stamp - 40_000_000, stamp + 3_000_000,
                      stamp - 10**9, int(rng.integers(stamp - 10**8, stamp + 10**7))):
            got, want = new.at(asked, 0.05), old.at(asked, 0.05)
            assert (got is None and want is None) or _same(got, want), (k, asked)
    assert (new.received, new.rejected, new.used, new.stale) == \
        (old.received, old.rejected, old.used, old.stale)
    assert new.rejected > 100 and new.used > 1000 and new.stale > 30
