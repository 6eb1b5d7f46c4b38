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
The cuboid target for the box centre's bias, exact and tabulated, against the flat cross.

Usage: .venv/bin/python bench/transfer_cuboid.py [--seconds 40] [--seed 1] [--work DIR]

The shipped target bearing (core/cuboid.py) looks the bias of a cuboid target up in a table
built once per camera, its up direction the mount's. Here the exact cuboid (core.cuboid's
cuboid_fit; proportions --dims, length x width x height; its heading unknown: the bias is
averaged over --headings headings in 0-180 deg) is levelled with the mount and the airframe
attitude (the platform columns), with the fixed centre height core.airframe's
TARGET_CENTRE_HEIGHT_M ("cuboid") and with the fitted scale's own ("cuboid + height", as
the table does); "flat" is the earlier flat cross at the box's angular half-width and
half-height (core/box_centre.py's target_rays).

For each of bench/camera_transfer.py's five sessions it prints the MAE of the attitude-aware
pinhole bearing (the box centre's, the comparison of the transfer target) and, for the
interior boxes, each target bearing's MAE less the pinhole's: a camera whose difference is
negative is below the pinhole in the transfer matrix's column (another camera's model uses
the target bearing alone there, docs/camera.md).
"""

import argparse
from pathlib import Path
import sys
import tempfile

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from camera_transfer import sessions  # noqa: E402
from fuzzy_yaw_ros.core.airframe import level_rays, lever_arm_bearing_deg  # noqa: E402
from fuzzy_yaw_ros.core.box_centre import target_rays  # noqa: E402
from fuzzy_yaw_ros.core.camera import roll_rays, undistort_points  # noqa: E402
from fuzzy_yaw_ros.core.cuboid import cuboid_fit, HEADINGS, TARGET_DIMS  # noqa: E402
from fuzzy_yaw_ros.data.cameras import usable_camera_samples  # noqa: E402
from fuzzy_yaw_ros.data.recording import extract_samples  # noqa: E402
from fuzzy_yaw_ros.data.simulator import simulate, write_bag  # noqa: E402
import numpy as np  # noqa: E402

DIMS = TARGET_DIMS             # the simulated UGV's proportions (each session scales them)


def level_matrix(camera, platform, n: int) -> np.ndarray:
    """(n, 3, 3) M: an optical ray (x, y, 1) -> its level (forward, right, down), per row."""
    xy = roll_rays(np.tile([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], (n, 1)), camera)
    f, r, d = (a.reshape(n, 3) for a in level_rays(xy, camera.pitch_deg, platform, 3,
                                                   camera.yaw_deg))
    at = np.stack([f, r, d], axis=1)                    # (n, component, point)
    return np.stack([at[..., 1] - at[..., 0], at[..., 2] - at[..., 0], at[..., 0]], axis=2)


def cuboid_target(boxes: np.ndarray, camera, platform, dims=DIMS,
                  headings: int = HEADINGS) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ((n, 2) target centre rays, (n,) cuboid scale at unit range) of pixel boxes.

    core.cuboid's exact form, its up direction levelled with each row's attitude too. Rows
    whose model fails (behind the camera, a singular map) keep the box centre's ray.
    """
    b = np.asarray(boxes, dtype=float).reshape(-1, 4)
    x1, y1, x2, y2 = b.T
    centre = np.column_stack([(x1 + x2) / 2.0, (y1 + y2) / 2.0])
    ray = undistort_points(centre, camera)
    shift, scale = cuboid_fit(ray, centre, x2 - x1, level_matrix(camera, platform, len(b)),
                              camera, dims, headings)
    return ray - np.nan_to_num(shift), scale


def centre_height_bearing(xy: np.ndarray, scale: np.ndarray, camera, platform,
                          dims=DIMS) -> np.ndarray:
    """lever_arm_bearing_deg of target rays `xy` with the cuboid's own centre height."""
    forward, right, down = level_rays(roll_rays(xy, camera), camera.pitch_deg, platform, 1,
                                      camera.yaw_deg)
    return lever_arm_bearing_deg(forward, right, down, platform, camera.yaw_deg,
                                 scale * dims[2] / 2.0)


def flat_bearing(boxes: np.ndarray, camera, platform) -> np.ndarray:
    """Return the flat cross's target bearing (core.box_centre.target_rays, the fixed height)."""
    x1, y1, x2, y2 = np.asarray(boxes, dtype=float).reshape(-1, 4).T
    xc, yc = (x1 + x2) / 2.0, (y1 + y2) / 2.0
    pts = np.stack([np.column_stack(p) for p in ((xc, yc), (x1, yc), (x2, yc), (xc, y1),
                                                 (xc, y2))], axis=1).reshape(-1, 2)
    xy = target_rays(undistort_points(pts, camera).reshape(-1, 5, 2),
                     np.column_stack([xc, yc]), camera)
    forward, right, down = level_rays(roll_rays(xy, camera), camera.pitch_deg, platform, 1,
                                      camera.yaw_deg)
    return lever_arm_bearing_deg(forward, right, down, platform, camera.yaw_deg)


def compare(samples, dims=DIMS, headings: int = HEADINGS) -> dict:
    """{pinhole MAE; flat, table, cuboid, cuboid + height: target MAE less the pinhole's}."""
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
    for key, b in (('flat', flat_bearing(s.boxes, cam, s.platform)), ('table', f[:, 5]),
                   ('cuboid', cuboid), ('cuboid_height', height)):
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
    below = {'flat': 0, 'table': 0, 'cuboid': 0, 'cuboid_height': 0}
    for name, cfg in sessions(args.seconds, args.seed).items():
        bag = work / name
        if not bag.exists():
            write_bag(simulate(cfg), bag, tf_static='/tf_static')
        samples, _ = extract_samples([bag], progress=False)
        r = compare(samples, tuple(args.dims), args.headings)
        print(f'  {name:12s} pinhole {r["pinhole_mae"]:.4f}: flat {r["flat"]:+.4f}  table '
              f'{r["table"]:+.4f}  cuboid {r["cuboid"]:+.4f}  cuboid + height '
              f'{r["cuboid_height"]:+.4f}')
        for key in below:
            below[key] += r[key] < 0
    print('  columns below the pinhole: ' + ', '.join(f'{k} {v} of 5' for k, v in below.items()))


if __name__ == '__main__':
    main()
