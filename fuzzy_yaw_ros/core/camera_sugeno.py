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
The camera Takagi-Sugeno model: the target's bearing plus a 27-rule residual.

yaw = b + r(b, area, aspect_ratio), b the bearing of the target centre's pixel (the box centre
less its perspective and lens bias; the box centre's own for a box at the border or a model
file without `base`), r the paper's TS structure fitted on yaw - b with ridge least squares,
inputs clamped to the training range, its ridge chosen on held-out stretches of the flight;
a border-box residual for the training camera only, and the whole residual too for a model
fitted with its platform's geometry known (docs/camera.md, the camera Sugeno model).
"""

from typing import Any

import numpy as np

from .camera import (AT_BORDER, BORDER_FRACTION, CAMERA_INPUT_COLUMNS, CAMERA_INPUTS,
                     N_CAMERA_FEATURES, TARGET_BEARING)
from .camera_interval import CameraInterval, NORM, OLD_NORM, POWER, RHO_PX
from .estimator import YawModel
from .features import validate_training_set
from .rules import antecedent_names, N_RULES
from .sugeno import breakpoints_dict, read_sugeno_block, rules_dict, SugenoYaw
from .training_range import outside_fraction

RIDGE = 3e-4            # a box-centre model's (and too few rows to choose one)
# A target-centre model chooses its interior ridge from these by blocked cross-validation:
# RIDGE_FOLDS contiguous stretches of the rows (time order), each predicted by a fit on the
# others, so the residual keeps only what holds on a later stretch of the flight.
RIDGE_GRID = (3e-4, 3e-3, 3e-2, 0.3, 3.0, 30.0)
RIDGE_FOLDS = 5
RIDGE_BORDER = 1e-3
MIN_BORDER_SAMPLES = 30
FEATURE_SET = 'camera'
# What the residual is added to: the target centre's bearing (today's fits), or the box
# centre's (model files written before the target bearing; they predict as they did).
TARGET_BASE, BOX_BASE = 'target_centre', 'box_centre'
# The block's record of the 90 % interval on cameras the model was not fitted on.
OTHER_CAMERAS = 'other_cameras_interval'


def fit_residual_sugeno(X, residual, ridge):
    """
    Return a SugenoYaw on X fitted to `residual` by ridge least squares.

    The 108 columns are standardized (each input centred on its q50 and
    scaled by (q95 - q05) / 2) before the penalty, then mapped back, so the
    returned coefficients are the usual (p, q, s, t) on the raw inputs.
    """
    X, residual = validate_training_set(X, residual)
    model = SugenoYaw()
    model.breakpoints_ = np.quantile(X, [0.05, 0.50, 0.95], axis=0).T.copy()
    z, centre, scale = _standardized_design(model, X)
    n_coef = z.shape[1]
    design = np.vstack([z, np.sqrt(ridge * len(X)) * np.eye(n_coef)])
    target = np.concatenate([residual, np.zeros(n_coef)])
    beta, _, rank, sv = np.linalg.lstsq(design, target, rcond=None)
    beta = beta.reshape(N_RULES, 4)
    coef = np.empty_like(beta)
    coef[:, :3] = beta[:, :3] / scale
    coef[:, 3] = beta[:, 3] - (beta[:, :3] * centre / scale).sum(axis=1)
    model.coef_ = coef
    model.rank_ = int(np.linalg.matrix_rank(z))
    model.singular_values_ = sv
    model.train_cx_median_ = float(np.median(X[:, 0]))
    model.n_train_ = int(len(X))
    model._prepare()
    set_clamp_range(model, np.column_stack([X.min(axis=0), X.max(axis=0)]))
    return model


def _standardized_design(model, X):
    """(z (N, 108), centre, scale): the regression matrix with its inputs standardized."""
    centre = model.breakpoints_[:, 1]
    scale = np.maximum((model.breakpoints_[:, 2] - model.breakpoints_[:, 0]) / 2.0, 1e-12)
    phi = model.regression_matrix(X).reshape(len(X), N_RULES, 4)
    z = phi.copy()
    z[:, :, :3] = (phi[:, :, :3] - centre * phi[:, :, 3:]) / scale
    return z.reshape(len(X), 4 * N_RULES), centre, scale


def choose_ridge(X: np.ndarray, residual: np.ndarray, grid: tuple = RIDGE_GRID,
                 folds: int = RIDGE_FOLDS) -> float:
    """
    Return the ridge of `grid` whose fits best predict held-out contiguous stretches.

    The rows' order is their time order; each of `folds` contiguous stretches is
    predicted by the ridge fit of the others (their breakpoints, its inputs
    clamped to their range, as fit_residual_sugeno and predict do; absolute
    errors summed), by the normal equations: a 108 x 108 solve per ridge.
    Too few rows: RIDGE.
    """
    X, residual = np.asarray(X, dtype=float), np.asarray(residual, dtype=float)
    n = len(X)
    if n < 20 * folds:
        return RIDGE
    edges = np.linspace(0, n, folds + 1).astype(int)
    scores = np.zeros(len(grid))
    for k in range(folds):
        test = np.zeros(n, bool)
        test[edges[k]:edges[k + 1]] = True
        fold = SugenoYaw()   # the fit's own breakpoints and clamp, on the other stretches
        fold.breakpoints_ = np.quantile(X[~test], [0.05, 0.50, 0.95], axis=0).T.copy()
        zt = _standardized_design(fold, X[~test])[0]
        xt = np.clip(X[test], X[~test].min(axis=0), X[~test].max(axis=0))
        zx = _standardized_design(fold, xt)[0]
        gram, rhs = zt.T @ zt, zt.T @ residual[~test]
        for j, ridge in enumerate(grid):
            beta = np.linalg.solve(gram + ridge * len(zt) * np.eye(len(gram)), rhs)
            scores[j] += np.abs(residual[test] - zx @ beta).sum()
    return float(grid[int(np.argmin(scores))])


def set_clamp_range(model: Any, range_: Any) -> SugenoYaw:
    """Give a residual SugenoYaw its (3, 2) clamp box (min, max per input)."""
    model.range_ = np.asarray(range_, dtype=float).reshape(3, 2)
    model._range_py = [tuple(float(v) for v in row) for row in model.range_]
    return model


class CameraSugenoYaw(YawModel):
    """
    Target bearing + 27-rule TS residual, on camera features.

    fit(F, y) and predict(F) take camera_features() rows (bearing, elevation,
    area, aspect_ratio, at_border, target_bearing). Learned state: interior_ (the
    residual SugenoYaw of the boxes clear of the border; its range_ is the clamp
    box), border_ (the stacked residual of boxes at the image border, or None
    with too few of them), base_ (TARGET_BASE or BOX_BASE), train_cx_median_
    (the median bearing, for side consistency), n_train_, ridge_ (chosen by
    choose_ridge; not in the model file), platform_geometry_ (set by the caller
    that knows the samples: whether the training rows had their attitude, lever
    arm and height; then the residual is what that camera's geometry missed,
    used on the training camera(s) only; without it the residual also carries
    the lever arm, shared by the platform's other cameras, and is used on all).
    """

    kind = 'sugeno'
    feature_set = FEATURE_SET
    box_columns = tuple(CAMERA_INPUT_COLUMNS)   # the inputs' columns in camera_features() rows
    inputs = CAMERA_INPUTS
    file_block = 'camera_sugeno'
    interior_: SugenoYaw
    border_: SugenoYaw | None
    n_border_: int
    base_: str = TARGET_BASE
    platform_geometry_: bool = False
    camera_interval_: CameraInterval | None = None   # on other cameras (core.camera_interval)

    def residual_inputs(self, F: np.ndarray) -> np.ndarray:
        """(N, 3) residual inputs: the base bearing (the box's at the border), area, aspect."""
        X = F[:, CAMERA_INPUT_COLUMNS].copy()
        if self.base_ == TARGET_BASE:
            X[:, 0] = np.where(F[:, AT_BORDER] > 0, F[:, 0], F[:, TARGET_BEARING])
        return X

    def fit(self, F: np.ndarray, y: np.ndarray) -> 'CameraSugenoYaw':
        F = np.asarray(F, dtype=float)
        self.base_ = TARGET_BASE
        X = self.residual_inputs(F)
        X, y = validate_training_set(X, y)
        border = F[:, AT_BORDER] > 0
        inner = ~border if (~border).sum() >= 2 else np.ones(len(X), bool)
        self.ridge_ = choose_ridge(X[inner], y[inner] - X[inner, 0])
        self.interior_ = fit_residual_sugeno(X[inner], y[inner] - X[inner, 0], self.ridge_)
        self.border_ = None
        if border.sum() >= MIN_BORDER_SAMPLES:
            Xb = X[border]
            rest = y[border] - Xb[:, 0] - self.interior_.predict(self._clamp(Xb, self.interior_))
            self.border_ = fit_residual_sugeno(Xb, rest, RIDGE_BORDER)
        self.train_cx_median_ = float(np.median(X[:, 0]))
        self.n_train_ = int(len(X))
        self.n_border_ = int(border.sum())
        self.train_out_of_range_fraction_ = outside_fraction(self, F)
        return self

    @staticmethod
    def _clamp(X, part):
        return np.clip(X, part.range_[:, 0], part.range_[:, 1])

    def residual(self, F: np.ndarray, own_camera: bool = True) -> np.ndarray:
        """Return the learned correction (degrees) added to each row's base bearing."""
        F = np.asarray(F, dtype=float).reshape(-1, N_CAMERA_FEATURES)
        if not own_camera and self.platform_geometry_:
            return np.zeros(len(F))
        X = self.residual_inputs(F)
        r = self.interior_.predict(self._clamp(X, self.interior_))
        border = F[:, AT_BORDER] > 0
        if border.any():
            if own_camera and self.border_ is not None:
                r[border] += self.border_.predict(self._clamp(X[border], self.border_))
            elif not own_camera:
                r[border] = 0.0
        return r

    def predict(self, F: np.ndarray, own_camera: bool = True) -> np.ndarray:
        """
        Yaw (degrees, positive right) for camera-feature rows.

        own_camera: whether the rows come from a camera the model was fitted on
        (only then is the border correction used; nor any residual when the
        model was fitted with its platform's geometry: platform_geometry_).
        """
        F = np.asarray(F, dtype=float).reshape(-1, N_CAMERA_FEATURES)
        return self.residual_inputs(F)[:, 0] + self.residual(F, own_camera)

    def predict_one(self, bearing: float, area: float, aspect_ratio: float, at_border: float = 0.0,
                    own_camera: bool = True, target_bearing: float | None = None) -> float:
        """
        One box in plain Python: the live node's path (clamps unrolled: every message).

        target_bearing: camera_features' last column; the base of a box clear of
        the border (without it, `bearing` is the base, as residual_inputs makes it).
        """
        target = self.base_ == TARGET_BASE
        if target and target_bearing is not None and not at_border:
            bearing = target_bearing
        if not own_camera and self.platform_geometry_:
            return bearing
        r = _clamped_one(self.interior_, bearing, area, aspect_ratio)
        if at_border:
            if not own_camera:
                return bearing
            if self.border_ is not None:
                r += _clamped_one(self.border_, bearing, area, aspect_ratio)
        return bearing + r

    def training_box(self) -> np.ndarray:
        """(3, 2) array of (q05, q95) per input: the range the model was fit on."""
        return self.interior_.training_box()

    def parts(self) -> list[tuple[str, SugenoYaw]]:
        """(name, SugenoYaw) of the residual models, for files and explain."""
        out = [('interior', self.interior_)]
        if self.border_ is not None:
            out.append(('border', self.border_))
        return out

    def regression_rank(self) -> int | None:
        """Return the rank of the interior residual's ridge design."""
        return self.interior_.rank_

    def block_to_dict(self) -> dict:
        """Return the model file's 'camera_sugeno' block: the base and each residual part."""
        out: dict[str, Any] = {name: _residual_dict(part) for name, part in self.parts()}
        out['base'] = self.base_
        if self.platform_geometry_:     # (files without it: the residual on every camera)
            out['platform_geometry'] = True
        if self.camera_interval_ is not None:   # (without: its own interval everywhere)
            out[OTHER_CAMERAS] = self.camera_interval_.to_dict()
        return out

    def read_block(self, r: Any, data: dict[str, Any]) -> None:
        """Set the learned state from the model file's 'camera_sugeno' block (r: FieldReader)."""
        parts = r.get(data, 'camera_sugeno', 'dict')
        for name in parts:
            if name not in ('interior', 'border', 'base', 'platform_geometry', OTHER_CAMERAS):
                r.fail(f'camera_sugeno.{name}', "expected only 'interior', 'border', 'base', "
                       f"'platform_geometry' and '{OTHER_CAMERAS}'")
        self.platform_geometry_ = parts.get('platform_geometry', False)
        if not isinstance(self.platform_geometry_, bool):
            r.fail('camera_sugeno.platform_geometry',
                   f'expected true or false, got {self.platform_geometry_!r:.60}')
        self.base_ = r.get(data, 'camera_sugeno.base', 'str') if 'base' in parts else BOX_BASE
        if self.base_ not in (TARGET_BASE, BOX_BASE):
            r.fail('camera_sugeno.base', f"expected '{TARGET_BASE}' or '{BOX_BASE}'")
        self.interior_ = _read_residual(r, data, 'camera_sugeno.interior')
        self.border_ = (_read_residual(r, data, 'camera_sugeno.border') if 'border' in parts
                        else None)
        self.n_border_ = self.border_.n_train_ if self.border_ is not None else 0
        self.camera_interval_ = (_read_camera_interval(r, parts[OTHER_CAMERAS],
                                                       f'camera_sugeno.{OTHER_CAMERAS}')
                                 if OTHER_CAMERAS in parts else None)

    def rules_text(self) -> list[str]:
        """Return the 27 rules of each residual part in words and numbers."""
        base = ("the target centre's bearing (the box's at the border)"
                if self.base_ == TARGET_BASE else 'bearing')
        lines = [f'yaw = {base} + residual; residual rules (inputs clamped to the training '
                 f'range):']
        for name, part in self.parts():
            if name == 'border':
                lines.append(f'boxes within {BORDER_FRACTION:.1%} of the image border, on the '
                             f'training camera(s) only, add:')
            for i, (p, q, s, t) in enumerate(part.coef_):
                c, a, r = antecedent_names(i)
                lines.append(f'{name[0].upper()}{i + 1:02d}: IF bearing is {c} AND area is {a} '
                             f'AND aspect_ratio is {r} THEN residual = {p:+.6g}*bearing '
                             f'{q:+.6g}*area {s:+.6g}*aspect_ratio {t:+.6g}')
        return lines

    def membership_text(self) -> list[str]:
        """Return the breakpoints and clamp range of each residual part."""
        lines = []
        for name, part in self.parts():
            rows = zip(CAMERA_INPUTS, part.breakpoints_, part.range_)
            for input_name, (lo, mid, hi), (a, b) in rows:
                lines.append(f'{name} {input_name}: q05={lo:.6g} q50={mid:.6g} q95={hi:.6g} '
                             f'(clamped to {a:.6g}..{b:.6g})')
        return lines

    def parts_used(self, at_border: bool, own_camera: bool = True) -> list:
        """(name, SugenoYaw) of the residual parts predict_one adds for such a box."""
        if not own_camera and (at_border or self.platform_geometry_):
            return []   # another camera's border box (or any, platform known): the base alone
        return [(name, part) for name, part in self.parts() if name == 'interior' or at_border]

    @staticmethod
    def part_strengths(part: SugenoYaw, x: Any) -> tuple:
        """(w, w_bar) of one part's 27 rules for one (bearing, area, aspect), clamped as used."""
        x = np.clip(np.asarray(x, dtype=float).reshape(1, 3), part.range_[:, 0],
                    part.range_[:, 1])
        return part.firing_strengths(x)

    def firing_strengths(self, x: Any) -> Any:
        """(w, w_bar) of the interior part's 27 rules for one (bearing, area, aspect)."""
        return self.part_strengths(self.interior_, x)


def _clamped_one(part: Any, bearing: float, area: float, aspect_ratio: float) -> float:
    """
    part.predict_one of one box with each input clamped to the part's range (the node's path).

    Each clamp is min(max(v, lo), hi) written as two conditional expressions: the same
    value for every input (NaN passes, ties keep v), without the two builtin calls.
    """
    (b_lo, b_hi), (a_lo, a_hi), (r_lo, r_hi) = part._range_py
    b = b_lo if b_lo > bearing else bearing
    a = a_lo if a_lo > area else area
    r = r_lo if r_lo > aspect_ratio else aspect_ratio
    return part.predict_one(b_hi if b_hi < b else b, a_hi if a_hi < a else a,
                            r_hi if r_hi < r else r)


def _residual_dict(part):
    """One residual TS of a camera model: breakpoints, clamp range, rules."""
    return {
        'breakpoints': breakpoints_dict(part.breakpoints_, CAMERA_INPUTS),
        'clamp': {name: [float(lo), float(hi)] for name, (lo, hi) in
                  zip(CAMERA_INPUTS, part.range_)},
        'rank': int(part.rank_),
        'n_train': int(part.n_train_),
        'rules': rules_dict(part.coef_, CAMERA_INPUTS),
    }


def _read_camera_interval(r, d, base):
    """Return the CameraInterval of the model file's record, every number checked."""
    r.check(d, base, 'dict')
    q, qb = (r.get(d, key, 'number', base) for key in ('quantile', 'border_quantile'))
    n, nb = (r.get(d, key, 'int', base) for key in ('n_calibration', 'n_border'))
    if not (q > 0 and qb > 0 and n >= 1 and nb >= 0):
        r.fail(base, 'expected positive quantiles, n_calibration >= 1, n_border >= 0')
    for key, value in (('rho_px', RHO_PX), ('power', POWER)):
        if key in d and r.get(d, key, 'number', base) != value:
            r.fail(f'{base}.{key}', f"expected {value:g} (this version's scale)")
    norm = r.get(d, 'norm', 'number', base) if 'norm' in d else OLD_NORM   # older: quadrature
    if norm not in (NORM, OLD_NORM):
        r.fail(f'{base}.norm', f'expected {NORM:g} (or {OLD_NORM:g}, an older file)')
    return CameraInterval(q, qb, n, nb, norm)


def _read_residual(r, data, base):
    part = SugenoYaw()
    part.breakpoints_, part.rank_, part.coef_ = read_sugeno_block(r, data, base, CAMERA_INPUTS)
    clamp = np.empty((3, 2))
    for j, name in enumerate(CAMERA_INPUTS):
        pair = r.get(data, f'{base}.clamp.{name}', 'list')
        if len(pair) != 2:
            r.fail(f'{base}.clamp.{name}', 'expected [min, max]')
        clamp[j] = [r.check(v, f'{base}.clamp.{name}', 'number') for v in pair]
        if not clamp[j, 0] <= clamp[j, 1]:
            r.fail(f'{base}.clamp.{name}', 'expected min <= max')
    part.n_train_ = r.get(data, f'{base}.n_train', 'int')
    part.train_cx_median_ = float(part.breakpoints_[0, 1])
    part._prepare()
    return set_clamp_range(part, clamp)
