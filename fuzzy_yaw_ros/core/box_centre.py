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


def target_ray_one(x0: float, y0: float, xl: float, yl: float, xr: float, yr: float,
                   xt: float, yt: float, xb: float, yb: float, u0: float, v0: float,
                   camera: Any) -> tuple[float, float]:
    """Return target_rays of one box in plain Python (rays_one's ten floats, its centre)."""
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
    fx, fy = camera.fx, camera.fy
    q = ((vx + ta * ex, vy, vz + ta * ez), (vx - ta * ex, vy, vz - ta * ez),
         (vx + tb * eyx, vy + tb * eyy, vz + tb * eyz),
         (vx - tb * eyx, vy - tb * eyy, vz - tb * eyz))
    for px, py, pz in q:
        if not pz > MIN_FORWARD * math.sqrt(px * px + py * py + pz * pz):
            return x0, y0
    norm = [(px / pz, py / pz) for px, py, pz in q]
    if camera._distorted:
        d = (camera.coefficients if camera.distortion_model == 'equidistant'
             else _coefficients8(camera))
        pix = [distort_one(nx, ny, camera, d) for nx, ny in norm]
    else:
        cx, cy = camera.cx, camera.cy
        pix = [(nx * fx + cx, ny * fy + cy) for nx, ny in norm]
    (p0u, p0v), (p1u, p1v), (p2u, p2v), (p3u, p3v) = pix
    bu = (min(p0u, p1u, p2u, p3u) + max(p0u, p1u, p2u, p3u)) / 2.0 - u0
    bv = (min(p0v, p1v, p2v, p3v) + max(p0v, p1v, p2v, p3v)) / 2.0 - v0
    a00, a10, a01, a11 = p0u - p1u, p0v - p1v, p2u - p3u, p2v - p3v
    det = a00 * a11 - a01 * a10
    if not abs(det) > 1e-12:
        return x0, y0
    k0, k1 = (a11 * bu - a01 * bv) / det, (a00 * bv - a10 * bu) / det
    sx = (norm[0][0] - norm[1][0]) * k0 + (norm[2][0] - norm[3][0]) * k1
    sy = (norm[0][1] - norm[1][1]) * k0 + (norm[2][1] - norm[3][1]) * k1
    if not (math.isfinite(sx) and math.isfinite(sy)):
        return x0, y0
    return x0 - sx, y0 - sy
