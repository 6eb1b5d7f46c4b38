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
Differential tests against the libraries users would pick instead.

Mamdani vs scikit-fuzzy (skfuzzy.control) built with the same sets, rules and
operators on the same grid (test/peers.py). They evaluate the same
aggregated output at the 1201 grid points and differ only in the centroid:
ours is the plain sum (docs/conventions.md), skfuzzy's the exact integral of
the piecewise-linear function through the grid points plus the points where
each set crosses its cut level. Tolerance, derived in
test/peers.py:centroid_rule_bound: our plain sum is exactly the centroid of
the interpolant through the grid points (trapezoid errors telescope when the
grid ends are 0), so the whole difference is I((theta - C) beta) / I(G) with
beta the deviation skfuzzy's inserted points make inside their cells, bounded
per sample from our grid, sets and cut levels only (G is Lipschitz in those
cells), plus 2.1e-9-level input-side and 1e-9 deg rounding terms. Observed
differences use about half of that bound (its Lipschitz step is a factor 2).

Sugeno vs simpful (first-order TS, same breakpoints and coefficients): simpful
normalizes by sum(w) with no eps, so the outputs differ by |y| eps / sum(w)
plus rounding (test/peers.py:simpful_tolerance).
"""

from fuzzy_yaw_ros.core import MamdaniYaw, SugenoYaw
import numpy as np
from optional import need
import peers
from peers import (centroid_rule_bound, simpful_predict_one, simpful_sugeno, simpful_tolerance,
                   skfuzzy_mamdani, skfuzzy_predict)
import pytest
from synthetic import synthetic_samples

pytestmark = pytest.mark.filterwarnings(
    'ignore:Passing more than 2 positional arguments:DeprecationWarning')  # inside skfuzzy

N_TRAIN = 2000
N_TEST = 400


@pytest.fixture(scope='module')
def data():
    X, y = synthetic_samples(N_TRAIN, seed=11)
    Xt, _ = synthetic_samples(N_TEST, seed=12)
    # Plus the corners of the training box (normalized 0 and 1), its centre,
    # and a point outside it (clipped by the normalization).
    box = np.quantile(X, [0.05, 0.95], axis=0)
    corners = np.array([[box[i, 0], box[j, 1], box[k, 2]]
                        for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    Xt = np.vstack([Xt, corners, box.mean(axis=0), [0.0001, 1e-5, 5.0]])
    return X, y, Xt


@pytest.fixture(scope='module')
def mamdani(data):
    X, y, _ = data
    return MamdaniYaw().fit(X, y)


def test_literal_aggregated_centroid_equals_predict(mamdani, data):
    """The fast regrouped centroid is the literal grid sum of the paper."""
    _, _, Xt = data
    literal = []
    for x in Xt:
        grid, mu = mamdani.aggregated_output(x)
        assert np.array_equal(grid, mamdani.grid_)
        assert mu.min() >= 0.0 and mu.max() <= 1.0
        literal.append((grid * mu).sum() / mu.sum())
    np.testing.assert_allclose(mamdani.predict(Xt), literal, rtol=0, atol=1e-9)
    one = [mamdani.predict_one(*map(float, x)) for x in Xt]
    np.testing.assert_allclose(one, literal, rtol=0, atol=1e-9)


def test_plain_sum_is_the_exact_centroid_of_the_grid_interpolant(mamdani, data):
    """Step 1 of the tolerance argument, checked with skfuzzy's own integral."""
    skfuzzy = need('skfuzzy')
    _, _, Xt = data
    for x in Xt[:60]:
        grid, mu = mamdani.aggregated_output(x)
        assert mu[0] == 0.0 and mu[-1] == 0.0
        exact = skfuzzy.defuzz(grid, mu, 'centroid')
        assert abs(exact - (grid * mu).sum() / mu.sum()) <= 1e-9


def test_mamdani_matches_scikit_fuzzy_within_the_centroid_rule_bound(mamdani, data):
    need('skfuzzy')
    _, _, Xt = data
    theirs = skfuzzy_predict(skfuzzy_mamdani(mamdani), mamdani.normalize(Xt))
    ours = mamdani.predict(Xt)
    bounds = np.array([centroid_rule_bound(mamdani, x) for x in Xt])
    diff = np.abs(theirs - ours)
    worst = int(np.argmax(diff / bounds))
    assert np.all(diff <= bounds), (
        f'sample {worst}: |skfuzzy - ours| = {diff[worst]:.3g} deg > bound {bounds[worst]:.3g}')
    assert diff.max() > 1e-6  # the centroid rules really differ: the bound is what's tested
    # The bound is a few hundredths of a degree on this data (a wrong set or
    # rule moves outputs by degrees): the test has teeth.
    assert bounds.max() < 0.1


def test_a_wrong_consequent_is_caught(mamdani, data, monkeypatch):
    """Negative control: skfuzzy with rule 1's consequent changed leaves the bound."""
    need('skfuzzy')
    _, _, Xt = data
    swapped = list(peers.MAMDANI_CONSEQUENTS)
    assert swapped[0] == 'Left'  # rule 1 (Left, Far, Wide) in the appendix
    swapped[0] = 'SharpLeft'
    monkeypatch.setattr(peers, 'MAMDANI_CONSEQUENTS', tuple(swapped))
    theirs = skfuzzy_predict(skfuzzy_mamdani(mamdani), mamdani.normalize(Xt))
    bounds = np.array([centroid_rule_bound(mamdani, x) for x in Xt])
    assert np.any(np.abs(theirs - mamdani.predict(Xt)) > bounds)


def test_sugeno_matches_simpful(data):
    need('simpful')
    X, y, Xt = data
    model = SugenoYaw().fit(X, y)
    fs = simpful_sugeno(model)
    Xs = Xt[::4]  # simpful takes ~3 ms a sample
    Xs = np.vstack([Xs, Xt[-10:]])  # keep the box corners and the outside point
    ours = model.predict(Xs)
    theirs = np.array([simpful_predict_one(fs, x) for x in Xs])
    tol = np.array([simpful_tolerance(model, x, o) for x, o in zip(Xs, ours)])
    diff = np.abs(ours - theirs)
    assert np.all(diff <= tol), (Xs[np.argmax(diff / tol)], diff.max(), tol.max())
    # The missing eps shows: the comparison resolves differences of 1e-8 deg.
    assert tol.max() < 1e-6
