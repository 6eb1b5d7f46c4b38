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

"""bench/interval_sampling.py: effective rows, exactly calibrated pairs, systematic or sampling."""

from bench_scripts import load_bench
import numpy as np
import pytest


def test_effective_rows_of_independent_and_of_blocky_series():
    bench = load_bench('interval_sampling')
    rng = np.random.default_rng(3)
    iid = rng.random(6000) < 0.9
    assert bench.effective_rows(iid, block=150) == pytest.approx(6000, rel=0.25)
    # each draw held for 100 rows: about 60 independent values
    blocky = np.repeat(rng.random(60) < 0.9, 100)
    assert 20 < bench.effective_rows(blocky, block=150) < 150


def test_expected_in_band_grows_with_the_effective_rows():
    bench = load_bench('interval_sampling')
    few, all_few = bench.expected_in_band([100] * 5)
    many, all_many = bench.expected_in_band([100_000] * 5)
    assert many == pytest.approx(20.0, abs=1e-6) and all_many == pytest.approx(1.0, abs=1e-6)
    # n_eff 100 on both sides: sd 0.042, the band +-0.03 holds about half the pairs
    assert 8 < few < 12 and all_few < 1e-4


def test_split_systematic_finds_a_shifted_pair_and_not_noise():
    bench = load_bench('interval_sampling')
    rng = np.random.default_rng(0)
    noise = 0.9 + rng.normal(0, 0.02, (400, 3, 3))
    rms, systematic, sampling, _ = bench.split_systematic(noise)
    assert systematic < 0.003 and sampling == pytest.approx(0.02, rel=0.1)
    shifted = noise.copy()
    shifted[:, 0, 1] += 0.05          # one pair 0.05 low in every recording
    _, systematic, _, means = bench.split_systematic(shifted)
    assert means[0, 1] == pytest.approx(0.05, abs=0.005)
    assert systematic == pytest.approx(0.05 / np.sqrt(6), rel=0.1)
    assert np.isnan(means[1, 1])
