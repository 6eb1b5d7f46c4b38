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
A cuboid target for the box centre's bias, measured offline against the shipped flat cross.

Usage: .venv/bin/python bench/transfer_cuboid.py [--seconds 40] [--seed 1] [--work DIR]

The shipped target bearing (core/box_centre.py) takes the bias of a flat cross at the box's
angular half-width and half-height. Here the target is a cuboid standing on the floor
(proportions --dims, length x width x height; its heading unknown: the bias is averaged over
--headings headings in 0-180 deg) centred on the box centre's ray, levelled with the mount and
the airframe attitude (the platform columns), its scale at unit range fitted so its box is as
wide as the detector's. The bias is the centre of its box through the lens less the image of
the ray, taken back to a ray by the lens's local linear map, as the flat model does. With the
camera's height the fitted scale also gives the target centre's height, used for the lever
arm's range in place of core.airframe's fixed TARGET_CENTRE_HEIGHT_M ("cuboid + height").

For each of bench/camera_transfer.py's five sessions it prints the MAE of the attitude-aware
pinhole bearing (the box centre's, the comparison of the transfer target) and, for the
interior boxes, each target bearing's MAE less the pinhole's: a camera whose difference is
negative is below the pinhole in the transfer matrix's column (another camera's model uses
the target bearing alone there, docs/camera.md). Nothing here is used by the package.
"""

import argparse
from pathlib import Path
import sys
import tempfile

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from camera_transfer import sessions  # noqa: E402
from fuzzy_yaw_ros.core.airframe import (  # noqa: E402
    airframe_rotation, CAM_X, CAM_Z, level_rays, lever_arm_bearing_deg, PITCH, ROLL,
    TARGET_CENTRE_HEIGHT_M, UAV_Z)
from fuzzy_yaw_ros.core.camera import roll_rays, undistort_points  # noqa: E402
from fuzzy_yaw_ros.core.undistort import distort_normalised  # noqa: E402
from fuzzy_yaw_ros.data.cameras import usable_camera_samples  # noqa: E402
from fuzzy_yaw_ros.data.recording import extract_samples  # noqa: E402
from fuzzy_yaw_ros.data.simulator import simulate, write_bag  # noqa: E402
import numpy as np  # noqa: E402

DIMS = (0.45, 0.35, 0.25)      # the simulated UGV's proportions (each session scales them)
HEADINGS = 16
SCALE_STEPS = 4
STEP = 1e-4                    # the local linear map's finite difference (normalised units)


def level_matrix(camera, platform, n: int) -> np.ndarray:
    """(n, 3, 3) M: an optical ray (x, y, 1) -> its level (forward, right, down), per row."""
    xy = roll_rays(np.tile([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], (n, 1)), camera)
    f, r, d = (a.reshape(n, 3) for a in level_rays(xy, camera.pitch_deg, platform, 3,
                                                   camera.yaw_deg))
    at = np.stack([f, r, d], axis=1)                    # (n, component, point)
    return np.stack([at[..., 1] - at[..., 0], at[..., 2] - at[..., 0], at[..., 0]], axis=2)


def project(points: np.ndarray, camera) -> np.ndarray:
    """Optical points (..., 3) -> pixels (..., 2) through the lens; NaN behind the camera."""
    z = points[..., 2]
    ok = z > 1e-3
    zs = np.where(ok, z, 1.0)
    u, v = distort_normalised((points[..., 0] / zs).ravel(), (points[..., 1] / zs).ravel(),
                              camera.fx, camera.fy, camera.cx, camera.cy, camera.coefficients,
                              camera.distortion_model)
    out = np.stack([u.reshape(z.shape), v.reshape(z.shape)], axis=-1)
    return np.where(ok[..., None], out, np.nan)


def cuboid_boxes(centre: np.ndarray, m: np.ndarray, scale: np.ndarray, camera,
                 dims=DIMS, headings: int = HEADINGS) -> np.ndarray:
    """(n, headings, 4) boxes of cuboids at level unit centres `centre` (n, 3), scale x dims."""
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


def _pixel_jacobian(v: np.ndarray, camera) -> np.ndarray:
    """(n, 2, 2) d pixel / d normalised (x, y) at the unit rays v (n, 3)."""
    n = v[:, :2] / v[:, 2:]
    ones = np.ones((len(v), 1))
    q = project(np.stack([np.column_stack([n, ones]), np.column_stack([n + [STEP, 0.0], ones]),
                          np.column_stack([n + [0.0, STEP], ones])], axis=1), camera)
    return np.stack([q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]], axis=2) / STEP


def cuboid_target(boxes: np.ndarray, camera, platform, dims=DIMS,
                  headings: int = HEADINGS) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ((n, 2) target centre rays, (n,) cuboid scale at unit range) of pixel boxes.

    Rows whose model fails (behind the camera, a singular map) keep the box centre's ray.
    """
    b = np.asarray(boxes, dtype=float).reshape(-1, 4)
    x1, y1, x2, y2 = b.T
    xc, yc = (x1 + x2) / 2.0, (y1 + y2) / 2.0
    ray = undistort_points(np.column_stack([xc, yc]), camera)
    n = len(b)
    m = level_matrix(camera, platform, n)
    v = np.column_stack([ray, np.ones(n)])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    centre = np.einsum('nij,nj->ni', m, v)
    scale = np.full(n, 0.05)
    with np.errstate(invalid='ignore', divide='ignore'):
        for _ in range(SCALE_STEPS):
            box = cuboid_boxes(centre, m, scale, camera, dims, headings)
            scale = scale * (x2 - x1) / np.nanmean(box[..., 2] - box[..., 0], axis=1)
        box = cuboid_boxes(centre, m, scale, camera, dims, headings)
        mid = np.stack([box[..., 0] + box[..., 2], box[..., 1] + box[..., 3]], axis=-1) / 2.0
        bias = mid.mean(axis=1) - np.column_stack([xc, yc])
        jac = _pixel_jacobian(v, camera)
        ok = np.isfinite(bias).all(axis=1) & (np.abs(np.linalg.det(jac)) > 1e-12)
        jac = np.where(ok[:, None, None], jac, np.eye(2))
        shift = np.linalg.solve(jac, np.where(ok[:, None], bias, 0.0)[..., None])[..., 0]
    return ray - shift, np.where(ok, scale, np.nan)


def centre_height_bearing(xy: np.ndarray, scale: np.ndarray, camera, platform,
                          dims=DIMS) -> np.ndarray:
    """
    lever_arm_bearing_deg of target rays `xy` with the cuboid's own centre height.

    The camera is at h = uav_z + the levelled offset's z above the floor; the cuboid (its
    height dims[2] x scale x range) stands on the floor, so its centre's range along the unit
    ray (down component d) is t = h / (d + scale dims[2] / 2) and its height t scale dims[2] / 2.
    """
    forward, right, down = level_rays(roll_rays(xy, camera), camera.pitch_deg, platform, 1,
                                      camera.yaw_deg)
    p = np.asarray(platform, dtype=float)
    arm = np.einsum('nij,nj->ni', airframe_rotation(p[:, ROLL], p[:, PITCH]),
                    np.nan_to_num(p[:, CAM_X:CAM_Z + 1]))
    norm = np.sqrt(forward ** 2 + right ** 2 + down ** 2)
    half = scale * dims[2] / 2.0
    t = (p[:, UAV_Z] + arm[:, 2]) / (down / norm + half)
    shifted = p.copy()          # the fixed centre height's formula with this row's height
    shifted[:, UAV_Z] = p[:, UAV_Z] - t * half + TARGET_CENTRE_HEIGHT_M
    good = np.isfinite(shifted[:, UAV_Z])
    shifted[~good, UAV_Z] = p[~good, UAV_Z]
    return lever_arm_bearing_deg(forward, right, down, shifted, camera.yaw_deg)


def compare(samples, dims=DIMS, headings: int = HEADINGS) -> dict:
    """{pinhole MAE, flat, cuboid, cuboid + height: target bearing MAE less the pinhole's}."""
    s, f, _ = usable_camera_samples(samples, 'the cuboid comparison')
    cam = s.cameras[0]
    assert (s.camera_index == 0).all(), 'one camera per session'
    y, inner = s.yaw_deg, f[:, 4] == 0
    pin = np.abs(f[:, 0] - y)
    xy, scale = cuboid_target(s.boxes, cam, s.platform, dims, headings)
    forward, right, down = level_rays(roll_rays(xy, cam), cam.pitch_deg, s.platform, 1,
                                      cam.yaw_deg)
    cuboid = lever_arm_bearing_deg(forward, right, down, s.platform, cam.yaw_deg)
    height = centre_height_bearing(xy, scale, cam, s.platform, dims)
    out = {'pinhole_mae': float(pin.mean())}
    for key, b in (('flat', f[:, 5]), ('cuboid', cuboid), ('cuboid_height', height)):
        b = np.where(inner & np.isfinite(b), b, f[:, 0])
        out[key] = float(np.abs(b - y).mean() - pin.mean())
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--seconds', type=float, default=40.0)
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--work', default=None, help='keep the bags here (default: a temp dir)')
    ap.add_argument('--headings', type=int, default=HEADINGS)
    ap.add_argument('--dims', type=float, nargs=3, default=DIMS)
    args = ap.parse_args()
    work = Path(args.work or tempfile.mkdtemp(prefix='transfer_cuboid.'))
    print(f"{args.seconds:g} s, seed {args.seed}: target bearing MAE less the pinhole's (deg)")
    below = {'flat': 0, 'cuboid': 0, 'cuboid_height': 0}
    for name, cfg in sessions(args.seconds, args.seed).items():
        bag = work / name
        if not bag.exists():
            write_bag(simulate(cfg), bag, tf_static='/tf_static')
        samples, _ = extract_samples([bag], progress=False)
        r = compare(samples, tuple(args.dims), args.headings)
        print(f'  {name:12s} pinhole {r["pinhole_mae"]:.4f}: flat {r["flat"]:+.4f}  cuboid '
              f'{r["cuboid"]:+.4f}  cuboid + height {r["cuboid_height"]:+.4f}')
        for key in below:
            below[key] += r[key] < 0
    print('  columns below the pinhole: ' + ', '.join(f'{k} {v} of 5' for k, v in below.items()))


if __name__ == '__main__':
    main()
