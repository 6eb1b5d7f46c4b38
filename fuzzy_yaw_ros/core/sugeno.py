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

"""First-order Takagi-Sugeno model (paper section 3.6; docs/conventions.md, numerical choices)."""

from typing import Any, Self

import numpy as np
from numpy.typing import ArrayLike

from .estimator import YawModel
from .features import MODEL_INPUTS, validate_features, validate_training_set
from .file_fields import check_rules, rule_head
from .membership import EPS, three_terms, three_terms_one
from .rules import antecedent_text, N_RULES, RULES
from .training_range import outside_fraction

N_COEF = 4 * N_RULES
_CHUNK = 4096  # samples per block in predict: keeps the (27, block) weights in cache


class SugenoYaw(YawModel):
    """
    27-rule first-order TS yaw model, scikit-learn estimator shape.

    Learned state: breakpoints_ (3, 3) rows (q05, q50, q95) per input,
    coef_ (27, 4) rows (p, q, s, t), rank_ of the regression matrix,
    singular_values_, train_cx_median_ (for side consistency), n_train_.
    """

    kind = 'sugeno'
    label = 'Takagi-Sugeno'
    structure = 'Fuzzy rules + weighted consequent average'
    hyperparameters = ('27 rules, train q05/q50/q95 breakpoints, product t-norm, '
                       'numpy.linalg.lstsq consequents')
    breakpoints_: np.ndarray
    coef_: np.ndarray
    rank_: int
    singular_values_: np.ndarray
    range_: np.ndarray  # the clamp box, of the residual parts of a CameraSugenoYaw only
    file_block = 'sugeno'

    def fit(self, X: ArrayLike, y: ArrayLike) -> Self:
        X, y = validate_training_set(X, y)
        self.breakpoints_ = np.quantile(X, [0.05, 0.50, 0.95], axis=0).T.copy()
        phi = self.regression_matrix(X)
        beta, _, rank, sv = np.linalg.lstsq(phi, y, rcond=None)
        self.coef_ = beta.reshape(N_RULES, 4)
        self.rank_ = int(rank)
        self.singular_values_ = sv
        self.train_cx_median_ = float(np.median(X[:, 0]))
        self.n_train_ = int(len(X))
        self._prepare()
        self.train_out_of_range_fraction_ = outside_fraction(self, X)
        return self

    def regression_rank(self) -> int | None:
        """Return the rank of the least-squares design (108 when full)."""
        return self.rank_

    def block_to_dict(self) -> dict:
        """Return the model file's 'sugeno' block: breakpoints, rank, rules."""
        return {'breakpoints': breakpoints_dict(self.breakpoints_, MODEL_INPUTS),
                'rank': int(self.rank_), 'rules': rules_dict(self.coef_, MODEL_INPUTS)}

    def read_block(self, r: Any, data: dict[str, Any]) -> None:
        """Set the learned state from the model file's 'sugeno' block (r: FieldReader)."""
        self.breakpoints_, self.rank_, self.coef_ = read_sugeno_block(r, data, 'sugeno',
                                                                      MODEL_INPUTS)
        self._prepare()

    def _prepare(self):
        """Derive the prediction caches from the learned state."""
        # Rows (p, q, s, t, 1) by rule: one matmul with the (27, C) strengths gives
        # the four weighted sums of the consequents and sum(w).
        self._sums_matrix = np.ascontiguousarray(
            np.hstack([self.coef_, np.ones((N_RULES, 1))]).T)
        self._breakpoints_py = [tuple(float(v) for v in row) for row in self.breakpoints_]
        self._coef_rows = [tuple(float(v) for v in row) for row in self.coef_]
        return self

    def _weights(self, xt):
        """(27, C) product-t-norm strengths for inputs laid out as (3, C)."""
        mc, ma, mr = (three_terms(xt[j], *self.breakpoints_[j]) for j in range(3))
        w = (mc[:, None, None, :] * ma[None, :, None, :]) * mr[None, None, :, :]
        return w.reshape(N_RULES, xt.shape[1])

    def regression_matrix(self, X: np.ndarray) -> np.ndarray:
        """Return the paper's (N, 108) design: per rule i the columns wbar_i * (c_x, a, r, 1)."""
        w = self._weights(np.ascontiguousarray(X.T))
        w /= w.sum(axis=0) + EPS                      # normalized weights, (27, N)
        phi = np.empty((len(X), N_RULES, 4))
        wt = w.T
        phi[:, :, 3] = wt
        for j in range(3):
            np.multiply(wt, X[:, j:j + 1], out=phi[:, :, j])
        return phi.reshape(len(X), N_COEF)

    def predict(self, X: ArrayLike) -> np.ndarray:
        """Yaw in degrees (positive = target to the right) for (N, 3) inputs."""
        X = validate_features(X)
        out = np.empty(len(X))
        sums_matrix = self._sums_matrix
        for start in range(0, len(X), _CHUNK):
            xt = X[start:start + _CHUNK].T.copy()      # samples on the fast axis
            g = sums_matrix @ self._weights(xt)
            out[start:start + _CHUNK] = (xt[0] * g[0] + xt[1] * g[1] + xt[2] * g[2]
                                         + g[3]) / (g[4] + EPS)
        return out

    def predict_one(self, c_x: float, area: float, aspect_ratio: float) -> float:
        """One sample in plain Python: the live node's path (about 10 us)."""
        mc = three_terms_one(c_x, *self._breakpoints_py[0])
        ma = three_terms_one(area, *self._breakpoints_py[1])
        mr = three_terms_one(aspect_ratio, *self._breakpoints_py[2])
        num = 0.0
        den = 0.0
        for (ic, ia, ir), (p, q, s, t) in zip(RULES, self._coef_rows):
            w = mc[ic] * ma[ia] * mr[ir]
            if w:
                num += w * (p * c_x + q * area + s * aspect_ratio + t)
                den += w
        return num / (den + EPS)

    def firing_strengths(self, x: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(w, w_bar): raw and normalized strengths of the 27 rules for one input."""
        X = validate_features(np.asarray(x, dtype=float).reshape(1, 3))
        w = self._weights(X.T.copy())[:, 0]
        return w, w / (w.sum() + EPS)

    def training_box(self) -> np.ndarray:
        """(3, 2) array of (q05, q95) per input: the range the model was fit on."""
        return self.breakpoints_[:, [0, 2]].copy()

    def rules_text(self) -> list[str]:
        """Return the 27 rules in words and numbers."""
        lines = []
        for i, (p, q, s, t) in enumerate(self.coef_):
            lines.append(f'R{i + 1:02d}: {antecedent_text(i)} THEN yaw = '
                         f'{p:+.6g}*c_x {q:+.6g}*area {s:+.6g}*aspect_ratio {t:+.6g}')
        return lines

    def membership_text(self) -> list[str]:
        lines = []
        for name, (lo, mid, hi) in zip(MODEL_INPUTS, self.breakpoints_):
            lines.append(f'{name}: q05={lo:.6g} q50={mid:.6g} q95={hi:.6g} '
                         f'(left shoulder to q50, triangle q05-q50-q95, right shoulder from q50)')
        return lines


def breakpoints_dict(breakpoints: np.ndarray,
                     inputs: tuple[str, str, str]) -> dict[str, dict[str, float]]:
    """Return {input: {q05, q50, q95}} of (3, 3) breakpoints, as model files hold them."""
    return {name: dict(zip(('q05', 'q50', 'q95'), map(float, row)))
            for name, row in zip(inputs, breakpoints)}


def rules_dict(coef: np.ndarray, inputs: tuple[str, str, str]) -> list[dict[str, Any]]:
    """Return the 27 rules with their consequents (p, q, s, t), as model files hold them."""
    return [dict(rule_head(i, inputs), **dict(zip('pqst', map(float, coef[i]))))
            for i in range(N_RULES)]


def read_sugeno_block(r: Any, data: dict[str, Any], base: str,
                      inputs: tuple[str, str, str]) -> tuple[np.ndarray, int, np.ndarray]:
    """(breakpoints (3, 3), rank, coef (27, 4)) of a Sugeno block at `base`."""
    bp = np.empty((3, 3))
    for j, name in enumerate(inputs):
        for k, q in enumerate(('q05', 'q50', 'q95')):
            bp[j, k] = r.get(data, f'{base}.breakpoints.{name}.{q}', 'number')
        if not bp[j, 0] <= bp[j, 1] <= bp[j, 2]:
            r.fail(f'{base}.breakpoints.{name}', 'expected q05 <= q50 <= q95')
    rank = r.get(data, f'{base}.rank', 'int')
    if not 0 <= rank <= 4 * N_RULES:
        r.fail(f'{base}.rank', f'expected 0..{4 * N_RULES}, got {rank}')
    rules = check_rules(r, r.get(data, f'{base}.rules', 'list'), f'{base}.rules', inputs)
    coef = np.array([[r.get(rule, key, 'number', f'{base}.rules[{i}]') for key in 'pqst']
                     for i, rule in enumerate(rules)])
    return bp, rank, coef
