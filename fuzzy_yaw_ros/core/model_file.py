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

"""Versioned JSON model files, validated and atomic; a round trip predicts bit-identically."""

import json
import math
import os
from typing import Any

import numpy as np

from .camera import CameraModel
from .conventions import FILE_CONVENTION, mode_of_file_convention
from .estimator import YawModel
from .file_fields import FieldReader, MAX_MAGNITUDE
from .kinds import FEATURE_SETS, kinds_of, model_class, MODEL_KINDS
from .membership import EPS
from .rules import N_RULES, TERMS
from .uncertainty import ConformalInterval
from .. import __version__
from ..atomic import atomic_write_text
from ..errors import FuzzyYawError, ModelFileError

FORMAT = 'fuzzy_yaw_ros/model'
VERSION = 1
__all__ = ['FORMAT', 'load_model', 'MAX_MAGNITUDE', 'model_from_dict', 'model_to_dict',
           'save_model', 'VERSION']
# The share of the training rows outside the training box (core.training_range), recorded at
# fit time; optional, so files written before it load (the fraction is then unknown).
TRAIN_FRACTION = 'train_out_of_range_fraction'
# The 90 % interval (core.uncertainty); optional: files without it load, with no interval.
UNCERTAINTY = 'uncertainty'


def model_to_dict(model: YawModel, provenance: dict | None = None) -> dict:
    """Return the JSON-ready dict of a fitted model (its kind writes its own block)."""
    model.check_fitted()
    d = {
        'format': FORMAT,
        'version': VERSION,
        'kind': model.kind,
        'feature_set': model.feature_set,
        'inputs': list(model.inputs),
        'epsilon': EPS,
        'label_convention': dict(FILE_CONVENTION[model.label_mode]),
        'terms': {k: list(v) for k, v in TERMS.items()},
        'train_cx_median': float(model.train_cx_median_),
        'n_train': int(model.n_train_),
        **_train_fraction_dict(model),
        'cameras': [dict(cam.to_dict(), n_samples=int(n))
                    for cam, n in getattr(model, 'cameras_', ())],
        model.file_block: model.block_to_dict(),
    }
    interval = getattr(model, 'interval_', None)
    if interval is not None:
        d[UNCERTAINTY] = interval.to_dict()
    prov = {'package_version': __version__}
    prov.update(provenance or model.provenance)
    d['provenance'] = prov
    return d


def _train_fraction_dict(model):
    """Return the training set's own out-of-range fraction entry ({} when it is unknown)."""
    fraction = getattr(model, 'train_out_of_range_fraction_', None)
    return {} if fraction is None else {TRAIN_FRACTION: float(fraction)}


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


def model_from_dict(data: Any, source: str = '<model>') -> YawModel:
    """Validate a model dict and build the fitted model."""
    r = FieldReader(source)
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
    if feature_set not in FEATURE_SETS:
        r.fail('feature_set', f"expected {' or '.join(map(repr, FEATURE_SETS))}, got "
               f'{feature_set!r}')
    cls = model_class(kind, feature_set)
    if cls is None:
        r.fail('kind', f'the {feature_set} feature set has a {" or ".join(kinds_of(feature_set))} '
               f'model only, got {kind!r}')
    if r.get(data, 'inputs', 'list') != list(cls.inputs):
        r.fail('inputs', f'expected {list(cls.inputs)}')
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
    model = cls()
    model.train_cx_median_ = median
    model.n_train_ = n_train
    model.train_out_of_range_fraction_ = fraction
    model.cameras_ = cameras
    model.read_block(r, data)
    if UNCERTAINTY in data:
        model.interval_ = _read_uncertainty(r, r.get(data, UNCERTAINTY, 'dict'))
    model.provenance = provenance
    model.label_mode = label_mode
    return model


def _read_uncertainty(r, d):
    """Return the ConformalInterval of the 'uncertainty' record, every number checked."""
    base = UNCERTAINTY

    def numbers(key, shape):
        rows = r.get(d, key, 'list', base)
        flat = rows if len(shape) == 1 else [v for row in rows
                                             for v in r.check(row, f'{base}.{key}', 'list')]
        if len(flat) != int(np.prod(shape)) or len(rows) != shape[0]:
            r.fail(f'{base}.{key}', f'expected {"x".join(map(str, shape))} numbers')
        return [r.check(v, f'{base}.{key}', 'number') for v in flat]

    quantile = r.get(d, 'quantile', 'number', base)
    n = r.get(d, 'n_calibration', 'int', base)
    scale = numbers('rule_scale', (N_RULES,))
    if quantile < 0 or n < 1 or min(scale) < 0:
        r.fail(base, 'expected a non-negative quantile and rule_scale, n_calibration >= 1')
    return ConformalInterval(numbers('breakpoints', (3, 3)), scale, numbers('range', (3, 2)),
                             quantile, n)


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
