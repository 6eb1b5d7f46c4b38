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
Inputs outside a model's training range: the one definition.

The training box is q05..q95 of each of a model's three inputs (training_box()); a row is
outside when any input is. Used by the node, evaluate, predict and fit (docs/conventions.md).
"""

from typing import Any, Sequence

import numpy as np


def outside_box(X3: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Return whether each (n, 3) row has an input outside the (3, 2) box of (lo, hi) rows."""
    X3 = np.asarray(X3, dtype=float).reshape(-1, 3)
    box = np.asarray(box, dtype=float)
    return np.asarray(((X3 < box[:, 0]) | (X3 > box[:, 1])).any(axis=1))


def outside_rows(model: Any, X: np.ndarray) -> np.ndarray:
    """Return whether each of a model's input rows has an input outside its training box."""
    X = np.asarray(X, dtype=float)
    return outside_box(X[:, list(model.box_columns)], model.training_box())


def outside_fraction(model: Any, X: np.ndarray) -> float:
    """Return the fraction of a model's input rows with an input outside its training box."""
    out = outside_rows(model, X)
    return float(out.mean()) if len(out) else 0.0


def outside_one(c_x: float, area: float, aspect_ratio: float,
                box: np.ndarray | Sequence[tuple[float, float]]) -> bool:
    """Tell whether one box leaves the training box ((lo, hi) per input): the node's test."""
    (c_lo, c_hi), (a_lo, a_hi), (r_lo, r_hi) = box
    return not (c_lo <= c_x <= c_hi and a_lo <= area <= a_hi and r_lo <= aspect_ratio <= r_hi)


def outside_inputs_text(values: tuple[float, float, float], box: np.ndarray,
                        names: tuple[str, str, str]) -> str:
    """Name the inputs of one box that lie outside the training box, with their intervals."""
    return ', '.join(f'{name} {v:.6g} not in [{lo:.6g}, {hi:.6g}]'
                     for name, v, (lo, hi) in zip(names, values, box) if not lo <= v <= hi)


def train_fraction_text(fraction: float | None) -> str:
    """Say what share of the training set itself lies outside (None: the file predates it)."""
    if fraction is None:
        return ("the training set's own fraction is unknown (the model file predates it: "
                'refit to record it)')
    return f'the training set itself has {fraction:.1%} outside (its box is q05..q95 per input)'


def outside_text(n_outside: int, n: int, train_fraction: float | None) -> str:
    """One line: rows outside the training range, beside the training set's own fraction."""
    share = n_outside / n if n else 0.0
    return (f'outside the training range: {n_outside} of {n} rows ({share:.1%}) have an input '
            f'outside the training box; {train_fraction_text(train_fraction)}')
