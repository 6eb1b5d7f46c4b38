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

"""Intervals of any model on samples (the method: core/uncertainty.py): its rows, fold models."""

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .cameras import own_camera
from ..core.camera import AT_BORDER
from ..core.camera_interval import (box_scales, calibrate_camera_interval, CameraInterval,
                                    MIN_INTERIOR, scale)
from ..core.uncertainty import (calibrate, ConformalInterval, coverage,
                                out_of_fold_predictions, std_from_half_width)


def interval_inputs(model: Any, inputs: ArrayLike) -> np.ndarray:
    """Return the (N, 3) rows the interval reads: the model's three box inputs."""
    return np.asarray(inputs, dtype=float)[:, list(model.box_columns)]


def fit_interval(make_model: Callable[[], Any], model: Any, inputs: ArrayLike,
                 y: ArrayLike) -> ConformalInterval:
    """
    Return the ConformalInterval of `model` (fitted on all `inputs`, `y`).

    make_model() gives an unfitted model of the same kind; the out-of-fold
    residuals come from such models fitted on four fifths of the rows each.
    """
    inputs = np.asarray(inputs, dtype=float)
    y = np.asarray(y, dtype=float)

    def fit_predict(train, test):
        return make_model().fit(inputs[train], y[train]).predict(inputs[test])

    pred = out_of_fold_predictions(fit_predict, len(y))
    X3 = interval_inputs(model, inputs)
    return calibrate(X3, y - pred, _train_range(model, X3))


def _train_range(model, X3):
    """Return the range the model knows: a camera model's clamp box, else min/max."""
    part = getattr(model, 'interior_', None)
    if part is not None:
        return part.range_
    return np.column_stack([X3.min(axis=0), X3.max(axis=0)])


def half_widths(model: Any, inputs: ArrayLike) -> np.ndarray | None:
    """Return each row's 90 % half-width (degrees), or None for a model without an interval."""
    interval = getattr(model, 'interval_', None)
    if interval is None:
        return None
    return interval.half_width(interval_inputs(model, inputs))


def _camera_rows(samples):
    """Yield (camera, row indices) of each camera that has rows in `samples`."""
    for k, cam in enumerate(samples.cameras):
        rows = np.flatnonzero(samples.camera_index == k)
        if len(rows):
            yield cam, rows


def _box_terms(samples, inputs):
    """Return (theta, dpp, border) of every row: each box through its own camera."""
    theta, dpp = np.empty(len(samples)), np.empty(len(samples))
    for cam, rows in _camera_rows(samples):
        theta[rows], dpp[rows] = box_scales(samples.boxes[rows], cam)
    return theta, dpp, np.asarray(inputs, dtype=float)[:, AT_BORDER] > 0


def fit_camera_interval(model: Any, samples: Any, inputs: ArrayLike,
                        fallback: CameraInterval | None = None) -> CameraInterval | None:
    """
    Return the interval `model` (a camera model) gives on cameras it was not fitted on.

    Calibrated on its training rows `samples` (camera features `inputs`) with the
    prediction it makes on another camera (own_camera=False: the base alone when
    the platform was known), each box scaled by its own camera (core.camera_interval).
    A recalibration on labelled rows of a new camera is this on those rows with
    `fallback` the model's camera_interval_ (its border quantile when they have
    too few border boxes): split conformal there, it needs their true bearings.
    None with fewer than MIN_INTERIOR boxes clear of the image border.
    """
    err, theta, dpp, border = _camera_errors(model, samples, inputs)
    if (~border).sum() < MIN_INTERIOR:
        return None
    return calibrate_camera_interval(err, theta, dpp, border, fallback)


def _camera_errors(model, samples, inputs):
    """Return (error, theta, dpp, border) of each row: the prediction made on another camera."""
    inputs = np.asarray(inputs, dtype=float)
    err = model.predict(inputs, own_camera=False) - samples.yaw_deg
    return (err, *_box_terms(samples, inputs))


def interior_scores(model: Any, samples: Any, inputs: ArrayLike) -> np.ndarray:
    """
    Return |error| / scale of the rows clear of the image border, in row order.

    The scores whose conformal quantile fit_camera_interval takes: on the training
    rows, the session's own 90 % scale (core.camera_interval.coverage_floor reads them).
    """
    err, theta, dpp, border = _camera_errors(model, samples, inputs)
    inner = ~border
    return np.abs(err[inner]) / scale(theta[inner], dpp[inner])


def sample_half_widths(model: Any, samples: Any, inputs: ArrayLike,
                       other: CameraInterval | None = None) -> np.ndarray | None:
    """
    Return each row's 90 % half-width: the model's own interval on its training cameras.

    On another camera a camera model with a camera_interval_ (fit_camera_interval)
    takes that camera's scale; without one it keeps its own interval, as before.
    `other`: that interval in place of the model's (a recalibrated one).
    """
    hw = half_widths(model, inputs)
    other = other or getattr(model, 'camera_interval_', None)
    if hw is None or other is None:
        return hw
    foreign = [rows for cam, rows in _camera_rows(samples) if not own_camera(model, cam)]
    if foreign:
        theta, dpp, border = _box_terms(samples, inputs)
        for rows in foreign:
            hw[rows] = other.half_width(theta[rows], dpp[rows], border[rows])
    return hw


def interval_metrics(model: Any, inputs: ArrayLike, y_true: ArrayLike,
                     y_pred: ArrayLike, samples: Any = None) -> dict[str, float]:
    """
    Return evaluate's interval_coverage_90 / interval_width_90_deg entries ({} without).

    With `samples` (the rows' boxes and cameras) a camera model on another camera
    uses that camera's interval (sample_half_widths).
    """
    hw = (half_widths(model, inputs) if samples is None
          else sample_half_widths(model, samples, inputs))
    if hw is None:
        return {}
    cov, width = coverage(y_true, y_pred, hw)
    return {'interval_coverage_90': cov, 'interval_width_90_deg': width}


def interval_text(model: Any, x3: Sequence[float] | np.ndarray, pred: float) -> str | None:
    """
    Return predict's line: '90% interval +a .. +b deg (std s deg)', or None without one.

    x3: the three box inputs of the one box (c_x or bearing, area, aspect_ratio).
    """
    interval = getattr(model, 'interval_', None)
    if interval is None:
        return None
    hw = interval.half_width_one(*(float(v) for v in x3))
    return (f'90% interval {pred - hw:+.3f} .. {pred + hw:+.3f} deg '
            f'(std {std_from_half_width(hw):.3f} deg)')
