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
Inference and fit speed of our two models, a numpy linear floor and their peers.

The peers are the libraries users would pick instead (scikit-fuzzy for Mamdani,
simpful for Sugeno), side by side in one run on this machine, with same-output
checks.

    .venv/bin/python bench/inference.py [--quick]

Timing: time.perf_counter, one warm-up call, then the best of several
repeats (batch, one-at-a-time) or the median (fit). The two headline ratios
compare per-sample times of each side's fastest mode: the peer's fastest
documented mode (skfuzzy: array inputs; simpful: it has only one-at-a-time)
over our batch predict. One-at-a-time ratios (peer one-at-a-time over our
predict_one, the live node's case) are printed and reported as extra keys.

The last line of stdout is one JSON object (per-sample microseconds,
fit in milliseconds, ratios = peer time / our time).
"""

import argparse
import json
import os
from pathlib import Path
import platform
import statistics
import sys
import time
import warnings

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))   # peers, synthetic

from fuzzy_yaw_ros.core import MamdaniYaw, SugenoYaw  # noqa: E402
import numpy as np  # noqa: E402
from peers import (centroid_rule_bound, simpful_predict_one, simpful_sugeno,  # noqa: E402
                   simpful_tolerance, skfuzzy_mamdani, skfuzzy_predict, skfuzzy_predict_one)
from synthetic import synthetic_samples  # noqa: E402

N_FIT = 4318          # the paper's sample count
N_BATCH = 10 ** 6
N_ONE = 20_000
N_SKFUZZY_ARRAY = 2000
N_SKFUZZY_ONE = 100
N_SIMPFUL = 1500


def best_of(fn, repeats):
    """Best wall time of `repeats` calls (after one warm-up call), seconds."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), times


def per_call_loop(fn, rows, repeats):
    """Best per-call seconds of fn(*row) over all rows, repeated."""
    def run():
        for r in rows:
            fn(*r)
    best, _ = best_of(run, repeats)
    return best / len(rows)


def environment():
    try:
        from threadpoolctl import threadpool_info
        blas = [f"{i.get('internal_api')} {i.get('version')} {i.get('architecture')} "
                f"threads={i.get('num_threads')}" for i in threadpool_info()]
    except ImportError:
        blas = ['threadpoolctl not installed']
    return {
        'python': platform.python_version(), 'numpy': np.__version__,
        'cpu_count': os.cpu_count(), 'blas': '; '.join(blas),
        'OPENBLAS_CORETYPE': os.environ.get('OPENBLAS_CORETYPE', '(unset)'),
        'OPENBLAS_L2_SIZE': os.environ.get('OPENBLAS_L2_SIZE', '(unset)'),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='fewer samples (smoke run, ~10 s)')
    ap.add_argument('--seed', type=int, default=0)
    args = ap.parse_args(argv)
    warnings.filterwarnings('ignore', category=DeprecationWarning)  # skfuzzy's np.maximum use
    from importlib.metadata import version

    from threadpoolctl import threadpool_limits
    scale = 10 if args.quick else 1
    n_batch, n_one = N_BATCH // scale, N_ONE // scale
    n_sk_arr, n_sk_one, n_sp = (N_SKFUZZY_ARRAY // scale, max(N_SKFUZZY_ONE // scale, 10),
                                N_SIMPFUL // scale)
    repeats = 3 if args.quick else 5

    env = environment()
    print('environment: ' + ', '.join(f'{k}={v}' for k, v in env.items()))
    print(f'peers: scikit-fuzzy {version("scikit-fuzzy")}, simpful {version("simpful")}')

    X_fit, y_fit = synthetic_samples(N_FIT, seed=args.seed)
    X, _ = synthetic_samples(n_batch, seed=args.seed + 1)
    sugeno = SugenoYaw().fit(X_fit, y_fit)
    mamdani = MamdaniYaw().fit(X_fit, y_fit)
    rows = [tuple(map(float, r)) for r in X[:n_one]]
    rows_mamdani = rows[:max(n_one // 4, 1000)]

    res = {}
    # -- ours, batch -------------------------------------------------------
    t, _ = best_of(lambda: sugeno.predict(X), repeats)
    res['sugeno_batch_us'] = t / n_batch * 1e6
    with threadpool_limits(1):  # BLAS threads fight the other load on a shared box
        t, _ = best_of(lambda: sugeno.predict(X), repeats)
    res['sugeno_batch_1thread_us'] = t / n_batch * 1e6
    t, _ = best_of(lambda: mamdani.predict(X), repeats)
    res['mamdani_batch_us'] = t / n_batch * 1e6
    # The floor: a linear model [c_x, a, r, 1] @ w on a prebuilt (N, 4) design.
    Xe = np.hstack([X, np.ones((n_batch, 1))])
    w_lin = np.linalg.lstsq(np.hstack([X_fit, np.ones((N_FIT, 1))]), y_fit, rcond=None)[0]
    t, _ = best_of(lambda: Xe @ w_lin, repeats)
    res['linear_batch_us'] = t / n_batch * 1e6
    # -- ours, one at a time -----------------------------------------------
    res['sugeno_one_us'] = per_call_loop(sugeno.predict_one, rows, 3) * 1e6
    res['mamdani_one_us'] = per_call_loop(mamdani.predict_one, rows_mamdani, 3) * 1e6
    # -- fit ----------------------------------------------------------------

    def fit_times(runs=9):
        SugenoYaw().fit(X_fit, y_fit)  # warm-up
        times = []
        for _ in range(runs):
            t0 = time.perf_counter()
            SugenoYaw().fit(X_fit, y_fit)
            times.append(time.perf_counter() - t0)
        return times

    times = fit_times()
    res['sugeno_fit_ms'] = statistics.median(times) * 1e3
    res['sugeno_fit_min_ms'] = min(times) * 1e3
    with threadpool_limits(1):
        res['sugeno_fit_1thread_ms'] = statistics.median(fit_times()) * 1e3

    # -- scikit-fuzzy (Mamdani) ---------------------------------------------
    X_sk = X[:n_sk_arr]
    Xn_sk = mamdani.normalize(X_sk)
    # Warm up on a simulation of its own: skfuzzy warns when an array shape changes.
    skfuzzy_predict(skfuzzy_mamdani(mamdani), Xn_sk[:20])
    sim = skfuzzy_mamdani(mamdani)
    t0 = time.perf_counter()
    sk_out = skfuzzy_predict(sim, Xn_sk)
    res['skfuzzy_array_us'] = (time.perf_counter() - t0) / n_sk_arr * 1e6
    sim_one = skfuzzy_mamdani(mamdani)
    skfuzzy_predict_one(sim_one, Xn_sk[0])
    t0 = time.perf_counter()
    sk_one = [skfuzzy_predict_one(sim_one, xn) for xn in Xn_sk[:n_sk_one]]
    res['skfuzzy_one_us'] = (time.perf_counter() - t0) / n_sk_one * 1e6
    ours_m = mamdani.predict(X_sk)
    bounds = np.array([centroid_rule_bound(mamdani, x) for x in X_sk])
    diff_m = np.abs(sk_out - ours_m)
    res['skfuzzy_max_abs_diff_deg'] = float(diff_m.max())
    res['skfuzzy_max_bound_deg'] = float(bounds.max())
    res['skfuzzy_within_bound'] = bool(np.all(diff_m <= bounds))
    res['skfuzzy_one_vs_array_max_diff_deg'] = float(
        np.abs(np.array(sk_one) - sk_out[:n_sk_one]).max())

    # -- simpful (Sugeno) -----------------------------------------------------
    fs = simpful_sugeno(sugeno)
    X_sp = X[:n_sp]
    simpful_predict_one(fs, X_sp[0])
    t0 = time.perf_counter()
    sp_out = np.array([simpful_predict_one(fs, x) for x in X_sp])
    res['simpful_us'] = (time.perf_counter() - t0) / n_sp * 1e6
    ours_s = sugeno.predict(X_sp)
    tol_s = np.array([simpful_tolerance(sugeno, x, o) for x, o in zip(X_sp, ours_s)])
    diff_s = np.abs(sp_out - ours_s)
    res['simpful_max_abs_diff_deg'] = float(diff_s.max())
    res['simpful_max_tol_deg'] = float(tol_s.max())
    res['simpful_within_tol'] = bool(np.all(diff_s <= tol_s))

    # -- ratios: peer's fastest per-sample time over ours ----------------------
    res['skfuzzy_over_mamdani'] = res['skfuzzy_array_us'] / res['mamdani_batch_us']
    res['simpful_over_sugeno'] = res['simpful_us'] / res['sugeno_batch_us']
    res['skfuzzy_one_over_mamdani_one'] = res['skfuzzy_one_us'] / res['mamdani_one_us']
    res['simpful_over_sugeno_one'] = res['simpful_us'] / res['sugeno_one_us']
    res['n_batch'] = n_batch
    res['n_skfuzzy_array'] = n_sk_arr
    res['n_simpful'] = n_sp

    targets = {
        'sugeno_batch_us': ('<=', 0.1), 'mamdani_batch_us': ('<=', 5.0),
        'sugeno_one_us': ('<=', 20.0), 'mamdani_one_us': ('<=', 60.0),
        'sugeno_fit_ms': ('<=', 20.0), 'skfuzzy_over_mamdani': ('>=', 1000.0),
        'simpful_over_sugeno': ('>=', 10000.0),
    }
    lines = [
        ('Sugeno batch (ours)', 'sugeno_batch_us', f'us/sample, {n_batch:,} samples'),
        ('  same, 1 BLAS thread', 'sugeno_batch_1thread_us', 'us/sample'),
        ('Mamdani batch (ours)', 'mamdani_batch_us', f'us/sample, {n_batch:,} samples'),
        ('linear [c_x,a,r,1]@w', 'linear_batch_us', f'us/sample, {n_batch:,} samples (floor)'),
        ('Sugeno predict_one', 'sugeno_one_us', f'us/call, {len(rows):,} calls'),
        ('Mamdani predict_one', 'mamdani_one_us', f'us/call, {len(rows_mamdani):,} calls'),
        ('Sugeno fit (4,318)', 'sugeno_fit_ms', 'ms, median of 9'),
        ('  same, best of 9', 'sugeno_fit_min_ms', 'ms'),
        ('  same, 1 BLAS thread', 'sugeno_fit_1thread_ms', 'ms, median of 9'),
        ('skfuzzy array mode', 'skfuzzy_array_us', f'us/sample, {n_sk_arr:,} samples'),
        ('skfuzzy one at a time', 'skfuzzy_one_us', f'us/sample, {n_sk_one:,} samples'),
        ('simpful one at a time', 'simpful_us', f'us/sample, {n_sp:,} samples'),
        ('skfuzzy / Mamdani', 'skfuzzy_over_mamdani', 'x (array mode vs our batch)'),
        ('simpful / Sugeno', 'simpful_over_sugeno', 'x (its only mode vs our batch)'),
        ('skfuzzy / Mamdani, 1-by-1', 'skfuzzy_one_over_mamdani_one', 'x (vs predict_one)'),
        ('simpful / Sugeno, 1-by-1', 'simpful_over_sugeno_one', 'x (vs predict_one)'),
    ]
    print()
    print(f'{"measurement":28s} {"value":>12s}  {"target":>10s}  unit')
    for name, key, unit in lines:
        target = ''
        if key in targets:
            op, v = targets[key]
            ok = res[key] <= v if op == '<=' else res[key] >= v
            target = f'{op}{v:g} {"ok" if ok else "MISS"}'
        print(f'{name:28s} {res[key]:12.4g}  {target:>10s}  {unit}')
    print(f'same outputs: skfuzzy vs ours max |diff| {res["skfuzzy_max_abs_diff_deg"]:.3g} deg, '
          f'per-sample centroid-rule bound (max {res["skfuzzy_max_bound_deg"]:.3g} deg) '
          f'{"held" if res["skfuzzy_within_bound"] else "VIOLATED"}; skfuzzy one-by-one vs '
          f'array {res["skfuzzy_one_vs_array_max_diff_deg"]:.3g} deg')
    print(f'same outputs: simpful vs ours max |diff| {res["simpful_max_abs_diff_deg"]:.3g} deg, '
          f'tolerance |y| eps / sum(w) + rounding (max {res["simpful_max_tol_deg"]:.3g} deg) '
          f'{"held" if res["simpful_within_tol"] else "VIOLATED"}')
    res['OPENBLAS_CORETYPE'] = env['OPENBLAS_CORETYPE']
    print(json.dumps({k: (float(f'{v:.6g}') if isinstance(v, float) else v)
                      for k, v in res.items()}))


if __name__ == '__main__':
    main()
