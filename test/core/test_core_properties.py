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

"""Property tests of the core: finite outputs, bounded Mamdani, no leakage."""

from fuzzy_yaw_ros.core import box_features, MamdaniYaw, model_inputs, SugenoYaw
from fuzzy_yaw_ros.core.features import box_features_one
from fuzzy_yaw_ros.errors import InputError
from fuzzy_yaw_ros.eval.protocol import n_train_for, split_indices
import numpy as np
from optional import need
import pytest
from synthetic import synthetic_boxes

hypothesis = need('hypothesis')
given, settings, st = hypothesis.given, hypothesis.settings, hypothesis.strategies

_BOXES, _YAW = synthetic_boxes(1500, seed=21)
_X = model_inputs(box_features(_BOXES, 640, 480))
SUGENO = SugenoYaw().fit(_X, _YAW)
MAMDANI = MamdaniYaw().fit(_X, _YAW)


@st.composite
def valid_boxes(draw):
    w = draw(st.integers(16, 4096))
    h = draw(st.integers(16, 4096))
    x1 = draw(st.floats(0, w - 1, allow_nan=False))
    y1 = draw(st.floats(0, h - 1, allow_nan=False))
    # Boxes of at least a thousandth of a pixel: smaller ones are degenerate (below).
    x2 = draw(st.floats(x1, w, allow_nan=False).filter(lambda v: v - x1 >= 1e-3))
    y2 = draw(st.floats(y1, h, allow_nan=False).filter(lambda v: v - y1 >= 1e-3))
    return (x1, y1, x2, y2), (w, h)


@settings(max_examples=300, deadline=None)
@given(valid_boxes())
def test_every_valid_box_gives_a_finite_yaw_from_both_models(case):
    box, (w, h) = case
    f = box_features([box], w, h)
    assert np.isfinite(f).all()
    x = model_inputs(f)
    for model in (SUGENO, MAMDANI):
        batch = model.predict(x)[0]
        one = model.predict_one(*map(float, x[0]))
        assert np.isfinite(batch) and np.isfinite(one)
        assert abs(batch - one) <= 1e-9 * max(1.0, abs(batch))


def test_vanishing_boxes_are_rejected_not_infinite():
    with pytest.raises(InputError, match='features are not finite'):
        box_features([[0.0, 0.0, 2.2e-309, 1.0]], 16, 16)


@settings(max_examples=300, deadline=None)
@given(st.floats(-5, 5), st.floats(1e-9, 10), st.floats(1e-6, 1e3))
def test_mamdani_output_stays_inside_its_output_range(c_x, area, ar):
    yaw = MAMDANI.predict_one(c_x, area, ar)
    lo = max(MAMDANI.grid_[0], MAMDANI.sets_[0, 0])
    hi = min(MAMDANI.grid_[-1], MAMDANI.sets_[-1, 2])
    assert lo <= yaw <= hi


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-50, 50), st.integers(10, 400))
def test_fit_uses_training_rows_only(seed, shift, n):
    train, test = split_indices(n, seed)
    X, y = _X[:n].copy(), _YAW[:n].copy()
    ref_s = SugenoYaw().fit(X[train], y[train])
    ref_m = MamdaniYaw().fit(X[train], y[train])
    X[test] = X[test] * 1.7 + 0.3       # perturb every test row
    y[test] = y[test] + shift
    s = SugenoYaw().fit(X[train], y[train])
    m = MamdaniYaw().fit(X[train], y[train])
    assert np.array_equal(s.coef_, ref_s.coef_)
    assert np.array_equal(s.breakpoints_, ref_s.breakpoints_)
    assert np.array_equal(m.norm_, ref_m.norm_) and m.theta_min_ == ref_m.theta_min_


@given(st.integers(1, 100000), st.integers(0, 10**9))
@settings(max_examples=60, deadline=None)
def test_split_sizes_and_disjointness(n, seed):
    train, test = split_indices(n, seed)
    assert len(train) == (7 * n) // 10 == n_train_for(n)
    assert len(test) == n - (7 * n) // 10
    if n <= 2000:
        assert sorted(np.concatenate([train, test]).tolist()) == list(range(n))


def test_split_is_seeded_and_matches_the_documented_rule():
    train, test = split_indices(6169, 3)
    perm = np.random.default_rng(3).permutation(6169)
    assert len(train) == 4318 and np.array_equal(train, perm[:4318])
    assert np.array_equal(test, perm[4318:])


_ANY = st.floats(allow_nan=True, allow_infinity=True, width=64)
_PIX = st.one_of(st.floats(-50, 5000), _ANY)


@settings(max_examples=500, deadline=None)
@given(_PIX, _PIX, _PIX, _PIX, st.one_of(st.integers(-5, 5000).map(float), _ANY),
       st.one_of(st.integers(-5, 5000).map(float), _ANY))
def test_scalar_box_features_equal_the_vectorized_ones(x1, y1, x2, y2, w, h):
    try:
        expected = tuple(box_features([[x1, y1, x2, y2]], w, h)[0])
    except InputError as err:
        with pytest.raises(InputError) as info:
            box_features_one(x1, y1, x2, y2, w, h)
        assert info.value.reason == err.reason and str(info.value) == str(err)
        return
    assert box_features_one(x1, y1, x2, y2, w, h) == expected
