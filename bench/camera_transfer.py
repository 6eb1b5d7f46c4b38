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
The camera targets: five simulated cameras x platforms, the transfer matrix and the intervals.

Usage: .venv/bin/python bench/camera_transfer.py [--seconds 40] [--seed 1] [--work DIR]
       [--json OUT]

Each session differs in lens (pinhole, barrel, fisheye, rational polynomial), resolution,
pitch, lever arm (0.05-0.30 m), target size (x0.6-x1.8), height (1.0-2.6 m) and attitude
wander (up to 5 deg). Every session is simulated, extracted (pitch and offset from
/tf_static, attitude and height from motion capture: the platform columns) and fed to
`fuzzy-yaw transfer`'s run_transfer; prints the MAE matrices' summaries, the interval
coverage off the diagonal and the in-camera numbers against the issue's targets.
"""

import argparse
import json
import math
import os
from pathlib import Path
import sys
import tempfile

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fuzzy_yaw_ros.data.recording import extract_samples  # noqa: E402
from fuzzy_yaw_ros.data.simulator import SimConfig, simulate, write_bag  # noqa: E402
from fuzzy_yaw_ros.eval.transfer import floor_text, run_transfer  # noqa: E402

UGV = (0.45, 0.35, 0.25)


def _f(width, hfov_deg, fisheye=False):
    half = math.radians(hfov_deg) / 2.0
    return width / 2.0 / (half if fisheye else math.tan(half))


def sessions(seconds, seed=1):
    """Return {name: SimConfig} of the five cameras x platforms."""
    def ugv(scale):
        return tuple(v * scale for v in UGV)
    return {
        'vga': SimConfig(seconds=seconds, seed=seed),
        'fisheye': SimConfig(seconds=seconds, seed=seed + 1, image_size=(640, 480),
                             focal_px=_f(640, 150, True), distortion_model='equidistant',
                             distortion=(0.02, -0.01, 0.003, 0.0), camera_pitch_deg=35.0,
                             camera_offset_m=(0.2, 0.0, -0.05), ugv_size=ugv(1.4),
                             uav_position=(0.0, 0.0, 1.8), attitude_jitter_deg=2.0,
                             range_m=(1.2, 5.0)),
        'wide_hd': SimConfig(seconds=seconds, seed=seed + 2, image_size=(1280, 800),
                             focal_px=_f(1280, 120), distortion=(-0.25, 0.06, 0, 0, -0.006),
                             camera_pitch_deg=40.0, camera_offset_m=(0.30, 0.0, -0.06),
                             ugv_size=ugv(0.6), uav_position=(0.0, 0.0, 2.2),
                             attitude_jitter_deg=5.0, range_m=(1.5, 6.0)),
        'narrow_qvga': SimConfig(seconds=seconds, seed=seed + 3, image_size=(320, 240),
                                 focal_px=_f(320, 40), camera_pitch_deg=10.0,
                                 camera_offset_m=(0.05, 0.0, -0.03), ugv_size=ugv(1.8),
                                 uav_position=(0.0, 0.0, 1.0), attitude_jitter_deg=1.0,
                                 range_m=(2.5, 7.0)),
        'rational': SimConfig(seconds=seconds, seed=seed + 4, image_size=(800, 600),
                              focal_px=_f(800, 90), distortion_model='rational_polynomial',
                              distortion=(-0.3, 0.08, 0.0005, -0.0005, 0.0, 0.05, 0.0, 0.01),
                              camera_pitch_deg=30.0, camera_offset_m=(0.15, 0.05, -0.05),
                              ugv_size=ugv(1.0), uav_position=(0.0, 0.0, 2.6),
                              attitude_jitter_deg=3.0, range_m=(2.0, 6.5)),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--seconds', type=float, default=40.0)
    ap.add_argument('--seed', type=int, default=1,
                    help="the first session's simulation seed (the others: +1 .. +4)")
    ap.add_argument('--work', default=None, help='keep the bags here (default: a temp dir)')
    ap.add_argument('--json', default=None, help='write run_transfer results here')
    ap.add_argument('--only', nargs='+', help='a subset of the session names')
    ap.add_argument('--no-platform', action='store_true',
                    help='leave out the platform columns (attitude, lever arm, height)')
    args = ap.parse_args()
    work = Path(args.work or tempfile.mkdtemp(prefix='camera_transfer.'))
    data = []
    for name, cfg in sessions(args.seconds, args.seed).items():
        if args.only and name not in args.only:
            continue
        bag = work / name
        if not bag.exists():
            write_bag(simulate(cfg), bag, tf_static='/tf_static')
        samples, _ = extract_samples([bag], progress=False)   # with the platform columns
        if args.no_platform:
            samples.platform = None
        data.append((name, samples))
        print(f'{name}: {len(samples)} samples', file=sys.stderr)
    res = run_transfer(data, models=('sugeno', 'camera', 'pinhole'))
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        Path(args.json).write_text(json.dumps(res, indent=2) + '\n')
    names = [n for n, _ in data]
    for m in res['models']:
        s = res['summary'][m]
        print(f'{m}: off-diagonal MAE mean {s["off_diagonal_mean"]:.3f} worst '
              f'{s["off_diagonal_worst"]:.3f}; in-camera mean {s["in_camera_mean"]:.3f}')
        for name, row in zip(names, res['mae_deg'][m]):
            print(f'  {name:12s} ' + ' '.join(f'{v:7.3f}' for v in row))
    cam, pin = res['summary']['camera'], res['mae_deg']['pinhole']
    print(f'camera: pairs not below the pinhole: {cam["pairs_not_below_pinhole"]}')
    print(f'camera: interval coverage off the diagonal {cam["coverage_off_diagonal_min"]:.3f}'
          f' .. {cam["coverage_off_diagonal_max"]:.3f}, width / MAE '
          f'{cam["width_over_mae_off_diagonal_mean"]:.2f}')
    print(f'camera: narrowest 90 % interval reading the test errors (an oracle: no '
          f'calibration is narrower), width / MAE off the diagonal: one width '
          f'{cam["narrowest_one_width_over_mae_off_diagonal_min"]:.2f} .. (mean '
          f'{cam["narrowest_one_width_over_mae_off_diagonal_mean"]:.2f}), one per decile of '
          f'the half-width x border {cam["narrowest_grouped_over_mae_off_diagonal_min"]:.2f} '
          f'.. (mean {cam["narrowest_grouped_over_mae_off_diagonal_mean"]:.2f}); target 2.5')
    for name, row in zip(names, res['interval_coverage_90']['camera']):
        print(f'  coverage {name:12s} ' + ' '.join(f'{v:6.3f}' for v in row))
    floor = res['interval_sampling_floor']
    if floor:
        print('camera: sampling floor of the coverage: ' + floor_text(floor))
        print('  own 90 % scale / median ' + ' '.join(
            f'{name} {v:.3f} (sd {sd:.3f})' for name, v, sd in
            zip(names, floor['own_scale_over_median'], floor['own_scale_sd'])))
    frames = res['recalibrated_interval_90']['frames']
    print(f'camera: recalibrated on {frames} labelled frames of each test camera (needs labels '
          f'there; not the numbers above): coverage off the diagonal '
          f'{cam["recalibrated_coverage_off_diagonal_min"]:.3f} .. '
          f'{cam["recalibrated_coverage_off_diagonal_max"]:.3f}, width / MAE '
          f'{cam["recalibrated_width_over_mae_off_diagonal_mean"]:.2f}')
    for name, row in zip(names, res['recalibrated_interval_90']['camera']):
        print(f'  recalibrated {name:12s} ' + ' '.join(
            '   -  ' if v is None else f'{v[0]:6.3f}' for v in row))
    del pin


if __name__ == '__main__':
    main()
