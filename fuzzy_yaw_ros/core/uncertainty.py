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
An interval for every prediction: conformal, scaled by the rules that fire and the range.

Out-of-fold residuals, a difficulty sigma(x) from the rules' firing strengths and the
distance outside the training range, and the conformal 90 % quantile of |residual| / sigma
(docs/camera.md, how sure a prediction is). numpy only; half_width_one is the node's path.
"""

import math
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike

from .membership import EPS, three_terms, three_terms_one
from .rules import N_RULES, RULES

NOMINAL = 0.90
Z90 = 1.6448536269514722           # the normal quantile of 0.95: 90 % two-sided
INFLATION = 1.0                     # width growth per training span outside the range
MAX_SPANS = 1.0                     # ... up to this many spans (at most doubling the width)
FOLDS = 5
FOLD_SEED = 0
SCALE_FLOOR = 0.25                  # s_k >= this share of the overall mean |residual|
METHOD = (f'cross-conformal ({FOLDS} folds), scaled by rule firing and the distance from the '
          f'training range')


class ConformalInterval:
    """
    The learned interval of a model.

    breakpoints_ (3, 3), rule_scale_ (27,), range_ (3, 2), quantile_ (of |r| / sigma),
    n_calibration_.
    """

    def __init__(self, breakpoints, rule_scale, range_, quantile, n_calibration):
        self.breakpoints_ = np.asarray(breakpoints, dtype=float).reshape(3, 3)
        self.rule_scale_ = np.asarray(rule_scale, dtype=float).reshape(N_RULES)
        self.range_ = np.asarray(range_, dtype=float).reshape(3, 2)
        self.quantile_ = float(quantile)
        self.n_calibration_ = int(n_calibration)
        self._bp = [tuple(float(v) for v in row) for row in self.breakpoints_]
        self._scale = [float(v) for v in self.rule_scale_]
        self._range = [(float(lo), float(hi), float(max(hi - lo, 1e-12)))
                       for lo, hi in self.range_]

    def sigma(self, X3: np.ndarray) -> np.ndarray:
        """Return the difficulty of (N, 3) input rows (degrees, before the quantile)."""
        X3 = np.asarray(X3, dtype=float).reshape(-1, 3)
        wbar = rule_activations(X3, self.breakpoints_)
        span = np.maximum(self.range_[:, 1] - self.range_[:, 0], 1e-12)
        out = np.maximum(self.range_[:, 0] - X3, 0) + np.maximum(X3 - self.range_[:, 1], 0)
        d = np.minimum((out / span).sum(axis=1), MAX_SPANS)
        return (wbar @ self.rule_scale_) * (1.0 + INFLATION * d)

    def half_width(self, X3: np.ndarray) -> np.ndarray:
        """Return the 90 % half-width (degrees) of each row's interval."""
        return self.quantile_ * self.sigma(X3)

    def half_width_one(self, a: float, b: float, c: float) -> float:
        """Return the half-width of one row in plain Python (the node's path, every message)."""
        m = [three_terms_one(v, *bp) for v, bp in zip((a, b, c), self._bp)]
        num = den = 0.0
        for (i, j, k), s in zip(RULES, self._scale):
            w = m[0][i] * m[1][j] * m[2][k]
            num += w * s
            den += w
        d = 0.0
        for v, (lo, hi, span) in zip((a, b, c), self._range):
            if v < lo:
                d += (lo - v) / span
            elif v > hi:
                d += (v - hi) / span
        return self.quantile_ * num / (den + EPS) * (1.0 + INFLATION * min(d, MAX_SPANS))

    def to_dict(self) -> dict[str, Any]:
        """Return the model file's 'uncertainty' record."""
        return {'method': METHOD, 'nominal': NOMINAL, 'quantile': self.quantile_,
                'n_calibration': self.n_calibration_,
                'breakpoints': [[float(v) for v in row] for row in self.breakpoints_],
                'rule_scale': [float(v) for v in self.rule_scale_],
                'range': [[float(v) for v in row] for row in self.range_],
                'inflation': INFLATION}


def std_from_half_width(half_width: float) -> float:
    """Return the standard deviation whose normal 90 % interval has this half-width."""
    return half_width / Z90


def rule_activations(X3: np.ndarray, breakpoints: np.ndarray) -> np.ndarray:
    """(N, 27) normalized firing strengths of the 27-rule grid (product t-norm)."""
    X3 = np.asarray(X3, dtype=float).reshape(-1, 3)
    m = [three_terms(X3[:, j], *breakpoints[j]) for j in range(3)]
    w = np.stack([m[0][i] * m[1][j] * m[2][k] for i, j, k in RULES], axis=1)
    return w / (w.sum(axis=1, keepdims=True) + EPS)


def fold_indices(n: int, folds: int = FOLDS, seed: int = FOLD_SEED) -> list[np.ndarray]:
    """Return `folds` disjoint index arrays covering range(n) (a seeded permutation)."""
    order = np.random.default_rng(seed).permutation(n)
    return [np.sort(order[k::folds]) for k in range(folds)]


def out_of_fold_predictions(fit_predict: Callable[..., Any], n: int, folds: int = FOLDS,
                            seed: int = FOLD_SEED) -> np.ndarray:
    """
    Return (n,) predictions, each from a model fitted without its fold.

    `fit_predict(train_idx, test_idx)` fits on the rows train_idx and returns
    the predictions of the rows test_idx.
    """
    pred = np.empty(n)
    for test in fold_indices(n, folds, seed):
        train = np.setdiff1d(np.arange(n), test, assume_unique=True)
        pred[test] = fit_predict(train, test)
    return pred


def calibrate(X3: np.ndarray, residual: np.ndarray,
              train_range: np.ndarray | None = None) -> ConformalInterval:
    """
    Return the ConformalInterval of held-out `residual`s at (N, 3) inputs `X3`.

    train_range: (3, 2) min/max of the training inputs (default: X3's own).
    """
    X3 = np.asarray(X3, dtype=float).reshape(-1, 3)
    r = np.abs(np.asarray(residual, dtype=float).reshape(-1))
    if len(r) != len(X3) or len(r) < 10 or not np.isfinite(r).all():
        raise ValueError(f'calibration needs at least 10 finite residuals, got {len(r)}')
    breakpoints = np.quantile(X3, [0.05, 0.50, 0.95], axis=0).T
    range_ = (np.column_stack([X3.min(axis=0), X3.max(axis=0)]) if train_range is None
              else np.asarray(train_range, dtype=float))
    wbar = rule_activations(X3, breakpoints)
    floor = SCALE_FLOOR * max(float(r.mean()), 1e-6)
    mass = wbar.sum(axis=0)
    scale = np.where(mass > 1e-9, (wbar * r[:, None]).sum(axis=0) / np.maximum(mass, 1e-12),
                     r.mean())
    scale = np.maximum(scale, floor)
    interval = ConformalInterval(breakpoints, scale, range_, 1.0, len(r))
    scores = np.sort(r / interval.sigma(X3))
    rank = min(len(r), math.ceil((len(r) + 1) * NOMINAL))
    interval.quantile_ = float(scores[rank - 1])
    return interval


def coverage(y_true: ArrayLike, y_pred: ArrayLike,
             half_width: ArrayLike) -> tuple[float, float]:
    """Return (share of |y - pred| <= half_width, mean full width): the --json entries."""
    err = np.abs(np.asarray(y_pred, dtype=float) - np.asarray(y_true, dtype=float))
    hw = np.asarray(half_width, dtype=float)
    return float(np.mean(err <= hw)), float(np.mean(2.0 * hw))


def narrowest_width(abs_error: ArrayLike, groups: ArrayLike | None = None,
                    nominal: float = NOMINAL) -> float:
    """
    Return a lower bound on the mean full width of any interval covering `nominal` of errors.

    An oracle (it reads the errors it covers): one half-width per group (None: one
    for all), each as narrow as it can be. With one group this is exact: twice the
    `nominal` quantile of |error|. With several the groups' coverages trade against
    each other (a Lagrange multiplier on the width); the width at `nominal` is
    interpolated on the lower convex hull of what is reachable (the dual bound), so
    no choice of per-group half-widths is narrower. What an interval from these groups can reach
    at best, with the labels it will never have in flight (docs/camera.md).
    """
    e = np.abs(np.asarray(abs_error, dtype=float).reshape(-1))
    g = np.zeros(len(e), int) if groups is None else np.asarray(groups).reshape(-1)
    parts = [np.sort(e[g == k]) for k in np.unique(g)]
    n = len(e)
    if len(parts) == 1:
        return float(2.0 * parts[0][max(math.ceil(n * nominal), 1) - 1])

    def reach(lam):
        covered = width = 0.0
        for s in parts:
            gain = np.arange(1, len(s) + 1) - lam * len(s) * 2.0 * s
            j = int(np.argmax(np.concatenate([[0.0], gain])))
            covered += j
            width += len(s) * 2.0 * (s[j - 1] if j else 0.0)
        return covered / n, width / n

    lo, hi = 1e-9, 1e9          # lam lo: every error covered; hi: none
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        if reach(mid)[0] >= nominal:
            lo = mid
        else:
            hi = mid
    (c_lo, w_lo), (c_hi, w_hi) = reach(lo), reach(hi)
    if c_lo - c_hi <= 0:
        return float(w_lo)
    return float(w_hi + (nominal - c_hi) * (w_lo - w_hi) / (c_lo - c_hi))


def difficulty_deciles(half_width: ArrayLike) -> np.ndarray:
    """Return (N,) 0..9: each row's decile of the interval's half-width (narrowest_width)."""
    hw = np.asarray(half_width, dtype=float).reshape(-1)
    rank = np.argsort(np.argsort(hw, kind='stable'), kind='stable')
    return np.minimum(rank * 10 // max(len(hw), 1), 9)
