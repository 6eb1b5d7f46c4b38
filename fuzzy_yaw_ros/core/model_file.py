"""Versioned JSON model files (docs/conventions.md, model files): complete, validated, atomic.

A file holds everything needed to predict plus the label convention and
provenance. Floats are written with repr (shortest round-trip), so a
save/load round trip predicts bit-identically. No pickle anywhere.
"""

import json
import math

import numpy as np

from .. import __version__
from ..atomic import atomic_write_text
from ..errors import ModelFileError
from .features import MODEL_INPUTS
from .kinds import MODEL_KINDS
from .mamdani import GRID_POINTS, output_grid, output_sets
from .membership import EPS
from .rules import MAMDANI_CONSEQUENTS, N_RULES, OUTPUT_LABELS, TERMS, antecedent_names

FORMAT = 'fuzzy_yaw_ros/model'
VERSION = 1
LABEL_CONVENTION = {
    'quantity': 'bearing of the UGV from the camera forward axis, horizontal plane',
    'units': 'deg',
    'positive': 'right (clockwise seen from above)',
}
# No fit comes near this (the shipped models' largest number is about 200); a
# coefficient near the float range makes ordinary inputs overflow to an infinite
# yaw (s * aspect_ratio), one up to this cannot (aspect ratios stop at 1e9).
MAX_MAGNITUDE = 1e200


def model_to_dict(model, provenance=None):
    """The JSON-ready dict of a fitted model."""
    d = {
        'format': FORMAT,
        'version': VERSION,
        'kind': model.kind,
        'inputs': list(MODEL_INPUTS),
        'epsilon': EPS,
        'label_convention': dict(LABEL_CONVENTION),
        'terms': {k: list(v) for k, v in TERMS.items()},
        'train_cx_median': float(model.train_cx_median_),
        'n_train': int(model.n_train_),
    }
    if model.kind == 'sugeno':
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


def _rule_head(i):
    return {'rule': i + 1, 'antecedent': dict(zip(MODEL_INPUTS, antecedent_names(i)))}


def save_model(model, path, provenance=None):
    """Write the model file atomically (the old file stays intact on failure)."""
    text = json.dumps(model_to_dict(model, provenance), indent=2, allow_nan=False) + '\n'
    atomic_write_text(path, text)


def load_model(path):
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

    def fail(self, path, what):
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


def model_from_dict(data, source='<model>'):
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
    if r.get(data, 'inputs', 'list') != list(MODEL_INPUTS):
        r.fail('inputs', f'expected {list(MODEL_INPUTS)}')
    if r.get(data, 'epsilon', 'number') != EPS:
        r.fail('epsilon', f'expected {EPS}')
    if r.get(data, 'terms', 'dict') != {k: list(v) for k, v in TERMS.items()}:
        r.fail('terms', 'linguistic terms differ from the 27-rule grid of the paper')
    conv = r.get(data, 'label_convention', 'dict')
    for key, value in LABEL_CONVENTION.items():
        if conv.get(key) != value:
            r.fail(f'label_convention.{key}', f'expected {value!r}, got {conv.get(key)!r}')
    median = r.get(data, 'train_cx_median', 'number')
    n_train = r.get(data, 'n_train', 'int')
    if n_train < 2:
        r.fail('n_train', f'expected at least 2, got {n_train}')
    provenance = r.get(data, 'provenance', 'dict')

    model = MODEL_KINDS[kind]()
    model.train_cx_median_ = median
    model.n_train_ = n_train
    if kind == 'sugeno':
        _fill_sugeno(r, data, model)
    else:
        _fill_mamdani(r, data, model)
    model.provenance = provenance
    return model


def _check_rules(r, rules, base):
    if len(rules) != N_RULES:
        r.fail(base, f'expected {N_RULES} rules, got {len(rules)}')
    for i, rule in enumerate(rules):
        path = f'{base}[{i}]'
        r.check(rule, path, 'dict')
        if r.get(rule, 'rule', 'int', path) != i + 1:
            r.fail(f'{path}.rule', f'expected {i + 1} (rules are in table order)')
        ante = r.get(rule, 'antecedent', 'dict', path)
        if ante != dict(zip(MODEL_INPUTS, antecedent_names(i))):
            r.fail(f'{path}.antecedent', f'expected {dict(zip(MODEL_INPUTS, antecedent_names(i)))}')
    return rules


def _fill_sugeno(r, data, model):
    bp = np.empty((3, 3))
    for j, name in enumerate(MODEL_INPUTS):
        for k, q in enumerate(('q05', 'q50', 'q95')):
            bp[j, k] = r.get(data, f'sugeno.breakpoints.{name}.{q}', 'number')
        if not bp[j, 0] <= bp[j, 1] <= bp[j, 2]:
            r.fail(f'sugeno.breakpoints.{name}', 'expected q05 <= q50 <= q95')
    rank = r.get(data, 'sugeno.rank', 'int')
    if not 0 <= rank <= 4 * N_RULES:
        r.fail('sugeno.rank', f'expected 0..{4 * N_RULES}, got {rank}')
    rules = _check_rules(r, r.get(data, 'sugeno.rules', 'list'), 'sugeno.rules')
    coef = np.array([[r.get(rule, key, 'number', f'sugeno.rules[{i}]') for key in 'pqst']
                     for i, rule in enumerate(rules)])
    model.breakpoints_ = bp
    model.coef_ = coef
    model.rank_ = rank
    model._prepare()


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
