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
Mamdani baseline (paper section 3.5).

Train-only robust normalization, the fixed partition on [0, 1], min t-norm, the appendix's 27
consequents, clipping implication, max aggregation, and the centroid over 1201 grid points,
computed exactly by sorted prefix sums (docs/conventions.md, numerical choices).
"""

import bisect
from typing import Any, Self

import numpy as np
from numpy.typing import ArrayLike

from .estimator import YawModel
from .features import MODEL_INPUTS, validate_features, validate_training_set
from .file_fields import check_rules, rule_head
from .membership import EPS, three_terms, three_terms_one, triangle
from .rules import antecedent_text, MAMDANI_CONSEQUENTS, N_RULES, OUTPUT_LABELS, RULES
from .training_range import outside_fraction
from ..errors import InputError

GRID_POINTS = 1201
GRID_MARGIN_DEG = 5.0
PAD_FRACTION = 0.05
_CONSEQUENT_INDEX = np.array([OUTPUT_LABELS.index(d) for d in MAMDANI_CONSEQUENTS])
_CHUNK = 8192


def output_sets(theta_min: float, theta_max: float) -> np.ndarray:
    """(5, 3) triangle parameters of SharpLeft..SharpRight (paper section 3.5)."""
    pad = PAD_FRACTION * (theta_max - theta_min)
    lo, hi = theta_min - pad, theta_max + pad
    d = hi - lo
    return np.array([
        [lo, lo, lo + 0.25 * d],
        [lo, lo + 0.25 * d, lo + 0.50 * d],
        [lo + 0.25 * d, lo + 0.50 * d, lo + 0.75 * d],
        [lo + 0.50 * d, lo + 0.75 * d, hi],
        [lo + 0.75 * d, hi, hi],
    ])


def output_grid(theta_min: float, theta_max: float) -> np.ndarray:
    """Return the 1201-point defuzzification grid."""
    return np.linspace(theta_min - GRID_MARGIN_DEG, theta_max + GRID_MARGIN_DEG, GRID_POINTS)


class _Piece:
    """sum_j min(c, v_j) and sum_j theta_j min(c, v_j) for any c >= 0, by bisection."""

    def __init__(self, values, theta):
        keep = values > 0
        order = np.argsort(values[keep], kind='stable')
        v = values[keep][order]
        t = theta[keep][order]
        self.sorted_values = v
        self.sum_v = np.concatenate([[0.0], np.cumsum(v)])
        self.sum_tv = np.concatenate([[0.0], np.cumsum(t * v)])
        self.count_ge = len(v) - np.arange(len(v) + 1, dtype=float)
        self.sum_t_ge = np.concatenate([np.cumsum(t[::-1])[::-1], [0.0]])
        # Plain-Python copies for predict_one.
        self.py = (v.tolist(), self.sum_v.tolist(), self.sum_tv.tolist(),
                   self.count_ge.tolist(), self.sum_t_ge.tolist())

    def sums(self, c):
        k = np.searchsorted(self.sorted_values, c, side='left')
        return (self.sum_v[k] + c * self.count_ge[k], self.sum_tv[k] + c * self.sum_t_ge[k])

    def sums_one(self, c):
        v, sv, stv, cnt, stg = self.py
        k = bisect.bisect_left(v, c)
        return sv[k] + c * cnt[k], stv[k] + c * stg[k]


class MamdaniYaw(YawModel):
    """
    27-rule Mamdani yaw model, scikit-learn estimator shape.

    Learned state: norm_ (3, 2) rows (q05, q95) per input, theta_min_,
    theta_max_ (train label range, degrees), train_cx_median_, n_train_.
    Everything else (output sets, grid, centroid tables) derives from these.
    """

    kind = 'mamdani'
    label = 'Mamdani'
    structure = 'Fuzzy rules + centroid defuzzification'
    hyperparameters = ('27 rules (appendix), train q05/q95 normalization, min t-norm, '
                       'centroid over 1201 points')
    norm_: np.ndarray
    theta_min_: float
    theta_max_: float
    grid_: np.ndarray   # derived: the output universe
    sets_: np.ndarray   # derived: the output sets on grid_
    file_block = 'mamdani'

    def fit(self, X: ArrayLike, y: ArrayLike) -> Self:
        X, y = validate_training_set(X, y)
        self.norm_ = np.quantile(X, [0.05, 0.95], axis=0).T.copy()
        self.theta_min_ = float(y.min())
        self.theta_max_ = float(y.max())
        self.train_cx_median_ = float(np.median(X[:, 0]))
        self.n_train_ = int(len(X))
        self.train_out_of_range_fraction_ = outside_fraction(self, X)
        return self._prepare()

    def block_to_dict(self) -> dict:
        """Return the model file's 'mamdani' block: normalization, output range and sets, rules."""
        sets = output_sets(self.theta_min_, self.theta_max_)
        grid = output_grid(self.theta_min_, self.theta_max_)
        return {
            'normalization': {name: {'q05': float(lo), 'q95': float(hi)}
                              for name, (lo, hi) in zip(MODEL_INPUTS, self.norm_)},
            'theta_min': float(self.theta_min_),
            'theta_max': float(self.theta_max_),
            'output_sets': {label: [float(v) for v in abc]
                            for label, abc in zip(OUTPUT_LABELS, sets)},
            'grid': {'lo': float(grid[0]), 'hi': float(grid[-1]), 'points': GRID_POINTS},
            'rules': [dict(rule_head(i), consequent=MAMDANI_CONSEQUENTS[i])
                      for i in range(N_RULES)],
        }

    def read_block(self, r: Any, data: dict[str, Any]) -> None:
        """Set the learned state from the model file's 'mamdani' block (r: FieldReader)."""
        norm = np.empty((3, 2))
        for j, name in enumerate(MODEL_INPUTS):
            for k, q in enumerate(('q05', 'q95')):
                norm[j, k] = r.get(data, f'mamdani.normalization.{name}.{q}', 'number')
            if not norm[j, 0] <= norm[j, 1]:
                r.fail(f'mamdani.normalization.{name}', 'expected q05 <= q95')
        tmin = r.get(data, 'mamdani.theta_min', 'number')
        tmax = r.get(data, 'mamdani.theta_max', 'number')
        if not tmax > tmin:
            r.fail('mamdani.theta_max', 'expected theta_max > theta_min')
        for label, abc in zip(OUTPUT_LABELS, output_sets(tmin, tmax)):
            path = f'mamdani.output_sets.{label}'
            got = r.get(data, path, 'list')
            if len(got) != 3 or any(r.check(v, path, 'number') != e for v, e in zip(got, abc)):
                r.fail(path, f'expected {[float(v) for v in abc]} (derived from theta_min/max)')
        grid = output_grid(tmin, tmax)
        for key, expected in (('lo', grid[0]), ('hi', grid[-1])):
            if r.get(data, f'mamdani.grid.{key}', 'number') != expected:
                r.fail(f'mamdani.grid.{key}',
                       f'expected {float(expected)!r} (theta range +- 5 deg)')
        if r.get(data, 'mamdani.grid.points', 'int') != GRID_POINTS:
            r.fail('mamdani.grid.points', f'expected {GRID_POINTS}')
        rules = check_rules(r, r.get(data, 'mamdani.rules', 'list'), 'mamdani.rules')
        for i, rule in enumerate(rules):
            if r.get(rule, 'consequent', 'str', f'mamdani.rules[{i}]') != MAMDANI_CONSEQUENTS[i]:
                r.fail(f'mamdani.rules[{i}].consequent',
                       f'expected {MAMDANI_CONSEQUENTS[i]!r} (the appendix rule table)')
        self.norm_ = norm
        self.theta_min_ = tmin
        self.theta_max_ = tmax
        self._prepare()

    def _prepare(self):
        if not self.theta_max_ > self.theta_min_:
            raise InputError('training labels span no range (theta_max <= theta_min): '
                             'the Mamdani output sets would be empty')
        self.sets_ = output_sets(self.theta_min_, self.theta_max_)
        self.grid_ = output_grid(self.theta_min_, self.theta_max_)
        mu = np.stack([triangle(self.grid_, *abc) for abc in self.sets_])
        for a in range(5):
            for b in range(a + 2, 5):
                assert not np.any(np.minimum(mu[a], mu[b]) > 0), 'non-neighbour sets overlap'
        self._set_pieces = [_Piece(mu[k], self.grid_) for k in range(5)]
        self._overlap_pieces = [_Piece(np.minimum(mu[s], mu[s + 1]), self.grid_)
                                for s in range(4)]
        self._mid = 0.5 * (self.grid_[0] + self.grid_[-1])
        self._label_rules = [np.flatnonzero(_CONSEQUENT_INDEX == k) for k in range(5)]
        self._norm_py = [(float(lo), float(hi)) for lo, hi in self.norm_]
        return self

    # -- inference -------------------------------------------------------
    def normalize(self, X: ArrayLike) -> np.ndarray:
        """Clip to the train q05..q95 box and map to [0, 1] (paper eq. for x_norm)."""
        X = np.asarray(X, dtype=float)
        lo, hi = self.norm_[:, 0], self.norm_[:, 1]
        return (np.minimum(np.maximum(X, lo), hi) - lo) / (hi - lo + EPS)

    def _rule_strengths(self, xt):
        """(27, C) min-t-norm strengths for normalized inputs laid out as (3, C)."""
        mc, ma, mr = (three_terms(xt[j], 0.0, 0.5, 1.0) for j in range(3))
        w = np.minimum(np.minimum(mc[:, None, None, :], ma[None, :, None, :]),
                       mr[None, None, :, :])
        return w.reshape(N_RULES, xt.shape[1])

    def _label_strengths(self, w):
        """(5, C): each output label's strongest rule (rules sharing a consequent merge)."""
        return np.stack([w[idx].max(axis=0) for idx in self._label_rules])

    def _centroid(self, W):
        num = np.zeros(W.shape[1])
        den = np.zeros(W.shape[1])
        for k, piece in enumerate(self._set_pieces):
            s0, s1 = piece.sums(W[k])
            den += s0
            num += s1
        for s, piece in enumerate(self._overlap_pieces):
            s0, s1 = piece.sums(np.minimum(W[s], W[s + 1]))
            den -= s0
            num -= s1
        ok = den > 0
        return np.where(ok, num / np.where(ok, den, 1.0), self._mid)

    def predict(self, X: ArrayLike) -> np.ndarray:
        """Yaw in degrees (positive = target to the right) for (N, 3) inputs."""
        X = validate_features(X)
        out = np.empty(len(X))
        for start in range(0, len(X), _CHUNK):
            xt = self.normalize(X[start:start + _CHUNK]).T.copy()
            out[start:start + _CHUNK] = self._centroid(
                self._label_strengths(self._rule_strengths(xt)))
        return out

    def predict_one(self, c_x: float, area: float, aspect_ratio: float) -> float:
        """One sample in plain Python: the live node's path."""
        m = []
        for x, (lo, hi) in zip((c_x, area, aspect_ratio), self._norm_py):
            xn = (min(max(x, lo), hi) - lo) / (hi - lo + EPS)
            m.append(three_terms_one(xn, 0.0, 0.5, 1.0))
        mc, ma, mr = m
        W = [0.0] * 5
        for (ic, ia, ir), k in zip(RULES, _CONSEQUENT_INDEX.tolist()):
            w = min(min(mc[ic], ma[ia]), mr[ir])
            if w > W[k]:
                W[k] = w
        num = 0.0
        den = 0.0
        for k, piece in enumerate(self._set_pieces):
            s0, s1 = piece.sums_one(W[k])
            den += s0
            num += s1
        for s, piece in enumerate(self._overlap_pieces):
            s0, s1 = piece.sums_one(min(W[s], W[s + 1]))
            den -= s0
            num -= s1
        return num / den if den > 0 else self._mid

    def aggregated_output(self, x: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """mu_out on the grid for one input, computed literally (for plots and checks)."""
        w = self.firing_strengths(x)
        mu = np.stack([triangle(self.grid_, *abc) for abc in self.sets_])
        clipped = np.minimum(w[:, None], mu[_CONSEQUENT_INDEX])
        return self.grid_.copy(), clipped.max(axis=0)

    def firing_strengths(self, x: ArrayLike) -> np.ndarray:
        """Strengths (min t-norm) of the 27 rules for one input."""
        X = validate_features(np.asarray(x, dtype=float).reshape(1, 3))
        return self._rule_strengths(self.normalize(X).T.copy())[:, 0]

    def training_box(self) -> np.ndarray:
        """(3, 2) array of (q05, q95) per input: the range the model was fit on."""
        return self.norm_.copy()

    def rules_text(self) -> list[str]:
        return [f'R{i + 1:02d}: {antecedent_text(i)} THEN yaw is {MAMDANI_CONSEQUENTS[i]}'
                for i in range(N_RULES)]

    def membership_text(self) -> list[str]:
        lines = [f'{name}: normalized by q05={lo:.6g} q95={hi:.6g}, then terms on [0, 1]: '
                 f'left shoulder 0..0.5, triangle 0-0.5-1, right shoulder 0.5..1'
                 for name, (lo, hi) in zip(MODEL_INPUTS, self.norm_)]
        for label, (a, b, c) in zip(OUTPUT_LABELS, self.sets_):
            lines.append(f'yaw {label}: triangle({a:.6g}, {b:.6g}, {c:.6g}) deg')
        lines.append(f'centroid grid: {GRID_POINTS} points on [{self.grid_[0]:.6g}, '
                     f'{self.grid_[-1]:.6g}] deg')
        return lines
