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
Versioned JSON model files (docs/conventions.md, model files): complete, validated, atomic.

A file holds everything needed to predict plus the label convention and
provenance. Floats are written with repr (shortest round-trip), so a
save/load round trip predicts bit-identically. No pickle anywhere.
"""

import json
import math
import os
from typing import Any, NoReturn

import numpy as np

from .camera import CAMERA_INPUTS, CameraModel
from .camera_sugeno import CameraSugenoYaw, FEATURE_SET as CAMERA_SET, set_clamp_range
from .conventions import FILE_CONVENTION, mode_of_file_convention
from .estimator import YawModel
from .features import MODEL_INPUTS
from .kinds import MODEL_KINDS
from .mamdani import GRID_POINTS, output_grid, output_sets
from .membership import EPS
from .rules import antecedent_names, MAMDANI_CONSEQUENTS, N_RULES, OUTPUT_LABELS, TERMS
from .sugeno import SugenoYaw
from .. import __version__
from ..atomic import atomic_write_text
from ..errors import FuzzyYawError, ModelFileError

FORMAT = 'fuzzy_yaw_ros/model'
VERSION = 1
# No fit comes near this (the shipped models' largest number is about 200); a
# coefficient near the float range makes ordinary inputs overflow to an infinite
# yaw (s * aspect_ratio), one up to this cannot (aspect ratios stop at 1e9).
MAX_MAGNITUDE = 1e200
# The share of the training rows outside the training box (core.training_range), recorded at
# fit time; optional, so files written before it load (the fraction is then unknown).
TRAIN_FRACTION = 'train_out_of_range_fraction'


def model_to_dict(model: YawModel, provenance: dict | None = None) -> dict:
    """Return the JSON-ready dict of a fitted model."""
    camera_set = model.feature_set == CAMERA_SET
    d = {
        'format': FORMAT,
        'version': VERSION,
        'kind': model.kind,
        'feature_set': CAMERA_SET if camera_set else 'paper',
        'inputs': list(CAMERA_INPUTS if camera_set else MODEL_INPUTS),
        'epsilon': EPS,
        'label_convention': dict(FILE_CONVENTION[model.label_mode]),
        'terms': {k: list(v) for k, v in TERMS.items()},
        'train_cx_median': float(model.train_cx_median_),
        'n_train': int(model.n_train_),
        **_train_fraction_dict(model),
        'cameras': [dict(cam.to_dict(), n_samples=int(n))
                    for cam, n in getattr(model, 'cameras_', ())],
    }
    if camera_set:
        d['camera_sugeno'] = {name: _residual_dict(part) for name, part in model.parts()}
    elif model.kind == 'sugeno':
        d['sugeno'] = {
            'breakpoints': {name: dict(zip(('q05', 'q50', 'q95'), map(float, row)))
                            for name, row in zip(MODEL_INPUTS, model.breakpoints_)},
            'rank': int(model.rank_),
            'rules': [dict(_rule_head(i), **dict(zip('pqst', map(float, model.coef_[i]))))
                      for i in range(N_RULES)],
        }
    else:
        sets = output_sets(model.theta_min_, model.theta_max_)
        grid = output_grid(model.theta_min_, model.theta_max_)
        d['mamdani'] = {
            'normalization': {name: {'q05': float(lo), 'q95': float(hi)}
                              for name, (lo, hi) in zip(MODEL_INPUTS, model.norm_)},
            'theta_min': float(model.theta_min_),
            'theta_max': float(model.theta_max_),
            'output_sets': {label: [float(v) for v in abc]
                            for label, abc in zip(OUTPUT_LABELS, sets)},
            'grid': {'lo': float(grid[0]), 'hi': float(grid[-1]), 'points': GRID_POINTS},
            'rules': [dict(_rule_head(i), consequent=MAMDANI_CONSEQUENTS[i])
                      for i in range(N_RULES)],
        }
    prov = {'package_version': __version__}
    prov.update(provenance or model.provenance)
    d['provenance'] = prov
    return d


def _train_fraction_dict(model):
    """Return the training set's own out-of-range fraction entry ({} when it is unknown)."""
    fraction = getattr(model, 'train_out_of_range_fraction_', None)
    return {} if fraction is None else {TRAIN_FRACTION: float(fraction)}


def _rule_head(i, inputs=MODEL_INPUTS):
    return {'rule': i + 1, 'antecedent': dict(zip(inputs, antecedent_names(i)))}


def _residual_dict(part):
    """One residual TS of a camera model: breakpoints, clamp range, rules."""
    return {
        'breakpoints': {name: dict(zip(('q05', 'q50', 'q95'), map(float, row)))
                        for name, row in zip(CAMERA_INPUTS, part.breakpoints_)},
        'clamp': {name: [float(lo), float(hi)] for name, (lo, hi) in
                  zip(CAMERA_INPUTS, part.range_)},
        'rank': int(part.rank_),
        'n_train': int(part.n_train_),
        'rules': [dict(_rule_head(i, CAMERA_INPUTS),
                       **dict(zip('pqst', map(float, part.coef_[i])))) for i in range(N_RULES)],
    }


def save_model(model: YawModel, path: str | os.PathLike, provenance: dict | None = None) -> None:
    """Write the model file atomically (the old file stays intact on failure)."""
    text = json.dumps(model_to_dict(model, provenance), indent=2, allow_nan=False) + '\n'
    atomic_write_text(path, text)


def load_model(path: str | os.PathLike) -> YawModel:
    """Read and validate a model file; raise ModelFileError naming the bad field."""
    try:
        with open(path, 'r', encoding='utf-8') as handle:
            text = handle.read()
    except OSError as exc:
        raise ModelFileError(f'{path}: cannot read model file: {exc.strerror or exc}') from None
    except UnicodeDecodeError:
        raise ModelFileError(f'{path}: not a text (UTF-8 JSON) model file') from None
    try:
        data = json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float)
    except (ValueError, RecursionError) as exc:
        raise ModelFileError(f'{path}: not valid JSON: {exc}') from None
    model = model_from_dict(data, source=str(path))
    model.path = str(path)
    return model


def _reject_constant(name):
    raise ValueError(f'non-finite number {name} is not allowed')


def _finite_float(text):
    value = float(text)
    if not math.isfinite(value):  # 1e400: what json.loads would make infinite
        raise ValueError(f'number {text[:40]} is out of the float range')
    return value


class _Reader:
    """Typed access to nested fields with errors that name the field path."""

    def __init__(self, source):
        self.source = source

    def fail(self, path, what) -> NoReturn:
        raise ModelFileError(f"{self.source}: field '{path}': {what}")

    def get(self, d, path, kind, base=None):
        """d[path] checked as `kind`; `base` is d's own path, for the messages."""
        obj = d
        walked = [base] if base else []
        for key in path.split('.'):
            if not isinstance(obj, dict):
                self.fail('.'.join(walked), 'expected an object')
            walked.append(key)
            if key not in obj:
                self.fail('.'.join(walked), 'missing')
            obj = obj[key]
        return self.check(obj, '.'.join(walked), kind)

    def check(self, value, path, kind):
        if kind == 'number':
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not abs(value) <= MAX_MAGNITUDE:
                self.fail(path, f'expected a finite number (magnitude <= {MAX_MAGNITUDE:g}), '
                          f'got {value!r:.60}')
            return float(value)
        if kind == 'int':
            if isinstance(value, bool) or not isinstance(value, int):
                self.fail(path, f'expected an integer, got {value!r:.60}')
            return value
        if kind == 'str':
            if not isinstance(value, str):
                self.fail(path, f'expected a string, got {value!r:.60}')
            return value
        if kind == 'dict':
            if not isinstance(value, dict):
                self.fail(path, f'expected an object, got {type(value).__name__}')
            return value
        if kind == 'list':
            if not isinstance(value, list):
                self.fail(path, f'expected a list, got {type(value).__name__}')
            return value
        raise AssertionError(kind)


def model_from_dict(data: Any, source: str = '<model>') -> YawModel:
    """Validate a model dict and build the fitted model."""
    r = _Reader(source)
    r.check(data, '(top level)', 'dict')
    fmt = r.get(data, 'format', 'str')
    if fmt != FORMAT:
        r.fail('format', f'expected {FORMAT!r}, got {fmt!r}')
    version = r.get(data, 'version', 'int')
    if version != VERSION:
        r.fail('version', f'unsupported version {version} (this package reads {VERSION})')
    kind = r.get(data, 'kind', 'str')
    if kind not in MODEL_KINDS:
        r.fail('kind', f"expected {' or '.join(map(repr, MODEL_KINDS))}, got {kind!r}")
    feature_set = r.get(data, 'feature_set', 'str') if 'feature_set' in data else 'paper'
    if feature_set not in ('paper', CAMERA_SET):
        r.fail('feature_set', f"expected 'paper' or {CAMERA_SET!r}, got {feature_set!r}")
    camera_set = feature_set == CAMERA_SET
    if camera_set and kind != 'sugeno':
        r.fail('kind', f'the {CAMERA_SET} feature set has a sugeno model only, got {kind!r}')
    inputs = CAMERA_INPUTS if camera_set else MODEL_INPUTS
    if r.get(data, 'inputs', 'list') != list(inputs):
        r.fail('inputs', f'expected {list(inputs)}')
    if r.get(data, 'epsilon', 'number') != EPS:
        r.fail('epsilon', f'expected {EPS}')
    if r.get(data, 'terms', 'dict') != {k: list(v) for k, v in TERMS.items()}:
        r.fail('terms', 'linguistic terms differ from the 27-rule grid of the paper')
    conv = r.get(data, 'label_convention', 'dict')
    label_mode = mode_of_file_convention(conv)
    if label_mode is None:
        expected = FILE_CONVENTION['relative']
        for key, value in expected.items():  # name the first field that is neither
            if all(conv.get(key) != c.get(key) for c in FILE_CONVENTION.values()):
                r.fail(f'label_convention.{key}', f'expected {value!r}, got {conv.get(key)!r}')
        r.fail('label_convention', 'expected one of the conventions '
               f'{", ".join(FILE_CONVENTION)} exactly, got {conv!r}')
    median = r.get(data, 'train_cx_median', 'number')
    n_train = r.get(data, 'n_train', 'int')
    if n_train < 2:
        r.fail('n_train', f'expected at least 2, got {n_train}')
    fraction = r.get(data, TRAIN_FRACTION, 'number') if TRAIN_FRACTION in data else None
    if fraction is not None and not 0.0 <= fraction <= 1.0:
        r.fail(TRAIN_FRACTION, f'expected a fraction in [0, 1], got {fraction!r}')
    provenance = r.get(data, 'provenance', 'dict')

    cameras = _read_cameras(r, data)
    model: YawModel = CameraSugenoYaw() if camera_set else MODEL_KINDS[kind]()
    model.train_cx_median_ = median
    model.n_train_ = n_train
    model.train_out_of_range_fraction_ = fraction
    model.cameras_ = cameras
    if camera_set:
        _fill_camera_sugeno(r, data, model)
    elif kind == 'sugeno':
        _fill_sugeno(r, data, model)
    else:
        _fill_mamdani(r, data, model)
    model.provenance = provenance
    model.label_mode = label_mode
    return model


def _read_cameras(r, data):
    """[(CameraModel, n_samples)] from the optional 'cameras' list."""
    out = []
    for i, rec in enumerate(r.get(data, 'cameras', 'list') if 'cameras' in data else []):
        path = f'cameras[{i}]'
        r.check(rec, path, 'dict')
        for key in ('width', 'height', 'fx', 'fy', 'cx', 'cy', 'pitch_deg'):
            r.get(rec, key, 'number', path)
        for j, v in enumerate(r.get(rec, 'd', 'list', path)):
            r.check(v, f'{path}.d[{j}]', 'number')
        r.get(rec, 'distortion_model', 'str', path)
        n = r.get(rec, 'n_samples', 'int', path)
        try:
            out.append((CameraModel.from_dict(rec), n))
        except FuzzyYawError as exc:
            r.fail(path, str(exc))
    return out


def _check_rules(r, rules, base, inputs=MODEL_INPUTS):
    if len(rules) != N_RULES:
        r.fail(base, f'expected {N_RULES} rules, got {len(rules)}')
    for i, rule in enumerate(rules):
        path = f'{base}[{i}]'
        r.check(rule, path, 'dict')
        if r.get(rule, 'rule', 'int', path) != i + 1:
            r.fail(f'{path}.rule', f'expected {i + 1} (rules are in table order)')
        ante = r.get(rule, 'antecedent', 'dict', path)
        if ante != dict(zip(inputs, antecedent_names(i))):
            r.fail(f'{path}.antecedent', f'expected {dict(zip(inputs, antecedent_names(i)))}')
    return rules


def _read_sugeno_block(r, data, base, inputs):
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
    rules = _check_rules(r, r.get(data, f'{base}.rules', 'list'), f'{base}.rules', inputs)
    coef = np.array([[r.get(rule, key, 'number', f'{base}.rules[{i}]') for key in 'pqst']
                     for i, rule in enumerate(rules)])
    return bp, rank, coef


def _fill_sugeno(r, data, model):
    model.breakpoints_, model.rank_, model.coef_ = _read_sugeno_block(r, data, 'sugeno',
                                                                      MODEL_INPUTS)
    model._prepare()


def _fill_camera_sugeno(r, data, model):
    parts = r.get(data, 'camera_sugeno', 'dict')
    for name in parts:
        if name not in ('interior', 'border'):
            r.fail(f'camera_sugeno.{name}', "expected only 'interior' and 'border'")
    model.interior_ = _read_residual(r, data, 'camera_sugeno.interior')
    model.border_ = (_read_residual(r, data, 'camera_sugeno.border') if 'border' in parts
                     else None)
    model.n_border_ = model.border_.n_train_ if model.border_ is not None else 0


def _read_residual(r, data, base):
    part = SugenoYaw()
    part.breakpoints_, part.rank_, part.coef_ = _read_sugeno_block(r, data, base, CAMERA_INPUTS)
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


def _fill_mamdani(r, data, model):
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
    sets = output_sets(tmin, tmax)
    for label, abc in zip(OUTPUT_LABELS, sets):
        path = f'mamdani.output_sets.{label}'
        got = r.get(data, path, 'list')
        if len(got) != 3 or any(r.check(v, path, 'number') != e for v, e in zip(got, abc)):
            r.fail(path, f'expected {[float(v) for v in abc]} (derived from theta_min/max)')
    grid = output_grid(tmin, tmax)
    for key, expected in (('lo', grid[0]), ('hi', grid[-1])):
        if r.get(data, f'mamdani.grid.{key}', 'number') != expected:
            r.fail(f'mamdani.grid.{key}', f'expected {float(expected)!r} (theta range +- 5 deg)')
    if r.get(data, 'mamdani.grid.points', 'int') != GRID_POINTS:
        r.fail('mamdani.grid.points', f'expected {GRID_POINTS}')
    rules = _check_rules(r, r.get(data, 'mamdani.rules', 'list'), 'mamdani.rules')
    for i, rule in enumerate(rules):
        if r.get(rule, 'consequent', 'str', f'mamdani.rules[{i}]') != MAMDANI_CONSEQUENTS[i]:
            r.fail(f'mamdani.rules[{i}].consequent',
                   f'expected {MAMDANI_CONSEQUENTS[i]!r} (the appendix rule table)')
    model.norm_ = norm
    model.theta_min_ = tmin
    model.theta_max_ = tmax
    model._prepare()
