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

"""Evaluation metrics of the paper (section 3.7). Degrees and percent."""

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

METRIC_KEYS = ('mae', 'rmse', 'maxae', 'acc_1', 'acc_3', 'acc_5', 'side_consistency', 'n')
SIDE_DEADBAND_DEG = 3.0


def side_labels_cx(c_x: ArrayLike, cx_median: float) -> np.ndarray:
    """-1 (Left) if c_x < median, +1 (Right) if c_x > median, 0 otherwise."""
    c_x = np.asarray(c_x, dtype=float)
    return np.sign(c_x - cx_median).astype(int)


def side_labels_yaw(yaw_deg: ArrayLike, delta: float = SIDE_DEADBAND_DEG) -> np.ndarray:
    """-1 if yaw < -delta, +1 if yaw > delta, 0 if |yaw| <= delta."""
    yaw = np.asarray(yaw_deg, dtype=float)
    return np.where(yaw < -delta, -1, np.where(yaw > delta, 1, 0))


def compute_metrics(y_true: ArrayLike, y_pred: ArrayLike, c_x: ArrayLike, cx_median: float,
                    delta: float = SIDE_DEADBAND_DEG, to_right: float = 1.0) -> dict[str, float]:
    """
    MAE, RMSE, MAXAE, Acc within +-1/3/5 deg (|e| <= tau), side consistency, n.

    `cx_median` must be the train split's median of c_x (the paper's m_cx).
    `to_right` is -1 for positive-left yaws (the paper's label mode), so that
    side consistency still pairs the right half of the image with a right turn.
    """
    y_true = np.asarray(y_true, dtype=float)
    y_pred = np.asarray(y_pred, dtype=float)
    if y_true.shape != y_pred.shape or y_true.ndim != 1 or len(y_true) == 0:
        raise ValueError(f'need two equal, non-empty 1-D arrays, got {y_true.shape} '
                         f'and {y_pred.shape}')
    abs_err = np.abs(y_pred - y_true)
    agree = side_labels_cx(c_x, cx_median) == side_labels_yaw(to_right * y_pred, delta)
    return {
        'mae': float(abs_err.mean()),
        'rmse': float(np.sqrt(np.mean(abs_err ** 2))),
        'maxae': float(abs_err.max()),
        'acc_1': float(np.mean(abs_err <= 1.0) * 100.0),
        'acc_3': float(np.mean(abs_err <= 3.0) * 100.0),
        'acc_5': float(np.mean(abs_err <= 5.0) * 100.0),
        'side_consistency': float(np.mean(agree) * 100.0),
        'n': int(len(y_true)),
    }


def format_metrics(m: Mapping[str, float]) -> str:
    """One human line: 'MAE 0.140 deg  RMSE ...'."""
    return (f"n={m['n']}  MAE {m['mae']:.3f} deg  RMSE {m['rmse']:.3f} deg  "
            f"MAXAE {m['maxae']:.3f} deg  Acc+-1 {m['acc_1']:.2f}%  Acc+-3 {m['acc_3']:.2f}%  "
            f"Acc+-5 {m['acc_5']:.2f}%  SC {m['side_consistency']:.2f}%")
