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

"""`fuzzy-yaw calibration-check`: which calibration values the labels contradict (camera.md)."""

import json
from typing import Any, Sequence

import numpy as np

from ..atomic import atomic_write_text
from ..core.calibration import check_calibration, fit_calibration
from ..data.cameras import require_cameras
from ..data.sources import load_samples
from ..errors import DataFileError

GIVEN_YAW_OFFSET = 0.0   # labels are relative to the camera axis: the offset is in them


def check_samples(samples: Any) -> list[dict[str, Any]]:
    """Return one report per camera: {'camera', 'n', 'fit', 'rows'}."""
    require_cameras(samples, 'calibration-check')
    if samples.yaw_deg is None:
        raise DataFileError(f'{samples.source}: calibration-check needs the labels (yaw_deg)')
    platform = getattr(samples, 'platform', None)
    out = []
    for k, cam in enumerate(samples.cameras):
        rows = np.flatnonzero(samples.camera_index == k)
        if len(rows) < 10:
            continue
        try:
            fit = fit_calibration(samples.boxes[rows], samples.yaw_deg[rows], cam,
                                  None if platform is None else platform[rows])
        except ValueError as exc:
            raise DataFileError(f'{samples.source}: camera {cam.describe()}: {exc}') from None
        given = {'pitch_deg': cam.pitch_deg, 'yaw_offset_deg': GIVEN_YAW_OFFSET,
                 'focal_scale': 1.0}
        out.append({'camera': cam.describe(), 'n': fit['n'], 'fit': fit,
                    'rows': check_calibration(fit, given)})
    return out


def report_lines(reports: Sequence[dict[str, Any]]) -> list[str]:
    """Return the human report."""
    lines = []
    for rep in reports:
        fit = rep['fit']
        lines.append(f"camera {rep['camera']}: {rep['n']} labelled boxes")
        for name, given, best, err, verdict in rep['rows']:
            lines.append(f'  {name:15s} given {given:9.4f}  best {best:9.4f} +- {err:.4f}  '
                         f'{verdict}')
        lines.append(f"  pinhole bearing MAE: {fit['mae_given']:.3f} deg with the given "
                     f"values, {fit['mae_best']:.3f} deg with the best")
        wrong = [r for r in rep['rows'] if r[4] != 'ok']
        lines.append('  verdict: ' + ('; '.join(r[4] for r in wrong) if wrong else
                                      'the given calibration explains the labels'))
    return lines


def cmd_calibration_check(args: Any) -> None:
    samples = load_samples(args)
    reports = check_samples(samples)
    if not reports:
        raise DataFileError(f'{samples.source}: no camera has 10 labelled boxes')
    print('\n'.join(report_lines(reports)))
    if args.json:
        atomic_write_text(args.json, json.dumps(
            [{'camera': r['camera'], 'n': r['n'], 'fit': r['fit'],
              'checks': [dict(zip(('name', 'given', 'best', 'std_error', 'verdict'), row))
                         for row in r['rows']]} for r in reports], indent=2) + '\n')
