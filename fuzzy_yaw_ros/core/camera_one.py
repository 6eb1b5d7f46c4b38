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

"""core.camera's features of one box in plain Python (the live node's path), unrolled."""

import math
import struct
import threading
from typing import Any

import numpy as np

from .airframe import levelling_coefficients, lever_arm_bearing_one
from .camera import (_roll_one, _undistort, BEHIND_CAMERA, BEYOND_NADIR, LENS_FOLD,
                     ray_error)
from .cuboid import cuboid_table, TARGET_DIMS

# rays_one's ten doubles and a (5, 1, 2) array on them, per thread (OpenCV lets others run).
_points, _TEN = threading.local(), struct.Struct('10d')
_atan, _atan2, _cos, _degrees, _isfinite, _radians, _sin = (   # one look-up, not two
    math.atan, math.atan2, math.cos, math.degrees, math.isfinite, math.radians, math.sin)
_HALF = TARGET_DIMS[2] / 2.0     # core.cuboid.half_height's factor


def rays_one(x1: float, y1: float, x2: float, y2: float, camera: Any) -> tuple:
    """
    Return the normalised undistorted rays of one box's five points as ten floats.

    `camera` is a CameraModel (Any: its cached private fields are set in __post_init__).

    (x0, y0, xl, yl, xr, yr, xt, yt, xb, yb): the centre and the midpoints of the
    left, right, top and bottom edges (camera_features_one's points). A lens
    with distortion: one five-point OpenCV call (core.undistort without OpenCV);
    a ray on the wrong side of its pixel raises BEHIND_CAMERA.
    """
    xc, yc = (x1 + x2) / 2.0, (y1 + y2) / 2.0
    fx, fy, cx, cy = camera.fx, camera.fy, camera.cx, camera.cy
    if camera._distorted:
        try:    # the ten coordinates packed into this thread's buffer (not a new array)
            buf, src = _points.buffer
        except AttributeError:
            buf = bytearray(_TEN.size)
            buf, src = _points.buffer = buf, np.frombuffer(buf).reshape(5, 1, 2)
        _TEN.pack_into(buf, 0, xc, yc, x1, yc, x2, yc, xc, y1, xc, y2)
        rays = _undistort(src, camera).ravel().tolist()
        x0, y0, xl, yl, xr, yr, xt, yt, xb, yb = rays
        u0, ul, ur, v0, vt, vb = ((xc - cx) / fx, (x1 - cx) / fx, (x2 - cx) / fx,
                                  (yc - cy) / fy, (y1 - cy) / fy, (y2 - cy) / fy)
        # camera_features_checked's behind_camera: each ray on its pixel's side (NaN fails).
        if not (u0 * x0 + v0 * y0 >= 0 and ul * xl + v0 * yl >= 0 and ur * xr + v0 * yr >= 0
                and u0 * xt + vt * yt >= 0 and u0 * xb + vb * yb >= 0):
            raise ray_error((x1, y1, x2, y2), camera, BEHIND_CAMERA)
        return rays
    x0, y0 = (xc - cx) / fx, (yc - cy) / fy
    return x0, y0, (x1 - cx) / fx, y0, (x2 - cx) / fx, y0, x0, (y1 - cy) / fy, x0, (y2 - cy) / fy


def camera_features_one(x1, y1, x2, y2, camera):
    """
    camera_features of one box as a tuple of floats: the live node's path.

    Plain Python for a pinhole camera (a few us); one five-point OpenCV call
    for a lens with distortion (core.undistort without OpenCV, about 50 times
    that). Same arithmetic as camera_features, unrolled over the five points
    (this runs for every message); the box must already have passed the box
    guards (box_features_one).
    """
    x0, y0, xl, yl, xr, yr, xt, yt, xb, yb, xg, yg = _mount_rays_one(x1, y1, x2, y2, camera)
    c, s = camera._cos_sin
    f0, fl, fr, ft, fb = c - y0 * s, c - yl * s, c - yr * s, c - yt * s, c - yb * s
    if not (f0 > 0 and fl > 0 and fr > 0 and ft > 0 and fb > 0):
        raise ray_error((x1, y1, x2, y2), camera, BEYOND_NADIR)
    w = xr / fr - xl / fl
    h = (yb * c + s) / fb - (yt * c + s) / ft
    if not (w > 0 and h > 0):
        raise ray_error((x1, y1, x2, y2), camera, LENS_FOLD)
    left, top, right, bottom = camera._border
    border = x1 <= left or y1 <= top or x2 >= right or y2 >= bottom
    bearing = math.degrees(math.atan(x0 / f0))
    fg = c - yg * s
    target = math.degrees(math.atan(xg / fg)) if fg > 0 else math.nan
    return (bearing, math.degrees(math.atan((y0 * c + s) / f0)), w * h, h / w,
            1.0 if border else 0.0, target if math.isfinite(target) else bearing)


def _mount_rays_one(x1: float, y1: float, x2: float, y2: float, camera: Any) -> tuple:
    """rays_one's ten floats and the target centre's ray (two), the mount's roll turned out."""
    x0, y0, xl, yl, xr, yr, xt, yt, xb, yb = rays_one(x1, y1, x2, y2, camera)
    sx, sy, _ = (getattr(camera, '_cuboid', None) or cuboid_table(camera)).one(
        (x1 + x2) / 2.0, (y1 + y2) / 2.0, x2 - x1)
    rays = (x0, y0, xl, yl, xr, yr, xt, yt, xb, yb, x0 - sx, y0 - sy)    # NaN: no target ray
    return rays if camera._roll is None else _roll_one(rays, camera)


def attitude_features_one(x1: float, y1: float, x2: float, y2: float, camera: Any,
                          roll_deg: float, pitch_deg: float, offset: tuple | None = None,
                          uav_z: float = math.nan) -> tuple:
    """
    camera_features_one with the airframe's roll and pitch (degrees): one box.

    The mount's roll is turned out of the five rays (and the target centre's)
    first, then they are levelled as core.airframe.level_rays does: the mount
    pitch, then the airframe's roll and pitch in the frame of the camera's
    heading, Rz(-yaw) Ry(pitch) Rx(roll) Rz(yaw) with yaw the mount's
    (levelling_coefficients). So this equals camera_features_checked with the
    platform row (roll, pitch, *offset, uav_z); without the offset (the
    camera's (x, y, z) in the body) or the height the bearing is the camera's own.
    The target centre's ray is core.cuboid's (the table's shift; its scale gives the
    lever arm's range), as camera_features_checked's.
    """
    x0, y0, xl, yl, xr, yr, xt, yt, xb, yb = rays_one(x1, y1, x2, y2, camera)   # as
    sx, sy, scale = (getattr(camera, '_cuboid', None) or cuboid_table(camera)).one(
        (x1 + x2) / 2.0, (y1 + y2) / 2.0, x2 - x1)                 # _mount_rays_one, inline
    xg, yg = x0 - sx, y0 - sy
    if camera._roll is not None:
        x0, y0, xl, yl, xr, yr, xt, yt, xb, yb, xg, yg = _roll_one(
            (x0, y0, xl, yl, xr, yr, xt, yt, xb, yb, xg, yg), camera)
    yaw = camera.yaw_deg
    if yaw:
        (f0_, fx_, fy_), (r0_, rx_, ry_), (d0_, dx_, dy_) = levelling_coefficients(
            camera.pitch_deg, roll_deg, pitch_deg, yaw)
    else:
        c, s = camera._cos_sin
        r, p = _radians(roll_deg), _radians(pitch_deg)
        cr, sr, cp, sp = _cos(r), _sin(r), _cos(p), _sin(p)
        # A ray (x, y, 1) in FLU is (1, -x, -y); Ry(mount) then Ry(pitch) Rx(roll) make each
        # of forward, right and down an affine function of (x, y):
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
    bearing = (_degrees(_atan2(right, f0)) if offset is None else
               lever_arm_bearing_one(f0, right, down, roll_deg, pitch_deg, offset, uav_z, yaw))
    target = bearing        # the target centre's ray when it has a finite level bearing
    fg = f0_ + fx_ * xg + fy_ * yg
    if fg > 0:
        rg = r0_ + rx_ * xg + ry_ * yg
        t = (_degrees(_atan2(rg, fg)) if offset is None else
             lever_arm_bearing_one(fg, rg, d0_ + dx_ * xg + dy_ * yg, roll_deg, pitch_deg,
                                   offset, uav_z, yaw, scale * _HALF))
        if _isfinite(t):
            target = t
    left, top, edge_r, edge_b = camera._border
    return (bearing, _degrees(_atan(down / f0)), w * h, h / w,
            1.0 if x1 <= left or y1 <= top or x2 >= edge_r or y2 >= edge_b else 0.0, target)
