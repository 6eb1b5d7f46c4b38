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
A cuboid target's box-centre bias, tabulated per camera over (u, v, log w); numpy only.

docs/camera.md, the cuboid target: the mount's up, heading averaged, scale fitted to w.
"""

import math
from typing import Any

import numpy as np

from .airframe import level_rays
from .undistort import distort_normalised, undistort_pixels

TARGET_DIMS = (0.45, 0.35, 0.25)   # length, width, height: a UGV's proportions (any scale)
HEADINGS = 16
SCALE_STEPS = 4
STEP = 1e-4                  # the local linear map's finite difference (normalised units)
GRID = (21, 16, 5)           # nodes over u (0..width), v (0..height), log w
MIN_WIDTH_FRACTION = 0.005   # the w axis: these fractions of the image width (the table of
MAX_WIDTH_FRACTION = 0.9     # a camera scaled with its boxes is the same table)
MAX_TABLES = 32              # tables kept (one per camera and mount)
_tables: dict = {}
_floor, _log = math.floor, math.log


def level_matrix(camera: Any) -> np.ndarray:
    """(3, 3) M: an optical ray (x, y, 1) -> its level (forward, right, down) with the mount."""
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    if camera._roll is not None:
        c, s = camera._roll
        xy = np.column_stack([xy[:, 0] * c - xy[:, 1] * s, xy[:, 0] * s + xy[:, 1] * c])
    f, r, d = level_rays(xy, camera.pitch_deg)
    a = np.stack([f, r, d])                              # (component, point)
    return np.column_stack([a[:, 1] - a[:, 0], a[:, 2] - a[:, 0], a[:, 0]])


def project(points: np.ndarray, camera: Any) -> np.ndarray:
    """Optical points (..., 3) -> pixels (..., 2) through the lens; NaN behind the camera."""
    z = points[..., 2]
    ok = z > 1e-3
    zs = np.where(ok, z, 1.0)
    u, v = distort_normalised((points[..., 0] / zs).ravel(), (points[..., 1] / zs).ravel(),
                              camera.fx, camera.fy, camera.cx, camera.cy, camera.coefficients,
                              camera.distortion_model)
    out = np.stack([u.reshape(z.shape), v.reshape(z.shape)], axis=-1)
    return np.where(ok[..., None], out, np.nan)


def cuboid_boxes(centre: np.ndarray, m: np.ndarray, scale: np.ndarray, camera: Any,
                 dims: tuple = TARGET_DIMS, headings: int = HEADINGS) -> np.ndarray:
    """(n, headings, 4) boxes of cuboids at level unit centres (n, 3): scale x dims, M per row."""
    sx, sy, sz = np.meshgrid([-0.5, 0.5], [-0.5, 0.5], [-0.5, 0.5], indexing='ij')
    k = np.column_stack([sx.ravel(), sy.ravel(), sz.ravel()]) * np.asarray(dims)   # (8, 3)
    turn = (np.arctan2(centre[:, 1], centre[:, 0])[:, None]
            + np.linspace(0.0, np.pi, headings, endpoint=False)[None, :])
    c, s = np.cos(turn)[..., None], np.sin(turn)[..., None]
    corners = np.stack([c * k[:, 0] - s * k[:, 1], s * k[:, 0] + c * k[:, 1],
                        np.broadcast_to(k[:, 2], c.shape[:2] + (8,))], axis=-1)
    level = centre[:, None, None, :] + scale[:, None, None, None] * corners
    pix = project(np.einsum('nji,nhkj->nhki', m, level), camera)     # optical = M^T level
    return np.concatenate([pix.min(axis=2), pix.max(axis=2)], axis=-1)


def cuboid_fit(ray: np.ndarray, centre_px: np.ndarray, width: np.ndarray, m: np.ndarray,
               camera: Any, dims: tuple = TARGET_DIMS,
               headings: int = HEADINGS) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ((n, 2) ray shifts, (n,) scales at unit range) of the cuboids behind boxes.

    ray: (n, 2) the box centres' normalised optical rays; centre_px (n, 2) their pixels;
    width (n,) the boxes' widths (px); m (n, 3, 3) each row's level_matrix. The target
    centre's ray is the box centre's less the shift. Rows whose model fails (behind the
    camera, a singular map, a target centre outside its box) are NaN.
    """
    n = len(ray)
    v = np.column_stack([ray, np.ones(n)])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    centre = np.einsum('nij,nj->ni', m, v)
    scale = np.full(n, 0.05)
    with np.errstate(invalid='ignore', divide='ignore'):
        for _ in range(SCALE_STEPS):
            span = cuboid_boxes(centre, m, scale, camera, dims, headings)
            span = span[..., 2] - span[..., 0]
            seen = np.isfinite(span)
            scale = scale * width * seen.sum(axis=1) / np.where(seen, span, 0.0).sum(axis=1)
        box = cuboid_boxes(centre, m, scale, camera, dims, headings)
        mid = np.stack([box[..., 0] + box[..., 2], box[..., 1] + box[..., 3]], axis=-1) / 2.0
        bias = mid.mean(axis=1) - centre_px
        nxy, ones = v[:, :2] / v[:, 2:], np.ones((n, 1))
        q = project(np.stack([np.column_stack([nxy, ones]),
                              np.column_stack([nxy + [STEP, 0.0], ones]),
                              np.column_stack([nxy + [0.0, STEP], ones])], axis=1), camera)
        jac = np.stack([q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]], axis=2) / STEP
        ok = ((np.abs(np.linalg.det(jac)) > 1e-12)        # the centre inside its box
              & (np.hypot(bias[:, 0], bias[:, 1]) < np.asarray(width) / 2.0))
        jac = np.where(ok[:, None, None], jac, np.eye(2))
        shift = np.linalg.solve(jac, np.where(ok[:, None], bias, 0.0)[..., None])[..., 0]
    ok &= np.isfinite(shift).all(axis=1) & np.isfinite(scale)
    return np.where(ok[:, None], shift, np.nan), np.where(ok, scale, np.nan)


def cuboid_shift(u: np.ndarray, v: np.ndarray, width: np.ndarray,
                 camera: Any) -> tuple[np.ndarray, np.ndarray]:
    """cuboid_fit of boxes centred at pixels (u, v), `width` wide, up from the mount alone."""
    u, v, width = (np.asarray(a, dtype=float).ravel() for a in (u, v, width))
    x, y = undistort_pixels(u, v, camera.fx, camera.fy, camera.cx, camera.cy, camera.d,
                            camera.distortion_model)
    m = np.broadcast_to(level_matrix(camera), (len(u), 3, 3))
    return cuboid_fit(np.column_stack([x, y]), np.column_stack([u, v]), width, m, camera)


class CuboidTable:
    """
    cuboid_shift on a grid over (u, v, log w), trilinear between the nodes.

    The nodes hold shift / a^2 and scale / a (a = w / fx, the box's width in normalised
    units: the bias grows as the target's angular size squared), so w's axis is nearly
    flat; outside the grid the edge nodes' values are used. A cell with a failed node
    gives NaN (the caller keeps the box centre's ray).
    """

    def __init__(self, camera: Any, grid: tuple = GRID):
        """Build the table of `camera` (a CameraModel with its mount)."""
        nu, nv, nw = grid
        self.fx = camera.fx
        self.du, self.dv = camera.width / (nu - 1), camera.height / (nv - 1)
        self.l0 = math.log(MIN_WIDTH_FRACTION * camera.width)
        self.dl = (math.log(MAX_WIDTH_FRACTION * camera.width) - self.l0) / (nw - 1)
        self.shape = (nu, nv, nw)
        uu, vv, ll = np.meshgrid(np.arange(nu) * self.du, np.arange(nv) * self.dv,
                                 self.l0 + np.arange(nw) * self.dl, indexing='ij')
        w = np.exp(ll.ravel())
        with np.errstate(all='ignore'):     # (a lens model's far field: NaN nodes, no warning)
            shift, scale = cuboid_shift(uu.ravel(), vv.ravel(), w, camera)
            a = w / camera.fx
            self.nodes = np.column_stack([shift / (a * a)[:, None], scale / a])  # (nu nv nw, 3)
        _fill_along_w(self.nodes.reshape(nu, nv, nw, 3))
        self.columns = tuple(self.nodes[:, q].tolist() for q in range(3))     # one-box form

    def batch(self, u: np.ndarray, v: np.ndarray,
              width: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return (shift x, shift y, scale) arrays of boxes centred at (u, v), w wide."""
        nu, nv, nw = self.shape
        i, fu = _index(np.asarray(u, dtype=float) / self.du, nu)
        j, fv = _index(np.asarray(v, dtype=float) / self.dv, nv)
        w = np.asarray(width, dtype=float)
        k, fw = _index((np.log(w) - self.l0) / self.dl, nw)
        b0 = (i * nv + j) * nw + k
        b1, b2 = b0 + nw, b0 + nv * nw
        b3 = b2 + nw
        gu, gv, gw = 1.0 - fu, 1.0 - fv, 1.0 - fw
        uv00, uv01, uv10, uv11 = gu * gv, gu * fv, fu * gv, fu * fv
        t = self.nodes
        out = [t[b0, q] * (uv00 * gw) + t[b0 + 1, q] * (uv00 * fw) + t[b1, q] * (uv01 * gw)
               + t[b1 + 1, q] * (uv01 * fw) + t[b2, q] * (uv10 * gw)
               + t[b2 + 1, q] * (uv10 * fw) + t[b3, q] * (uv11 * gw)
               + t[b3 + 1, q] * (uv11 * fw) for q in range(3)]
        a = w / self.fx
        return out[0] * (a * a), out[1] * (a * a), out[2] * a

    def one(self, u: float, v: float, width: float) -> tuple[float, float, float]:
        """Return batch() of one box as three floats (the node's path; the same arithmetic)."""
        nu, nv, nw = self.shape
        i, fu = _index_one(u / self.du, nu)
        j, fv = _index_one(v / self.dv, nv)
        k, fw = _index_one((_log(width) - self.l0) / self.dl, nw)
        b0 = (i * nv + j) * nw + k
        b1, b2 = b0 + nw, b0 + nv * nw
        b3 = b2 + nw
        gu, gv, gw = 1.0 - fu, 1.0 - fv, 1.0 - fw
        uv00, uv01, uv10, uv11 = gu * gv, gu * fv, fu * gv, fu * fv
        w000, w001, w010, w011 = uv00 * gw, uv00 * fw, uv01 * gw, uv01 * fw
        w100, w101, w110, w111 = uv10 * gw, uv10 * fw, uv11 * gw, uv11 * fw
        tx, ty, ts = self.columns
        a = width / self.fx
        aa = a * a
        return ((tx[b0] * w000 + tx[b0 + 1] * w001 + tx[b1] * w010 + tx[b1 + 1] * w011
                 + tx[b2] * w100 + tx[b2 + 1] * w101 + tx[b3] * w110 + tx[b3 + 1] * w111) * aa,
                (ty[b0] * w000 + ty[b0 + 1] * w001 + ty[b1] * w010 + ty[b1 + 1] * w011
                 + ty[b2] * w100 + ty[b2 + 1] * w101 + ty[b3] * w110 + ty[b3 + 1] * w111) * aa,
                (ts[b0] * w000 + ts[b0 + 1] * w001 + ts[b1] * w010 + ts[b1 + 1] * w011
                 + ts[b2] * w100 + ts[b2 + 1] * w101 + ts[b3] * w110 + ts[b3 + 1] * w111) * a)


def _index(f: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(cell index, fraction in [0, 1]) of grid coordinates f on n nodes (edges clamped)."""
    i = np.clip(np.floor(np.nan_to_num(f, nan=0.0, posinf=1e9, neginf=-1e9)), 0,
                n - 2).astype(int)
    return i, np.clip(f - i, 0.0, 1.0)


def _index_one(f: float, n: int) -> tuple[int, float]:
    """_index of one float."""
    i = _floor(f) if -1e9 < f < 1e9 else (n - 2 if f > 0 else 0)   # as _index: NaN 0
    i = 0 if i < 0 else (n - 2 if i > n - 2 else i)
    r = f - i
    return i, (0.0 if r < 0.0 else (1.0 if r > 1.0 else r))


def _fill_along_w(nodes: np.ndarray) -> None:
    """Give a failed node (a box too wide for the lens) the values of the next narrower one."""
    for k in range(1, nodes.shape[2]):
        bad = ~np.isfinite(nodes[:, :, k]).all(axis=-1)
        nodes[:, :, k][bad] = nodes[:, :, k - 1][bad]


def cuboid_table(camera: Any) -> CuboidTable:
    """Return the camera's CuboidTable, built on first use and kept (per camera and mount)."""
    table = getattr(camera, '_cuboid', None)     # (a camera unpickled from before: none)
    if table is None:
        key = (camera.width, camera.height, camera.fx, camera.fy, camera.cx, camera.cy,
               camera.coefficients, camera.distortion_model, camera.pitch_deg,
               camera.roll_deg)
        table = _tables.get(key)
        if table is None:
            if len(_tables) >= MAX_TABLES:
                _tables.pop(next(iter(_tables)))
            table = _tables[key] = CuboidTable(camera)
        object.__setattr__(camera, '_cuboid', table)
    return table


def half_height(scale: float) -> float:
    """Return the target's half-height per unit range along its centre ray (a fitted scale's)."""
    return scale * TARGET_DIMS[2] / 2.0
