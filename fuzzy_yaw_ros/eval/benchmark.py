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
The paper's evaluation protocol (paper sections 5-6): seeded splits, fits, metrics, timing.

Every model is a fresh estimator fitted on the train rows only, scored with the train split's
median c_x and timed the same way, BLAS on one thread (docs/benchmark.md, protocol, timing).
"""

import contextlib
import time
from typing import Any, Callable, Sequence

import numpy as np

from .baselines import BASELINES, make_baseline
from .protocol import n_train_for, split_indices
from ..core import compute_metrics, validate_features
from ..core.kinds import MODEL_KINDS
from ..core.metrics import METRIC_KEYS
from ..errors import InputError
from ..parallel import iter_tasks

MODEL_NAMES = ('mamdani', 'sugeno', 'linear', 'ridge', 'svr', 'rf', 'mlp')
# Opt-in (--models ...,pinhole): needs the camera intrinsics of every sample.
PINHOLE = 'pinhole'
OPTIONAL_MODELS = (PINHOLE,)
PINHOLE_INFO = ('Pinhole bearing', 'Calibrated geometry, no training',
                'atan2(x, cos(pitch) - y sin(pitch)) of the undistorted box centre '
                '(core/camera.py)')
# The paper's Table 4 rules out ddof=0 (docs/benchmark.md, protocol).
SUMMARY_DDOF = 1
TRAIN_FRAC = 0.7
MIN_SAMPLES = 10
DEFAULT_MIN_TIMING_S = 0.2
MIN_TIMING_RUNS = 3
MAX_TIMING_RUNS = 1000
TIMING_KEYS = ('fit_s', 'infer_ms_per_sample')
BLAS_THREADS = 1


def _baseline_info(name):
    return PINHOLE_INFO if name == PINHOLE else BASELINES[name]


def model_label(name: str) -> str:
    return MODEL_KINDS[name].label if name in MODEL_KINDS else _baseline_info(name)[0]


def model_structure(name: str) -> str:
    return MODEL_KINDS[name].structure if name in MODEL_KINDS else _baseline_info(name)[1]


class PinholeBearing:
    """
    The calibrated pinhole bearing as a benchmark model: nothing to fit.

    Built with the bearing of every sample; predict(X) answers for the rows
    it was told are being predicted (`rows`), so the protocol can treat it as
    any other model.
    """

    def __init__(self, bearing):
        self.bearing = np.asarray(bearing, dtype=float)
        self.rows = None

    def fit(self, X: Any, y: Any) -> Any:
        """Learn nothing: the bearing comes from the calibration."""
        return self

    def predict(self, X: Any) -> Any:
        """Return the bearing of the rows in `rows` (degrees, positive right)."""
        return self.bearing[self.rows].copy()


def make_model(name: str, bearing: Any = None) -> Any:
    """Return a fresh unfitted model: ours from the core, the baselines from scikit-learn."""
    if name in MODEL_KINDS:
        return MODEL_KINDS[name]()
    if name == PINHOLE:
        return PinholeBearing(bearing)
    return make_baseline(name)


def parse_models(text: str) -> tuple[str, ...]:
    """'mamdani,sugeno' -> ('mamdani', 'sugeno') in the canonical order; InputError if unknown."""
    names = [t.strip().lower() for t in text.split(',') if t.strip()]
    if not names:
        raise InputError('--models: empty list')
    known = MODEL_NAMES + OPTIONAL_MODELS
    unknown = [n for n in names if n not in known]
    if unknown:
        raise InputError(f'--models: unknown model(s) {", ".join(unknown)} '
                         f'(choose from {",".join(known)})')
    return tuple(n for n in known if n in names)


def split_seeds(seed: int, splits: int) -> list[int]:
    """Return the recorded seed of every split: split k uses seed + k."""
    return [int(seed) + k for k in range(splits)]


def time_inference(model: Any, X: np.ndarray,
                   min_timing_s: float = DEFAULT_MIN_TIMING_S) -> tuple[np.ndarray, float, int]:
    """(predictions, ms per sample, runs): repeated batch predict over X, median run."""
    runs = []
    pred = None
    start_all = time.perf_counter()
    while True:
        t0 = time.perf_counter()
        out = model.predict(X)
        runs.append(time.perf_counter() - t0)
        if pred is None:
            pred = np.asarray(out, dtype=float).reshape(-1)
        done = len(runs) >= MIN_TIMING_RUNS and time.perf_counter() - start_all >= min_timing_s
        if done or len(runs) >= MAX_TIMING_RUNS:
            break
    return pred, float(np.median(runs)) / len(X) * 1e3, len(runs)


def fit_split(X: np.ndarray, y: np.ndarray, train_idx: np.ndarray, models: tuple[str],
              bearing: Any = None) -> tuple[dict[str, Any], dict[str, float]]:
    """
    {name: fitted model} for one split, every model fitted on the train rows only.

    Also returns the fit time of each (one perf_counter interval).
    """
    X_train, y_train = X[train_idx], y[train_idx]
    fitted, fit_s = {}, {}
    for name in models:
        model = make_model(name, bearing)
        t0 = time.perf_counter()
        model.fit(X_train, y_train)
        fit_s[name] = time.perf_counter() - t0
        fitted[name] = model
    return fitted, fit_s


def _blas_limit():
    """Return a context limiting BLAS to BLAS_THREADS (None without threadpoolctl)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return None
    return threadpool_limits(limits=BLAS_THREADS)


def run_benchmark(X: np.ndarray, y: np.ndarray, seed: int = 0, splits: int = 5,
                  models: tuple[str, ...] = MODEL_NAMES,
                  min_timing_s: float = DEFAULT_MIN_TIMING_S,
                  progress: Callable[..., Any] | None = None, bearing: np.ndarray | None = None,
                  jobs: int | None = 1) -> tuple[dict[str, Any], dict[str, Any]]:
    """run_protocol with BLAS limited to one thread (when threadpoolctl is there)."""
    limit = _blas_limit()
    if limit is None:
        result, extras = run_protocol(X, y, seed, splits, models, min_timing_s, progress,
                                      bearing, jobs)
        result['protocol']['blas_threads'] = 'library default'
        return result, extras
    with limit:
        result, extras = run_protocol(X, y, seed, splits, models, min_timing_s, progress,
                                      bearing, jobs)
    result['protocol']['blas_threads'] = BLAS_THREADS
    return result, extras


def run_one(X: np.ndarray, y: np.ndarray, train_idx: np.ndarray, test_idx: np.ndarray, name: str,
            bearing: Any, min_timing_s: float) -> tuple[dict[str, float], np.ndarray, Any]:
    """
    Fit one model on one split's train rows, time and score it on its test rows.

    Returns (metrics and timings, test predictions, the fitted model): one task
    of run_protocol, in a worker process with -j N (BLAS limited there too).
    """
    limit = _blas_limit()
    with limit if limit is not None else contextlib.nullcontext():
        one, fit_s = fit_split(X, y, train_idx, (name,), bearing)
        model = one[name]
        if name == PINHOLE:
            model.rows = test_idx
        X_test = X[test_idx]
        pred, infer_ms, runs = time_inference(model, X_test, min_timing_s)
    metrics = compute_metrics(y[test_idx], pred, X_test[:, 0], float(np.median(X[train_idx, 0])))
    out = dict(metrics, fit_s=fit_s[name], infer_ms_per_sample=infer_ms, infer_runs=runs)
    if name == 'sugeno':
        out['rank'] = int(model.rank_)
    return out, pred, model


def run_protocol(X: np.ndarray, y: np.ndarray, seed: int = 0, splits: int = 5,
                 models: tuple[str, ...] = MODEL_NAMES,
                 min_timing_s: float = DEFAULT_MIN_TIMING_S,
                 progress: Callable[..., Any] | None = None, bearing: np.ndarray | None = None,
                 jobs: int | None = 1) -> tuple[dict[str, Any], dict[str, Any]]:
    """
    Run the protocol; return a JSON-ready result dict plus in-memory extras.

    X: (N, 3) c_x, area, aspect_ratio; y: (N,) yaw degrees (positive right).
    progress(event, **info) is called after each model ('model') and each
    split ('split'), for the terminal display.

    Returns (result, extras): result holds every split's numbers, seeds and
    the summary (mean/std over splits); extras holds the representative
    split's indices, predictions and fitted models (for the figures).
    jobs: worker processes for the (split, model) fits (parallel.run_tasks);
    every number but the timings is the same for any jobs. Timings taken
    while other fits run are slower: time with jobs=1.
    """
    X, y = _validated(X, y)
    n = len(X)
    if PINHOLE in models and (bearing is None or len(bearing) != n):
        raise InputError('--models pinhole needs the camera intrinsics of every sample '
                         '(CSV columns fx,fy,cx,cy or a calibrated CameraInfo)')
    if splits < 1:
        raise InputError(f'--splits must be at least 1, got {splits}')
    if n < MIN_SAMPLES:
        raise InputError(f'need at least {MIN_SAMPLES} labelled samples for a 70/30 split, '
                         f'got {n}')
    models = tuple(models)
    split_results, kept = [], []
    idx = [split_indices(n, s, TRAIN_FRAC) for s in split_seeds(seed, splits)]
    tasks = [(X, y, tr, te, name, bearing, min_timing_s) for tr, te in idx for name in models]
    done = iter_tasks(run_one, tasks, jobs)  # in order, as they finish
    for k, split_seed in enumerate(split_seeds(seed, splits)):
        train_idx, test_idx = idx[k]
        cx_median = float(np.median(X[train_idx, 0]))
        per_model, preds, fitted = {}, {}, {}
        for name in models:
            per_model[name], preds[name], fitted[name] = next(done)
            if progress:
                progress('model', split=k, model=name, metrics=per_model[name])
        split_results.append({
            'index': k, 'seed': split_seed, 'n_train': int(len(train_idx)),
            'n_test': int(len(test_idx)), 'cx_median_train': cx_median, 'models': per_model,
        })
        kept.append({'train_idx': train_idx, 'test_idx': test_idx, 'pred': preds,
                     'fitted': fitted})
        if progress:
            progress('split', split=k, result=split_results[-1])
    rep = representative_split(split_results, models)
    result = {
        'protocol': {
            'n_samples': n, 'splits': splits, 'seed': int(seed),
            'split_seeds': split_seeds(seed, splits), 'train_frac': TRAIN_FRAC,
            'n_train': n_train_for(n, TRAIN_FRAC), 'n_test': n - n_train_for(n, TRAIN_FRAC),
            'split_rule': 'split k: numpy.random.default_rng(seed + k).permutation(N); '
                          'first floor(0.7 N) train, rest test',
            'summary_std_ddof': SUMMARY_DDOF,
            'side_consistency_median': "train split's median of c_x, same for every model",
            'timing': 'fit: one perf_counter interval around fit(X_train, y_train); '
                      'inference: batch predict(X_test) repeated >= 3 times and >= '
                      f'{min_timing_s:g} s, median run / n_test',
            'min_timing_s': min_timing_s,
            'representative_split': rep,
        },
        'models': {name: {'label': model_label(name), 'structure': model_structure(name),
                          'hyperparameters': hyperparameters(name)} for name in models},
        'splits': split_results,
        'summary': summarize(split_results, models),
    }
    extras = dict(kept[rep], index=rep)
    return result, extras


def _validated(X, y):
    """Check inputs once for every model (the baselines would not say which row)."""
    try:
        X = validate_features(X)
    except InputError as exc:
        raise InputError(f'sample {exc.row}: {exc}') from None
    if y is None:
        raise InputError('the samples carry no yaw_deg labels')
    y = np.asarray(y, dtype=float).reshape(-1)
    if len(y) != len(X):
        raise InputError(f'{len(X)} feature rows but {len(y)} labels')
    bad = ~np.isfinite(y)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise InputError(f'sample {row}: yaw_deg is not finite (value {float(y[row])!r})')
    return X, y


def hyperparameters(name: str) -> str:
    return MODEL_KINDS[name].hyperparameters if name in MODEL_KINDS else _baseline_info(name)[2]


def representative_split(split_results: Sequence[dict[str, Any]],
                         models: tuple[str, ...]) -> int:
    """
    Return the split whose MAE of the reference model is the median one.

    Reference: Sugeno if run, else Mamdani, else the first model. With an
    even number of splits: the closer of the two middle ones, lower index on
    a tie. The paper shows 'a representative split' without saying which.
    """
    ref = 'sugeno' if 'sugeno' in models else ('mamdani' if 'mamdani' in models else models[0])
    maes = np.array([s['models'][ref]['mae'] for s in split_results])
    return int(np.argmin(np.abs(maes - np.median(maes))))


def summarize(split_results: Any,
              models: Any) -> dict[str, Any]:
    """{model: {key: {'mean', 'std'}}} over splits; std is None for a single split."""
    out = {}
    for name in models:
        entry = {}
        for key in METRIC_KEYS[:-1] + TIMING_KEYS:
            values = np.array([s['models'][name][key] for s in split_results], dtype=float)
            std = float(np.std(values, ddof=SUMMARY_DDOF)) if len(values) > SUMMARY_DDOF \
                else None
            entry[key] = {'mean': float(np.mean(values)), 'std': std}
        out[name] = entry
    return out
