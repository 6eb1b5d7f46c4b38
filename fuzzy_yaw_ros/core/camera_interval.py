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
The 90 % interval on another camera: its scale from that camera's own description.

The error there is the detector's pixel noise (in degrees: that camera's degrees per pixel
at the box, dpp) and what the geometry misses of the target's shape (growing with the box's
angular width theta), so each box gets sigma = ((RHO_PX dpp)^NORM + deg(rad(theta)^POWER)^NORM)
^(1 / NORM), both through the deployment camera's calibration (NORM 6: nearly the larger of
the two terms; an older model file's interval keeps its 2); the half-width is a quantile of
|error| / sigma split-conformal on the training camera (a box cut by the image's edge: a
quantile of |error| / theta). docs/camera.md, the interval on another camera. numpy only.
"""

from collections.abc import Sequence
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .camera import _roll_one, _undistort, level_coordinates, roll_rays, undistort_points

NOMINAL = 0.90
# The pixel noise's weight against the shape term, in pixels, and the shape term's power:
# the design constants of the scale (chosen on a 5 lens x 5 platform simulated grid, where
# the noise-free error grows as the box's angular width to the power 1.37; docs/camera.md).
RHO_PX = 23.0
POWER = 1.4
# How the two terms add: the NORM-norm of the pair. 6, not 2 (in quadrature): the boxes whose
# error is mostly the pixel noise (a large, fine camera's) need the width of that term, not
# less (measured on the camera bench's four recordings and the grid: docs/camera.md).
NORM = 6.0
OLD_NORM = 2.0           # the norm of a model file's interval that records none
MIN_INTERIOR = 10        # boxes inside the image a calibration needs
MIN_BORDER = 30          # border boxes the training camera needs for its own border quantile
BORDER_FALLBACK = 0.5    # else: half the box's angular width (the cut hides at most as much)
# The sampling floor (coverage_floor): a moving-block bootstrap with blocks of 150 rows
# (5 s of a 30 Hz recording: the errors' shape part follows the target's slow path).
FLOOR_BLOCK_ROWS = 150
FLOOR_DRAWS = 200
BAND = (0.87, 0.93)      # the coverage the issue asks of every pair off the diagonal


def method_text(norm: float) -> str:
    """Return the model file's words for the interval whose terms add with `norm`."""
    return (f'split conformal on the training camera of |error| / (({RHO_PX:g} px x deg per '
            f'px)^{norm:g} + deg(rad(width)^{POWER:g})^{norm:g})^(1/{norm:g}); at the border '
            '|error| / width')


def box_scales(boxes: ArrayLike, camera: Any) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (theta, dpp) of (N, 4) boxes on `camera` (a core.camera.CameraModel), degrees.

    theta: the bearing difference of the box's right and left edges at its centre row;
    dpp: the bearing difference of the pixels half a pixel either side of the centre.
    Both through the camera's intrinsics, distortion and mount (pinhole_bearing_one's
    arithmetic, batched).
    """
    b = np.asarray(boxes, dtype=float).reshape(-1, 4)
    u, v = (b[:, 0] + b[:, 2]) / 2.0, (b[:, 1] + b[:, 3]) / 2.0
    xs = np.stack([u + 0.5, u - 0.5, b[:, 2], b[:, 0]], axis=1)          # (N, 4)
    pixels = np.stack([xs, np.repeat(v[:, None], 4, axis=1)], axis=2).reshape(-1, 2)
    xy = roll_rays(undistort_points(pixels, camera), camera)
    x, forward = xy[:, 0], level_coordinates(xy, camera.pitch_deg)[2]
    bearing = np.degrees(np.arctan2(x, forward)).reshape(-1, 4)
    return np.abs(bearing[:, 2] - bearing[:, 3]), np.abs(bearing[:, 0] - bearing[:, 1])


def box_scales_one(x1: float, y1: float, x2: float, y2: float, camera: Any) -> tuple:
    """
    Return box_scales of one box as two floats (theta, dpp): the live node's path.

    The same four pixels in the same order (one OpenCV call for a lens with
    distortion, plain Python for a pinhole), so the node's interval is the
    offline one (data.uncertainty.sample_half_widths).
    """
    u, v = (x1 + x2) / 2.0, (y1 + y2) / 2.0
    if camera._distorted:
        xy = _undistort(np.array((u + 0.5, v, u - 0.5, v, x2, v, x1, v)).reshape(4, 1, 2),
                        camera).ravel().tolist()
    else:
        fx, cx, y = camera.fx, camera.cx, (v - camera.cy) / camera.fy
        xy = ((u + 0.5 - cx) / fx, y, (u - 0.5 - cx) / fx, y, (x2 - cx) / fx, y,
              (x1 - cx) / fx, y)
    if camera._roll is not None:
        xy = _roll_one(xy, camera)
    c, s = camera._cos_sin
    b0, b1, b2, b3 = (math.degrees(math.atan2(x, c - y * s)) for x, y in zip(xy[::2], xy[1::2]))
    return abs(b2 - b3), abs(b0 - b1)


def scale(theta: ArrayLike, dpp: ArrayLike, norm: float | None = None) -> np.ndarray:
    """Return sigma (degrees) of each box: the norm-norm (default NORM) of the two terms."""
    norm = NORM if norm is None else norm
    theta = np.asarray(theta, dtype=float)
    shape = np.degrees(np.radians(theta) ** POWER)
    noise = RHO_PX * np.asarray(dpp, dtype=float)
    if norm == OLD_NORM:
        return np.sqrt(noise ** 2 + shape ** 2)
    return (noise ** norm + shape ** norm) ** (1.0 / norm)


def conformal_quantile(scores: ArrayLike, nominal: float = NOMINAL) -> float:
    """Return the split-conformal quantile: the ceil((n + 1) nominal)-th smallest score."""
    s = np.sort(np.asarray(scores, dtype=float).reshape(-1))
    if len(s) == 0 or not np.isfinite(s).all():
        raise ValueError('a conformal quantile needs finite scores')
    return float(s[min(len(s), math.ceil((len(s) + 1) * nominal)) - 1])


class CameraInterval:
    """
    The interval of a camera model on a camera it was not fitted on.

    quantile_ (of |error| / scale inside the image), border_quantile_ (of
    |error| / theta at the border), n_calibration_, n_border_ (0: the fallback),
    norm_ (the scale's: NORM, or OLD_NORM for an older model file's interval).
    """

    def __init__(self, quantile: float, border_quantile: float, n_calibration: int,
                 n_border: int = 0, norm: float | None = None):
        self.quantile_ = float(quantile)
        self.border_quantile_ = float(border_quantile)
        self.n_calibration_ = int(n_calibration)
        self.n_border_ = int(n_border)
        self.norm_ = float(NORM if norm is None else norm)

    def half_width(self, theta: ArrayLike, dpp: ArrayLike, border: ArrayLike) -> np.ndarray:
        """Return the 90 % half-width (degrees) of each box."""
        theta = np.asarray(theta, dtype=float)
        inner = self.quantile_ * scale(theta, dpp, self.norm_)
        return np.where(np.asarray(border, dtype=bool), self.border_quantile_ * theta, inner)

    def half_width_one(self, x1: float, y1: float, x2: float, y2: float, camera: Any) -> float:
        """Return the 90 % half-width (degrees) of one box on `camera` (box_scales_one)."""
        theta, dpp = box_scales_one(x1, y1, x2, y2, camera)
        left, top, right, bottom = camera._border      # camera_features' at_border
        if x1 <= left or y1 <= top or x2 >= right or y2 >= bottom:
            return self.border_quantile_ * theta
        shape = math.degrees(math.radians(theta) ** POWER)
        norm = self.norm_
        if norm == OLD_NORM:
            return self.quantile_ * math.sqrt((RHO_PX * dpp) ** 2 + shape ** 2)
        return self.quantile_ * ((RHO_PX * dpp) ** norm + shape ** norm) ** (1.0 / norm)

    def to_dict(self) -> dict[str, Any]:
        """Return the model file's record."""
        return {'method': method_text(self.norm_), 'nominal': NOMINAL, 'quantile': self.quantile_,
                'border_quantile': self.border_quantile_,
                'n_calibration': self.n_calibration_, 'n_border': self.n_border_,
                'rho_px': RHO_PX, 'power': POWER, 'norm': self.norm_}


def calibrate_camera_interval(abs_error: ArrayLike, theta: ArrayLike, dpp: ArrayLike,
                              border: ArrayLike,
                              fallback: CameraInterval | None = None) -> CameraInterval:
    """
    Return the CameraInterval whose quantiles these errors give (split conformal).

    Border boxes set their own quantile when there are MIN_BORDER of them; else
    `fallback`'s (a recalibration keeps the training camera's), else BORDER_FALLBACK.
    """
    e = np.abs(np.asarray(abs_error, dtype=float).reshape(-1))
    theta = np.asarray(theta, dtype=float).reshape(-1)
    border = np.asarray(border, dtype=bool).reshape(-1)
    inner = ~border
    if inner.sum() < MIN_INTERIOR:
        raise ValueError(f'the interval needs at least {MIN_INTERIOR} boxes inside the image, '
                         f'got {int(inner.sum())}')
    q = conformal_quantile(e[inner] / scale(theta[inner], np.asarray(dpp)[inner]))
    if border.sum() >= MIN_BORDER:
        return CameraInterval(q, conformal_quantile(e[border] / theta[border]), len(e),
                              int(border.sum()))
    if fallback is not None:
        return CameraInterval(q, fallback.border_quantile_, len(e), fallback.n_border_)
    return CameraInterval(q, BORDER_FALLBACK, len(e), 0)


def _block_draw(rng: np.random.Generator, s: np.ndarray, block: int) -> np.ndarray:
    """Return one moving-block bootstrap draw of `s` (same length, blocks of `block` rows)."""
    n = len(s)
    block = min(block, n)
    starts = rng.integers(0, n - block + 1, math.ceil(n / block))
    return s[(starts[:, None] + np.arange(block)).ravel()[:n]]


def coverage_floor(scores: Sequence[ArrayLike], block: int = FLOOR_BLOCK_ROWS,
                   draws: int = FLOOR_DRAWS, seed: int = 0) -> dict[str, Any]:
    """
    Return what the sessions' own sampling leaves of the coverage band off the diagonal.

    scores: per session, its rows' |error| / scale (in recording order). Each session's
    own 90 % scale (the conformal quantile of its scores) and its spread under a
    moving-block bootstrap (a relative sd); then the null of an exact common scale
    (each session's scores divided by its own quantile) is drawn `draws` times: the
    quantile calibrated on a draw of session i, the coverage on an independent draw
    of session j, and the pairs i != j inside BAND counted. An interval whose scale
    were exactly right on every camera is expected to get that many pairs in band.
    """
    rng = np.random.default_rng(seed)
    s = [np.asarray(v, dtype=float).reshape(-1) for v in scores]
    own = np.array([conformal_quantile(v) for v in s])
    sd = [float(np.std([conformal_quantile(_block_draw(rng, v, block)) for _ in range(draws)])
                / q) for v, q in zip(s, own)]
    null = [v / q for v, q in zip(s, own)]
    counts = []
    for _ in range(draws):
        q = [conformal_quantile(_block_draw(rng, v, block)) for v in null]
        test = [_block_draw(rng, v, block) for v in null]
        counts.append(sum(BAND[0] <= float(np.mean(test[j] <= q[i])) <= BAND[1]
                          for i in range(len(s)) for j in range(len(s)) if i != j))
    c = np.array(counts)
    return {'block_rows': block, 'draws': draws, 'band': list(BAND),
            'own_scale_over_median': (own / np.median(own)).tolist(),
            'own_scale_spread': float(own.max() / own.min()),
            'own_scale_sd': sd, 'pairs': len(s) * (len(s) - 1),
            'exact_scale_pairs_in_band_median': float(np.median(c)),
            'exact_scale_pairs_in_band_p10': float(np.quantile(c, 0.1)),
            'exact_scale_pairs_in_band_p90': float(np.quantile(c, 0.9)),
            'exact_scale_all_in_band_share': float(np.mean(c == len(s) * (len(s) - 1)))}
