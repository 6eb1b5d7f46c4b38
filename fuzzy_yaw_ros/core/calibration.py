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

"""Pitch, yaw offset and focal scale that best explain the labels; which given ones look off."""

from dataclasses import replace
import math
from typing import Any

import numpy as np

from .camera import camera_features_checked

HUBER_DEG = 1.0
# A given value further than this from the best one (and beyond 3 standard errors) is named.
# The pitch is seen only through how the bearing bends with the box's height in the image,
# which the box centre's offset from the target's also bends (a few degrees on the sample):
# it is named only when far off, e.g. a mount recorded as level.
TOLERANCE = {'pitch_deg': 5.0, 'yaw_offset_deg': 0.5, 'focal_scale': 0.04}
MAX_ITERATIONS = 30


def _bearing(boxes, camera, params, platform):
    pitch, _, scale = params
    cam = replace(camera, fx=camera.fx * scale, fy=camera.fy * scale, pitch_deg=pitch)
    return camera_features_checked(boxes, cam, platform)[0][:, 0]


def fit_calibration(boxes, labels, camera, platform=None):
    """
    Return {pitch_deg, yaw_offset_deg, focal_scale: (value, std error), mae_given, mae_best}.

    labels: bearings in model degrees (positive right) of the boxes (x1, y1, x2, y2)
    seen by `camera` (its pitch and focal length are the starting point). Boxes
    without a level-frame bearing at the starting point are left out.
    """
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    labels = np.asarray(labels, dtype=float)
    params = np.array([camera.pitch_deg, 0.0, 1.0])
    keep = np.isfinite(_bearing(boxes, camera, params, platform))
    if keep.sum() < 10:
        raise ValueError(f'calibration needs at least 10 boxes with a bearing, got '
                         f'{int(keep.sum())}')
    boxes, labels = boxes[keep], labels[keep]
    platform = None if platform is None else np.asarray(platform)[keep]
    steps = np.array([0.05, 0.01, 1e-4])

    def residual(p):
        return labels - _bearing(boxes, camera, p, platform) - p[1]

    r = residual(params)
    mae_given = float(np.mean(np.abs(r)))
    for _ in range(MAX_ITERATIONS):
        jac = np.column_stack([(residual(params + d) - r) / d[k]
                               for k, d in enumerate(np.diag(steps))])
        w = np.minimum(1.0, HUBER_DEG / np.maximum(np.abs(r), 1e-12))
        jw = jac * w[:, None]
        delta = np.linalg.lstsq(jw.T @ jac, -(jw.T @ r), rcond=None)[0]
        params = params + delta
        params[0] = float(np.clip(params[0], -85.0, 85.0))
        params[2] = float(np.clip(params[2], 0.5, 2.0))
        r = residual(params)
        if not np.isfinite(r).all():
            raise ValueError('the calibration fit left the range where every box has a bearing')
        if np.all(np.abs(delta) < steps * 1e-3):
            break
    dof = max(len(r) - 3, 1)
    sigma2 = float(np.sum(w * r * r) / dof)
    try:
        cov = np.linalg.inv(jw.T @ jac) * sigma2
        err = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        err = np.full(3, math.inf)
    names = ('pitch_deg', 'yaw_offset_deg', 'focal_scale')
    out = {n: (float(v), float(e)) for n, v, e in zip(names, params, err)}
    out.update(mae_given=mae_given, mae_best=float(np.mean(np.abs(r))), n=int(len(r)))
    return out


def check_calibration(fit: dict[str, Any],
                      given: dict[str, float]) -> list[tuple[str, float, float, float, str]]:
    """
    Return [(name, given, best, std error, verdict)]: verdict 'ok' or what looks wrong.

    given: {pitch_deg, yaw_offset_deg, focal_scale} as configured (the yaw offset
    of labels already relative to the camera axis is 0, the focal scale 1).
    """
    rows = []
    hints = {'pitch_deg': 'the camera pitch looks wrong',
             'yaw_offset_deg': 'the labels carry a constant yaw offset: the camera yaw offset '
                               '(or the principal point cx) looks wrong',
             'focal_scale': 'the focal length (fx, fy) looks wrong'}
    for name, tol in TOLERANCE.items():
        best, err = fit[name]
        off = abs(best - given[name])
        wrong = off > tol and off > 3 * err
        rows.append((name, given[name], best, err, hints[name] if wrong else 'ok'))
    return rows
