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
Lens undistortion and distortion in numpy: OpenCV's iterations, without OpenCV.

core.camera uses these when OpenCV is not installed. plumb_bob and rational_polynomial: the
fixed-point iteration of undistortPoints; equidistant: the Newton iteration of
fisheye::undistortPoints (NaN where it fails). Stopping rules, agreement with OpenCV 4.6 and
5.x: docs/camera.md, undistortion.
"""

import numpy as np

# OpenCV's termination criterion as core.camera passes it: at most 100 steps, and stop once
# the point re-distorts to within 1e-8 px (equidistant: once the Newton step is below 1e-8).
MAX_COUNT = 100
EPS = 1e-8


def _coefficients(d, n):
    """D padded with zeros to `n` coefficients."""
    d = tuple(float(v) for v in d)
    return d + (0.0,) * (n - len(d))


def undistort_pixels(u: np.ndarray, v: np.ndarray, fx: float, fy: float, cx: float, cy: float,
                     d: tuple[float, ...], model: str, max_count: int = MAX_COUNT,
                     eps: float = EPS) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (u, v) (equal-length 1-d arrays) -> normalised undistorted (x, y) arrays."""
    u = np.asarray(u, dtype=float).ravel()
    v = np.asarray(v, dtype=float).ravel()
    if model == 'equidistant':
        return _undistort_equidistant(u, v, fx, fy, cx, cy, _coefficients(d, 4), max_count,
                                      eps)
    return _undistort_radial(u, v, fx, fy, cx, cy, _coefficients(d, 8), max_count, eps)


def _undistort_radial(u, v, fx, fy, cx, cy, k, max_count, eps):
    """Run OpenCV's cvUndistortPointsInternal without R, P and tilt on many points at once."""
    k1, k2, p1, p2, k3, k4, k5, k6 = k
    ifx, ify = 1.0 / fx, 1.0 / fy
    x0, y0 = (u - cx) * ifx, (v - cy) * ify
    x, y = x0.copy(), y0.copy()
    todo = np.arange(len(u))     # the points still iterating
    for _ in range(max_count):
        if not todo.size:
            break
        xa, ya, xa0, ya0 = x[todo], y[todo], x0[todo], y0[todo]
        r2 = xa * xa + ya * ya
        icdist = (1 + ((k6 * r2 + k5) * r2 + k4) * r2) / (1 + ((k3 * r2 + k2) * r2 + k1) * r2)
        folded = icdist < 0      # OpenCV: give the distorted point back and stop
        delta_x = 2 * p1 * xa * ya + p2 * (r2 + 2 * xa * xa)
        delta_y = p1 * (r2 + 2 * ya * ya) + 2 * p2 * xa * ya
        xa = np.where(folded, xa0, (xa0 - delta_x) * icdist)
        ya = np.where(folded, ya0, (ya0 - delta_y) * icdist)
        x[todo], y[todo] = xa, ya
        # Re-distort and compare in pixels, as OpenCV's EPS criterion does.
        r2 = xa * xa + ya * ya
        r4 = r2 * r2
        r6 = r4 * r2
        a1 = 2 * xa * ya
        cdist = 1 + k1 * r2 + k2 * r4 + k3 * r6
        icdist2 = 1. / (1 + k4 * r2 + k5 * r4 + k6 * r6)
        xd = xa * cdist * icdist2 + p1 * a1 + p2 * (r2 + 2 * xa * xa)
        yd = ya * cdist * icdist2 + p1 * (r2 + 2 * ya * ya) + p2 * a1
        ex, ey = xd * fx + cx - u[todo], yd * fy + cy - v[todo]
        error = np.sqrt(ex * ex + ey * ey)
        todo = todo[~(folded | (error < eps))]
    return x, y


def _undistort_equidistant(u, v, fx, fy, cx, cy, k, max_count, eps):
    """Run OpenCV's fisheye::undistortPoints without R and P on many points at once."""
    k1, k2, k3, k4 = k
    px, py = (u - cx) / fx, (v - cy) / fy
    theta_d = np.minimum(np.maximum(-np.pi / 2, np.sqrt(px * px + py * py)), np.pi / 2)
    theta = theta_d.copy()
    converged = ~(theta_d > eps)          # at the centre: nothing to iterate
    todo = np.flatnonzero(~converged)
    for _ in range(max_count):
        if not todo.size:
            break
        t = theta[todo]
        t2 = t * t
        t4 = t2 * t2
        t6 = t4 * t2
        t8 = t6 * t2
        k1t2, k2t4, k3t6, k4t8 = k1 * t2, k2 * t4, k3 * t6, k4 * t8
        fix = ((t * (1 + k1t2 + k2t4 + k3t6 + k4t8) - theta_d[todo])
               / (1 + 3 * k1t2 + 5 * k2t4 + 7 * k3t6 + 9 * k4t8))
        theta[todo] = t - fix
        done = np.abs(fix) < eps
        converged[todo[done]] = True
        todo = todo[~done]
    with np.errstate(divide='ignore', invalid='ignore'):
        scale = np.where(theta_d > eps, np.tan(theta) / theta_d, 0.0)  # OpenCV's 0 there
    flipped = ((theta_d < 0) & (theta > 0)) | ((theta_d > 0) & (theta < 0))
    scale = np.where(converged & ~flipped, scale, np.nan)
    return px * scale, py * scale


def distort_normalised(x: np.ndarray, y: np.ndarray, fx: float, fy: float, cx: float, cy: float,
                       d: tuple[float, ...], model: str) -> tuple[np.ndarray, np.ndarray]:
    """Normalised ideal (x, y) arrays -> pixel (u, v) arrays: OpenCV's projectPoints at z = 1."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if model == 'equidistant':
        k1, k2, k3, k4 = _coefficients(d, 4)
        r = np.sqrt(x * x + y * y)
        theta = np.arctan(r)
        t2 = theta * theta
        theta_d = theta * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
        with np.errstate(divide='ignore', invalid='ignore'):
            scale = np.where(r > 1e-8, theta_d / r, 1.0)
        return x * scale * fx + cx, y * scale * fy + cy
    k1, k2, p1, p2, k3, k4, k5, k6 = _coefficients(d, 8)
    r2 = x * x + y * y
    radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return xd * fx + cx, yd * fy + cy
