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

"""The discrimination statistics: the exact signed-rank null, Hodges-Lehmann, the ratio."""

import itertools
import math

from fuzzy_yaw_ros.eval import flight_stats
import numpy as np
import pytest

# noisy:2 / oracle per seed, seeds 0-9 (20 s, gain 8): one lost flight in ten
HEAVY_TAIL = [1.18, 1.50, 1.91, 1.24, 1.12, 1.26, 1.33, 18.13, 1.07, 1.15]


def _enumerated_null(n):
    """Return the count of each signed-rank sum over all 2^n sign patterns of ranks 1..n."""
    counts = np.zeros(n * (n + 1) // 2 + 1, dtype=np.int64)
    for signs in itertools.product((0, 1), repeat=n):
        counts[sum(r for r, s in zip(range(1, n + 1), signs) if s)] += 1
    return counts


@pytest.mark.parametrize('n', range(1, 15))
def test_signed_rank_null_and_critical_value_are_the_enumerated_ones(n):
    counts = _enumerated_null(n)
    cdf = np.cumsum(counts) / 2 ** n
    assert np.array_equal(flight_stats.signed_rank_cdf(n), cdf)        # exact, to the bit
    below = [c for c in range(len(cdf)) if cdf[c] <= 0.025]
    assert flight_stats.signed_rank_critical(n) == (max(below) if below else None)


def test_signed_rank_critical_values_match_the_published_table():
    # two-sided 5 %: the table of Wilcoxon's signed-rank test, n = 6..30
    table = [0, 2, 3, 5, 8, 10, 13, 17, 21, 25, 29, 34, 40, 46, 52, 58, 65, 73, 81, 89, 98,
             107, 116, 126, 137]
    assert [flight_stats.signed_rank_critical(n) for n in range(6, 31)] == table
    assert [flight_stats.signed_rank_critical(n) for n in range(1, 6)] == [None] * 5


def _signed_rank(values, theta):
    d = np.asarray(values, dtype=float) - theta
    ranks = np.argsort(np.argsort(np.abs(d))) + 1
    return int(ranks[d > 0].sum())


def test_hodges_lehmann_known_answer_and_the_test_it_inverts():
    hl = flight_stats.hodges_lehmann_ci95(np.arange(1.0, 11.0))
    # Walsh averages of 1..10: the 9th smallest is 3 (sums 2,3,4,4,5,5,6,6,6), the 9th largest 8
    assert hl == {'estimate': 5.5, 'ci95': [3.0, 8.0], 'n': 10}
    assert flight_stats.hodges_lehmann_ci95(np.arange(1.0, 7.0))['ci95'] == [1.0, 6.0]
    assert flight_stats.hodges_lehmann_ci95(np.arange(1.0, 6.0))['ci95'] is None
    v = np.random.default_rng(5).normal(0.3, 1.0, 12)
    lo, hi = flight_stats.hodges_lehmann_ci95(v)['ci95']
    c, top = flight_stats.signed_rank_critical(12), 12 * 13 // 2
    for theta in np.linspace(lo - 1, hi + 1, 401):
        if min(abs(theta - lo), abs(theta - hi)) < 1e-9:
            continue
        t = _signed_rank(v, theta)
        kept = c < t < top - c                   # the exact test does not reject theta
        assert kept == (lo < theta < hi), theta


def test_ratio_on_a_heavy_tail_stays_positive_where_the_t_interval_does_not():
    r = flight_stats.ratio_stats(HEAVY_TAIL, [1.0] * 10)
    assert r['ratio'] == pytest.approx(np.mean(HEAVY_TAIL))
    assert r['ratio_ci95'][0] < 0 < 1 < r['ratio_ci95'][1]        # the t interval: below 0
    lo, hi = r['ratio_hl_ci95']
    assert 1 < lo < r['ratio_hl'] < hi                            # excludes 1, stays a ratio
    assert r['ratio_hl'] == pytest.approx(1.2945, abs=1e-4)
    # the loss alone, however large, moves the estimate little: 18x or 1000x
    far = flight_stats.ratio_stats(HEAVY_TAIL[:7] + [1000.0] + HEAVY_TAIL[8:], [1.0] * 10)
    assert far['ratio_hl'] == pytest.approx(r['ratio_hl']) and far['ratio'] > 100
    # a / b and b / a are reciprocal
    back = flight_stats.ratio_stats([1.0] * 10, HEAVY_TAIL)
    assert back['ratio_hl'] == pytest.approx(1 / r['ratio_hl'])
    assert back['ratio_hl_ci95'] == pytest.approx([1 / hi, 1 / lo])


def test_ratio_leaves_out_seeds_without_a_positive_finite_ratio():
    r = flight_stats.ratio_stats([2.0, 1.0, 0.0, 3.0], [1.0, 0.0, 1.0, 1.0])
    assert r['ratio'] == pytest.approx(np.mean([2.0, 0.0, 3.0]))  # the mean as before: 0 kept
    assert r['ratio_hl'] == pytest.approx(math.sqrt(6.0))         # log: 2 and 3 only
    assert r['ratio_hl_ci95'] is None
    empty = flight_stats.ratio_stats([], [])
    assert empty['ratio'] is None and empty['ratio_hl'] is None
