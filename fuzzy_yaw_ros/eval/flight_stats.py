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
The flight benchmark's operating point and statistics (results.json's sweep keys).

Operating point: the gain of lowest pooled bearing_rms_all_deg (ties: the lower); paired per-seed
comparisons: Student-t 95 % intervals, and Hodges-Lehmann with signed rank (docs/flight.md).
"""

import math
from typing import Any, Sequence

import numpy as np

from .flight import flight_metrics

SWEEP_METRIC = 'bearing_rms_all_deg'
# Two-sided 95 % Student-t quantiles by degrees of freedom (1..30); beyond, a Cornish-Fisher
# expansion about the normal's 1.96 (within 1e-4).
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
         2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
         2.060, 2.056, 2.052, 2.048, 2.045, 2.042)


def t975(dof: int) -> float:
    """Return the 97.5 % quantile of Student's t with `dof` degrees of freedom."""
    if dof <= len(_T975):
        return _T975[dof - 1]
    z = 1.959964
    return z + (z ** 3 + z) / (4 * dof) + (5 * z ** 5 + 16 * z ** 3 + 3 * z) / (96 * dof ** 2)


def mean_ci95(values: np.ndarray) -> dict[str, Any]:
    """Return {'mean', 'ci95': [low, high], 'n'} of per-seed values (CI None for one seed)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    n = len(v)
    if n == 0:
        return {'mean': None, 'ci95': None, 'n': 0}
    mean = float(v.mean())
    if n < 2:
        return {'mean': mean, 'ci95': None, 'n': n}
    half = t975(n - 1) * float(v.std(ddof=1)) / math.sqrt(n)
    return {'mean': mean, 'ci95': [mean - half, mean + half], 'n': n}


def signed_rank_cdf(n: int) -> np.ndarray:
    """
    Return P(T <= t), t = 0 .. n(n+1)/2, of the Wilcoxon signed-rank statistic of n values.

    Under the null each rank 1..n carries its sign with probability 1/2 independently: the
    distribution of the sum of the positive ranks, built one rank at a time (no ties; every
    probability a multiple of 2^-n, so exact in floating point up to n = 50, rounded beyond).
    """
    top = n * (n + 1) // 2
    p = np.zeros(top + 1)
    p[0] = 1.0
    for rank in range(1, n + 1):
        q = p.copy()
        q[rank:] += p[:top + 1 - rank]
        p = q * 0.5
    return np.cumsum(p)


def signed_rank_critical(n: int, alpha: float = 0.05) -> int | None:
    """Return the largest c with P(T <= c) <= alpha / 2 (None: no such c, n too small)."""
    cdf = signed_rank_cdf(n)
    c = int(np.searchsorted(cdf, alpha / 2, side='right')) - 1
    return c if c >= 0 else None


def hodges_lehmann_ci95(values: np.ndarray) -> dict[str, Any]:
    """
    Return {'estimate', 'ci95', 'n'}: the Hodges-Lehmann estimate of the values' centre.

    The estimate is the median of the n(n+1)/2 Walsh averages (x_i + x_j) / 2, i <= j; the
    interval is their (c+1)-th smallest and (c+1)-th largest, c the signed-rank critical
    value: the values the exact two-sided 5 % Wilcoxon test would not reject (coverage >= 95 %
    for values symmetric about their centre; CI None below 6 values).
    """
    v = np.asarray(values, dtype=float)
    v = np.sort(v[np.isfinite(v)])
    n = len(v)
    if n == 0:
        return {'estimate': None, 'ci95': None, 'n': 0}
    i, j = np.triu_indices(n)
    walsh = np.sort((v[i] + v[j]) / 2)
    c = signed_rank_critical(n)
    ci = None if c is None else [float(walsh[c]), float(walsh[len(walsh) - 1 - c])]
    return {'estimate': float(np.median(walsh)), 'ci95': ci, 'n': n}


def ratio_stats(a: Sequence[float] | np.ndarray,
                b: Sequence[float] | np.ndarray) -> dict[str, Any]:
    """
    Return the per-seed ratio a / b of two paired lists, summarised two ways.

    'ratio', 'ratio_ci95': the mean of the per-seed ratios and its Student-t interval (one
    lost flight in ten moves both by its own size); 'ratio_hl', 'ratio_hl_ci95': exp of the
    Hodges-Lehmann estimate of the log ratio and of its exact signed-rank interval (a ratio,
    never below 0; the estimate's breakdown point is 29 %: one lost flight in ten does not
    carry it away). A seed whose ratio is not finite
    is left out of both, one whose ratio is not positive out of the log's.
    """
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        r = x / y
    t = mean_ci95(r)
    hl = hodges_lehmann_ci95(np.log(r[np.isfinite(r) & (r > 0)]))
    ci = hl['ci95']
    return {'ratio': t['mean'], 'ratio_ci95': t['ci95'],
            'ratio_hl': None if hl['estimate'] is None else math.exp(hl['estimate']),
            'ratio_hl_ci95': None if ci is None else [math.exp(ci[0]), math.exp(ci[1])],
            'n': t['n']}


def best_gains(flights: dict[tuple[str, float], list[Any]], names: Sequence[str],
               gains: tuple[float]) -> dict[str, float]:
    """Return {name: the sweep gain with the lowest pooled SWEEP_METRIC}."""
    out = {}
    for name in names:
        scores = [(flight_metrics(flights[(name, g)])[SWEEP_METRIC], g) for g in gains]
        scores = [(s, g) for s, g in scores if s is not None]
        out[name] = min(scores)[1] if scores else gains[0]
    return out


def per_seed(flights: Sequence[Any], metric: str = SWEEP_METRIC) -> list[float]:
    """Return the metric of every seed's flight, in seed order."""
    return [flight_metrics(f)[metric] for f in flights]


def paired(a: Sequence[Any], b: Sequence[Any]) -> dict[str, Any]:
    """Return the paired comparison of flights a and b (same seeds): differences and ratios."""
    ma, mb = np.array(per_seed(a), dtype=float), np.array(per_seed(b), dtype=float)
    out = mean_ci95(ma - mb)
    ratio = ratio_stats(ma, mb)
    for key in ('ratio', 'ratio_ci95', 'ratio_hl', 'ratio_hl_ci95'):
        out[key] = ratio[key]
    pooled_a, pooled_b = flight_metrics(a)[SWEEP_METRIC], flight_metrics(b)[SWEEP_METRIC]
    out['pooled_ratio'] = pooled_a / pooled_b if pooled_a is not None and pooled_b else None
    return out


def sweep_results(flights: dict[tuple[str, float], list[Any]], names: Sequence[str],
                  gains: tuple[float], fixed_gain: float,
                  seeds: Sequence[int]) -> tuple[dict[str, Any], dict[str, list[Any]]]:
    """
    Return results.json's sweep keys.

    controllers (metrics at each one's best gain, `best_gain` inside), fixed_gain (the same
    at `fixed_gain`), gain_sweep (per-gain SWEEP_METRIC), paired_vs_oracle (each controller
    at its best gain against the oracle at its own) and paired (every ordered pair, the
    ratio of SWEEP_METRIC with its CI: what the discrimination targets read).
    """
    best = best_gains(flights, names, gains)
    at_best = {n: flights[(n, best[n])] for n in names}
    result = {
        'controllers': {n: dict(flight_metrics(at_best[n]), best_gain=best[n]) for n in names},
        'fixed_gain': {n: dict(flight_metrics(flights[(n, fixed_gain)]), gain=fixed_gain)
                       for n in names},
        'gain_sweep': {n: {f'{g:g}': flight_metrics(flights[(n, g)])[SWEEP_METRIC]
                           for g in gains} for n in names},
        'per_seed': {n: [dict(flight_metrics(f), seed=s) for f, s in zip(at_best[n], seeds)]
                     for n in names},
    }
    if 'oracle' in names:
        result['paired_vs_oracle'] = {n: paired(at_best[n], at_best['oracle'])
                                      for n in names if n != 'oracle'}
    steered = [n for n in names if n != 'none']
    result['paired'] = {a: {b: paired(at_best[a], at_best[b]) for b in steered if b != a}
                        for a in steered}
    return result, at_best
