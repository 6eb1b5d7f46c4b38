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
The box centre's bias: where a target's centre projects, given its bounding box.

Under an affine projection the box centre of a centrally symmetric target is its centre's
image; perspective and lens distortion move it by about the target's angular size squared.
The bias is measured on four rays at the box's angular half-width and half-height either
side of the centre ray (docs/camera.md, the box centre's bias). numpy and plain Python only.
"""

import math
from typing import Any

import numpy as np

from .undistort import distort_normalised

MIN_FORWARD = 1e-3       # a cross ray flatter than this (a fisheye near 90 deg): no correction


def _coefficients8(camera):
    """Return a plumb_bob / rational_polynomial camera's D as eight coefficients."""
    d = tuple(camera.coefficients)
    return d + (0.0,) * (8 - len(d))


def distort_one(x: float, y: float, camera: Any, d: tuple | None = None) -> tuple[float, float]:
    """Return the pixel of one normalised ideal point: core.undistort.distort_normalised."""
    fx, fy, cx, cy = camera.fx, camera.fy, camera.cx, camera.cy
    if camera.distortion_model == 'equidistant':
        k1, k2, k3, k4 = camera.coefficients if d is None else d
        r = math.sqrt(x * x + y * y)
        theta = math.atan(r)
        t2 = theta * theta
        theta_d = theta * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
        scale = theta_d / r if r > 1e-8 else 1.0
        return x * scale * fx + cx, y * scale * fy + cy
    k1, k2, p1, p2, k3, k4, k5, k6 = _coefficients8(camera) if d is None else d
    r2 = x * x + y * y
    radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return xd * fx + cx, yd * fy + cy


def _tan_half(c):
    """tan(acos(c) / 2) of the cosine c between two unit rays."""
    return np.sqrt(np.maximum(1.0 - c, 0.0) / np.maximum(1.0 + c, 1e-300))


def target_rays(rays: np.ndarray, centre_px: np.ndarray, camera: Any) -> np.ndarray:
    """
    Return (N, 2) normalised rays of the target centres behind the boxes.

    rays: (N, 5, 2) normalised undistorted rays of each box centre and its left,
    right, top and bottom edge midpoints (camera_features' five points);
    centre_px: (N, 2) the box centres in pixels. The centre ray v is turned by
    the box's angular half-width a either way along the image's x (ex = (0, 1, 0)
    x v, normalised) and by its half-height b along ey = v x ex; the four rays
    v +- tan(a) ex, v +- tan(b) ey go through the lens, and the centre of their
    box minus the box centre is the bias. The target's pixel is the box centre
    less the bias, taken back to a ray by the lens's local linear map (from the
    four rays' pixel and normalised differences). A box whose four rays are not
    all in front of the camera, or whose map is singular, keeps its centre ray.
    """
    r = np.asarray(rays, dtype=float).reshape(-1, 5, 2)
    n = len(r)
    v = np.concatenate([r, np.ones((n, 5, 1))], axis=2)
    v /= np.linalg.norm(v, axis=2, keepdims=True)
    centre = v[:, 0]
    ta = _tan_half((v[:, 1] * v[:, 2]).sum(axis=1))
    tb = _tan_half((v[:, 3] * v[:, 4]).sum(axis=1))
    ex = np.column_stack([centre[:, 2], np.zeros(n), -centre[:, 0]])
    ex /= np.linalg.norm(ex, axis=1, keepdims=True)
    ey = np.cross(centre, ex)
    cross = np.stack([centre + ta[:, None] * ex, centre - ta[:, None] * ex,
                      centre + tb[:, None] * ey, centre - tb[:, None] * ey], axis=1)
    ok = ((cross[..., 2] > MIN_FORWARD * np.linalg.norm(cross, axis=2)).all(axis=1)
          & np.isfinite(cross).all(axis=(1, 2)))
    safe = np.where(ok[:, None, None], cross, 1.0)
    norm = safe[..., :2] / safe[..., 2:]                                   # (N, 4, 2)
    u, w = distort_normalised(norm[..., 0].ravel(), norm[..., 1].ravel(), camera.fx, camera.fy,
                              camera.cx, camera.cy, camera.coefficients, camera.distortion_model)
    pix = np.column_stack([u, w]).reshape(n, 4, 2)
    bias = (pix.min(axis=1) + pix.max(axis=1)) / 2.0 - np.asarray(centre_px, dtype=float)
    dp = np.stack([pix[:, 0] - pix[:, 1], pix[:, 2] - pix[:, 3]], axis=2)   # columns: a, b
    dn = np.stack([norm[:, 0] - norm[:, 1], norm[:, 2] - norm[:, 3]], axis=2)
    det = dp[:, 0, 0] * dp[:, 1, 1] - dp[:, 0, 1] * dp[:, 1, 0]
    ok &= np.abs(det) > 1e-12
    det = np.where(ok, det, 1.0)
    # dp^-1 bias, then dn times it: the normalised shift of the bias.
    k0 = (dp[:, 1, 1] * bias[:, 0] - dp[:, 0, 1] * bias[:, 1]) / det
    k1 = (dp[:, 0, 0] * bias[:, 1] - dp[:, 1, 0] * bias[:, 0]) / det
    shift = np.column_stack([dn[:, 0, 0] * k0 + dn[:, 0, 1] * k1,
                             dn[:, 1, 0] * k0 + dn[:, 1, 1] * k1])
    ok &= np.isfinite(shift).all(axis=1)
    return np.where(ok[:, None], r[:, 0] - np.where(ok[:, None], shift, 0.0), r[:, 0])


def lens_one(camera: Any) -> tuple | None:
    """
    Return what target_ray_one needs of a lens, made once per camera (CameraModel keeps it).

    None for a camera without distortion (a linear map to pixels); else (equidistant,
    rational, fx, fy, cx, cy, D), D as four floats (equidistant) or as eight with p1 and
    p2 doubled (2 p1, 2 p2: the products distort_normalised forms first), rational False
    when D's denominator coefficients are all zero (it is then exactly 1).
    """
    if not camera._distorted:
        return None
    if camera.distortion_model == 'equidistant':
        return (True, False, camera.fx, camera.fy, camera.cx, camera.cy,
                tuple(camera.coefficients))
    k1, k2, p1, p2, k3, k4, k5, k6 = _coefficients8(camera)
    return (False, any(v != 0.0 for v in (k4, k5, k6)), camera.fx, camera.fy, camera.cx,
            camera.cy, (k1, k2, 2 * p1, 2 * p2, k3, k4, k5, k6))


def _pixels(lens, x0, y0, x1, y1, x2, y2, x3, y3):
    """distort_one of four normalised points with lens_one's constants: eight floats."""
    equidistant, rational, fx, fy, cx, cy, d = lens
    if equidistant:
        out = []
        for x, y in ((x0, y0), (x1, y1), (x2, y2), (x3, y3)):
            r = math.sqrt(x * x + y * y)
            theta = math.atan(r)
            t2 = theta * theta
            theta_d = theta * (1 + t2 * (d[0] + t2 * (d[1] + t2 * (d[2] + t2 * d[3]))))
            scale = theta_d / r if r > 1e-8 else 1.0
            out += (x * scale * fx + cx, y * scale * fy + cy)
        return out
    k1, k2, p1x2, p2x2, k3, k4, k5, k6 = d
    s0, s1, s2, s3 = x0 * x0 + y0 * y0, x1 * x1 + y1 * y1, x2 * x2 + y2 * y2, x3 * x3 + y3 * y3
    r0 = 1 + s0 * (k1 + s0 * (k2 + s0 * k3))
    r1 = 1 + s1 * (k1 + s1 * (k2 + s1 * k3))
    r2 = 1 + s2 * (k1 + s2 * (k2 + s2 * k3))
    r3 = 1 + s3 * (k1 + s3 * (k2 + s3 * k3))
    if rational:     # else the denominator is exactly 1.0: the same bits without it
        r0 /= 1 + s0 * (k4 + s0 * (k5 + s0 * k6))
        r1 /= 1 + s1 * (k4 + s1 * (k5 + s1 * k6))
        r2 /= 1 + s2 * (k4 + s2 * (k5 + s2 * k6))
        r3 /= 1 + s3 * (k4 + s3 * (k5 + s3 * k6))
    p1, p2 = p1x2 / 2, p2x2 / 2
    return ((x0 * r0 + p1x2 * x0 * y0 + p2 * (s0 + 2 * x0 * x0)) * fx + cx,
            (y0 * r0 + p1 * (s0 + 2 * y0 * y0) + p2x2 * x0 * y0) * fy + cy,
            (x1 * r1 + p1x2 * x1 * y1 + p2 * (s1 + 2 * x1 * x1)) * fx + cx,
            (y1 * r1 + p1 * (s1 + 2 * y1 * y1) + p2x2 * x1 * y1) * fy + cy,
            (x2 * r2 + p1x2 * x2 * y2 + p2 * (s2 + 2 * x2 * x2)) * fx + cx,
            (y2 * r2 + p1 * (s2 + 2 * y2 * y2) + p2x2 * x2 * y2) * fy + cy,
            (x3 * r3 + p1x2 * x3 * y3 + p2 * (s3 + 2 * x3 * x3)) * fx + cx,
            (y3 * r3 + p1 * (s3 + 2 * y3 * y3) + p2x2 * x3 * y3) * fy + cy)


def target_ray_one(x0: float, y0: float, xl: float, yl: float, xr: float, yr: float,
                   xt: float, yt: float, xb: float, yb: float, u0: float, v0: float,
                   camera: Any) -> tuple[float, float]:
    """
    Return target_rays of one box in plain Python (rays_one's ten floats, its centre).

    target_rays' arithmetic for one box (the node's path): the half-angle tangents from one
    root of |a|^2 |b|^2 each, the cross rays' length sqrt(1 + t^2), the lens's constants
    made once (lens_one), without distortion the bias divided by f, min() and max() as
    comparisons (every message); equal to target_rays within 1e-12.
    """
    sqrt = math.sqrt
    # tan(angle / 2) between rays a and b: sqrt((|a||b| - a.b) / (|a||b| + a.b))
    m = sqrt((xl * xl + yl * yl + 1.0) * (xr * xr + yr * yr + 1.0))
    dot = xl * xr + yl * yr + 1.0
    num, den = m - dot, m + dot     # max(num, 0.0), max(den, 1e-300) as max() compares
    ta = sqrt((0.0 if 0.0 > num else num) / (1e-300 if 1e-300 > den else den))
    m = sqrt((xt * xt + yt * yt + 1.0) * (xb * xb + yb * yb + 1.0))
    dot = xt * xb + yt * yb + 1.0
    num, den = m - dot, m + dot
    tb = sqrt((0.0 if 0.0 > num else num) / (1e-300 if 1e-300 > den else den))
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
        sx = (_mid(n0x, n1x, n2x, n3x) * fx + camera.cx - u0) / fx
        sy = (_mid(n0y, n1y, n2y, n3y) * fy + camera.cy - v0) / fy
    else:
        p0u, p0v, p1u, p1v, p2u, p2v, p3u, p3v = _pixels(lens, n0x, n0y, n1x, n1y, n2x, n2y,
                                                         n3x, n3y)
        bu = _mid(p0u, p1u, p2u, p3u) - u0
        bv = _mid(p0v, p1v, p2v, p3v) - v0
        a00, a10, a01, a11 = p0u - p1u, p0v - p1v, p2u - p3u, p2v - p3v
        det = a00 * a11 - a01 * a10
        if not abs(det) > 1e-12:
            return x0, y0
        k0, k1 = (a11 * bu - a01 * bv) / det, (a00 * bv - a10 * bu) / det
        sx = (n0x - n1x) * k0 + (n2x - n3x) * k1
        sy = (n0y - n1y) * k0 + (n2y - n3y) * k1
    if not (math.isfinite(sx) and math.isfinite(sy)):
        return x0, y0
    return x0 - sx, y0 - sy


def _mid(a: float, b: float, c: float, d: float) -> float:
    """(min(a, b, c, d) + max(a, b, c, d)) / 2 by comparisons as min() and max() make them."""
    lo = b if b < a else a
    lo = c if c < lo else lo
    lo = d if d < lo else lo
    hi = b if b > a else a
    hi = c if c > hi else hi
    hi = d if d > hi else hi
    return (lo + hi) / 2.0
