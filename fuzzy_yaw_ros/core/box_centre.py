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
A flat cross's box-centre bias (core/cuboid.py's comparison, bench/transfer_cuboid.py).

Four rays at the box's angular half-width and half-height either side of the centre ray
(docs/camera.md, the box centre's bias): exact for a sphere. numpy only.
"""

from typing import Any

import numpy as np

from .undistort import distort_normalised

MIN_FORWARD = 1e-3       # a cross ray flatter than this (a fisheye near 90 deg): no correction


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
