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

"""Hand-computed cases for every equation of the paper's section 3."""

import math

from fuzzy_yaw_ros.core import (box_features, compute_metrics, MamdaniYaw, model_inputs, SugenoYaw,
                                validate_features)
from fuzzy_yaw_ros.core.mamdani import output_grid, output_sets
from fuzzy_yaw_ros.core.membership import (EPS, left_shoulder, right_shoulder, three_terms,
                                           three_terms_one, triangle)
from fuzzy_yaw_ros.core.rules import antecedent_names, MAMDANI_CONSEQUENTS, RULES
from fuzzy_yaw_ros.errors import InputError
import numpy as np
import pytest


# -- features (section 3.3) ---------------------------------------------------
def test_features_of_one_box_by_hand():
    f = box_features([[100, 50, 300, 250]], 640, 480)[0]
    assert f[0] == 200 / 640          # c_x = ((x1+x2)/2)/W
    assert f[1] == 150 / 480          # c_y = ((y1+y2)/2)/H
    assert f[2] == 200 * 200 / (640 * 480)
    assert f[3] == 1.0                # h / w
    g = box_features([[10, 0, 30, 60]], 100, 100)[0]
    assert g[3] == 3.0 and g[2] == 20 * 60 / 1e4 and g[0] == 0.2


def test_features_vectorized_equals_row_by_row():
    rng = np.random.default_rng(3)
    x1 = rng.uniform(0, 500, 50)
    y1 = rng.uniform(0, 400, 50)
    boxes = np.c_[x1, y1, x1 + rng.uniform(1, 100, 50), y1 + rng.uniform(1, 60, 50)]
    batch = box_features(boxes, 640, 480)
    for i, b in enumerate(boxes):
        assert np.array_equal(batch[i], box_features(b, 640, 480)[0])


@pytest.mark.parametrize('box,size,needle,row,reason', [
    ([[1, 2, 3, np.nan]], (640, 480), 'not finite', 0, 'non_finite'),
    ([[10, 10, 20, 20], [5, 2, 5, 4]], (640, 480), 'x2 <= x1', 1, 'degenerate'),
    ([[10, 10, 20, 10]], (640, 480), 'y2 <= y1', 0, 'degenerate'),
    ([[10, 10, 700, 20]], (640, 480), 'outside the image', 0, 'outside_image'),
    ([[-20, 10, 30, 20]], (640, 480), 'outside the image', 0, 'outside_image'),
    ([[10, 10, 20, 20]], (0, 480), 'image size must be positive', 0, 'bad_image_size'),
    ([[10, 10, 20, 20]], (640, np.inf), 'image size is not finite', 0, 'bad_image_size'),
])
def test_feature_validation_names_the_problem(box, size, needle, row, reason):
    with pytest.raises(InputError, match=needle) as info:
        box_features(box, *size)
    assert info.value.row == row and info.value.reason == reason


def test_model_inputs_are_c_x_area_aspect_ratio_of_one_row_or_many():
    f = box_features([[100, 50, 300, 250], [10, 10, 20, 40]], 640, 480)
    assert model_inputs(f).tolist() == f[:, [0, 2, 3]].tolist()
    assert model_inputs(f[1]).tolist() == [f[1, 0], f[1, 2], f[1, 3]]


def test_input_errors_carry_their_fields():
    with pytest.raises(InputError) as info:
        validate_features([[0.5, 0.01, 1.0], [0.5, -0.01, 1.0]])
    assert (info.value.row, info.value.column, info.value.reason) == (1, 'area', None)
    with pytest.raises(InputError) as info:       # the input as a whole: no row, no column
        validate_features([[0.5, 0.01]])
    assert (info.value.row, info.value.column, info.value.reason) == (None, None, None)


def test_small_overhang_is_tolerated():
    f = box_features([[-3, -2, 643, 100]], 640, 480)   # < 1 % outside
    assert np.isfinite(f).all()


# -- membership functions (sections 3.4, 3.6) ---------------------------------
def test_membership_values_at_breakpoints():
    # Mamdani's fixed partition on [0, 1]
    assert left_shoulder(0.0, 0.0, 0.5) == 1.0
    assert left_shoulder(-1.0, 0.0, 0.5) == 1.0
    assert left_shoulder(0.25, 0.0, 0.5) == 0.25 / (0.5 + EPS)
    assert left_shoulder(0.5, 0.0, 0.5) == 0.0
    assert right_shoulder(0.5, 0.5, 1.0) == 0.0
    assert right_shoulder(0.75, 0.5, 1.0) == 0.25 / (0.5 + EPS)
    assert right_shoulder(1.0, 0.5, 1.0) == 1.0
    assert right_shoulder(7.0, 0.5, 1.0) == 1.0
    assert triangle(0.5, 0.0, 0.5, 1.0) == 0.5 / (0.5 + EPS)   # eps keeps the peak just below 1
    assert triangle(0.0, 0.0, 0.5, 1.0) == 0.0
    assert triangle(1.0, 0.0, 0.5, 1.0) == 0.0
    assert triangle(0.25, 0.0, 0.5, 1.0) == 0.25 / (0.5 + EPS)
    assert triangle(-0.1, 0.0, 0.5, 1.0) == 0.0
    # A degenerate left edge (the SharpLeft output set): 0 at a, then the right slope.
    assert triangle(2.0, 2.0, 2.0, 4.0) == 0.0
    assert triangle(3.0, 2.0, 2.0, 4.0) == 1.0 / (2.0 + EPS)


def test_quantile_shoulders_by_hand():
    lo, mid, hi = 0.2, 0.5, 0.9
    m = three_terms(np.array([0.1, 0.2, 0.35, 0.5, 0.7, 0.9, 1.0]), lo, mid, hi).T
    assert m[0].tolist() == [1.0, 0.0, 0.0]
    assert m[1].tolist() == [1.0, 0.0, 0.0]  # at q05: Left = 1, Center = 0/(...) = 0
    assert m[2].tolist() == [(0.5 - 0.35) / (0.3 + EPS),
                             min((0.35 - 0.2) / (0.3 + EPS), (0.9 - 0.35) / (0.4 + EPS)), 0.0]
    assert m[3].tolist() == [0.0, 0.3 / (0.3 + EPS), 0.0]
    assert m[4, 2] == (0.7 - 0.5) / (0.4 + EPS)
    assert m[5].tolist() == [0.0, 0.0, 1.0]
    assert m[6].tolist() == [0.0, 0.0, 1.0]


def test_scalar_memberships_are_bit_identical_to_arrays():
    xs = np.linspace(-0.5, 1.5, 401)
    arr = three_terms(xs, 0.1, 0.4, 0.8)
    assert np.array_equal(arr, np.stack([left_shoulder(xs, 0.1, 0.4), triangle(xs, 0.1, 0.4, 0.8),
                                         right_shoulder(xs, 0.4, 0.8)]))
    for x, row in zip(xs, arr.T):
        assert three_terms_one(float(x), 0.1, 0.4, 0.8) == tuple(row)


# -- rule base (appendix A) ---------------------------------------------------
def test_rule_order_and_consequents_follow_the_appendix():
    assert antecedent_names(0) == ('Left', 'Far', 'Wide')
    assert antecedent_names(26) == ('Right', 'Near', 'Tall')
    assert antecedent_names(8) == ('Left', 'Near', 'Tall')
    assert RULES[13] == (1, 1, 1)
    assert MAMDANI_CONSEQUENTS[2] == 'SharpLeft' and MAMDANI_CONSEQUENTS[3] == 'Left'
    assert set(MAMDANI_CONSEQUENTS[9:18]) == {'Zero'}
    assert MAMDANI_CONSEQUENTS[20] == 'SharpRight' and MAMDANI_CONSEQUENTS[21] == 'Right'
    # Same-side logic: mirror image of the left block is the right block.
    mirror = {'Left': 'Right', 'SharpLeft': 'SharpRight'}
    assert [mirror[d] for d in MAMDANI_CONSEQUENTS[:9]] == list(MAMDANI_CONSEQUENTS[18:])


# -- Mamdani (section 3.5) ----------------------------------------------------
def _hand_mamdani(theta_min=-10.0, theta_max=10.0):
    m = MamdaniYaw()
    m.norm_ = np.array([[0.0, 1.0], [0.1, 1.0], [0.1, 1.0]])
    m.theta_min_, m.theta_max_ = theta_min, theta_max
    m.train_cx_median_, m.n_train_ = 0.5, 100
    return m._prepare()


def test_output_sets_and_grid_by_hand():
    sets = output_sets(-10.0, 10.0)   # pad = 1 -> [l, h] = [-11, 11], quarter = 5.5
    assert sets.tolist() == [[-11, -11, -5.5], [-11, -5.5, 0], [-5.5, 0, 5.5],
                             [0, 5.5, 11], [5.5, 11, 11]]
    grid = output_grid(-10.0, 10.0)
    assert len(grid) == 1201 and grid[0] == -15.0 and grid[-1] == 15.0


def test_mamdani_single_rule_symmetric_set():
    # All inputs at/below q05 normalize to exactly 0: only rule 1 (Left, Far, Wide)
    # fires, with strength 1, so mu_out is the Left set tri(-11, -5.5, 0); the grid
    # (step 0.025 from -15) is symmetric about -5.5, so the centroid is -5.5.
    m = _hand_mamdani()
    assert m.predict_one(-1.0, 0.05, 0.05) == pytest.approx(-5.5, abs=1e-12)
    assert m.predict([[-1.0, 0.05, 0.05]])[0] == pytest.approx(-5.5, abs=1e-12)


def test_mamdani_sharp_left_by_hand():
    # c_x <= q05 (Left), area >= q95 (Near, 1 - 4e-9), r <= q05 (Wide): rule 7
    # (Left, Near, Wide) -> SharpLeft = tri(-11, -11, -5.5) with strength ~1.
    # On the grid theta_k = -11 + 0.025 k the set is (220 - k)/220 for k = 1..219,
    # so the plain-sum centroid is -11 + 0.025 * sum k(220-k) / sum (220-k).
    k = np.arange(1, 220)
    expected = -11 + 0.025 * np.sum(k * (220 - k)) / np.sum(220 - k)
    assert expected == pytest.approx(-9.158333, abs=1e-6)
    m = _hand_mamdani()
    # The eps-sized Mid membership of area (2e-9) moves the answer by ~1e-8.
    assert m.predict_one(-1.0, 5.0, 0.05) == pytest.approx(expected, abs=1e-6)


def test_mamdani_fast_centroid_equals_literal_grid_sum():
    rng = np.random.default_rng(7)
    X = np.c_[rng.uniform(0, 1, 300), rng.uniform(0.001, 0.2, 300), rng.uniform(0.3, 2.5, 300)]
    y = 40 * (X[:, 0] - 0.5) + rng.normal(0, 1, 300)
    m = MamdaniYaw().fit(X, y)
    fast = m.predict(X)
    for x, f in zip(X[:60], fast[:60]):
        grid, mu = m.aggregated_output(x)
        assert f == pytest.approx(np.sum(grid * mu) / np.sum(mu), abs=1e-9)
    one = np.array([m.predict_one(*map(float, x)) for x in X])
    assert np.array_equal(one, fast)


def test_mamdani_needs_a_label_range():
    with pytest.raises(InputError, match='span no range'):
        MamdaniYaw().fit(np.tile([0.5, 0.01, 1.0], (5, 1)), np.zeros(5))


# -- Takagi-Sugeno (section 3.6) ----------------------------------------------
def _hand_sugeno():
    s = SugenoYaw()
    s.breakpoints_ = np.array([[0.2, 0.5, 0.8], [0.01, 0.05, 0.1], [0.5, 1.0, 2.0]])
    s.coef_ = np.arange(108, dtype=float).reshape(27, 4) / 10.0
    s.rank_, s.train_cx_median_, s.n_train_ = 108, 0.5, 100
    return s._prepare()


def test_sugeno_single_rule_by_hand():
    s = _hand_sugeno()
    x = (0.1, 0.005, 0.4)          # everything below q05: only rule 1 fires, w = 1
    p, q, r_, t = s.coef_[0]
    expected = (p * x[0] + q * x[1] + r_ * x[2] + t) * 1.0 / (1.0 + EPS)
    assert s.predict_one(*x) == pytest.approx(expected, rel=1e-15)
    assert s.predict([x])[0] == pytest.approx(expected, rel=1e-14)


def test_sugeno_two_rules_by_hand():
    s = _hand_sugeno()
    x = (0.35, 0.005, 0.4)         # c_x between q05 and q50: Left and Center; Far; Wide
    mu_left = (0.5 - 0.35) / (0.3 + EPS)
    mu_centre = (0.35 - 0.2) / (0.3 + EPS)
    z = [s.coef_[i] @ np.array([x[0], x[1], x[2], 1.0]) for i in (0, 9)]   # rules 1, 10
    total = mu_left + mu_centre
    expected = (mu_left / (total + EPS)) * z[0] + (mu_centre / (total + EPS)) * z[1]
    assert s.predict_one(*x) == pytest.approx(expected, rel=1e-13)
    assert s.predict([x])[0] == pytest.approx(expected, rel=1e-13)
    w, wbar = s.firing_strengths(x)
    assert np.flatnonzero(w).tolist() == [0, 9]
    assert wbar.sum() == pytest.approx(total / (total + EPS))


def test_sugeno_recovers_a_known_generating_model():
    rng = np.random.default_rng(11)
    n = 4000
    X = np.c_[rng.uniform(0.05, 0.95, n), rng.uniform(0.002, 0.08, n), rng.uniform(0.4, 2.0, n)]
    truth = SugenoYaw()
    truth.breakpoints_ = np.quantile(X, [0.05, 0.5, 0.95], axis=0).T   # what fit will find
    truth.coef_ = rng.normal(0, 10, (27, 4))
    truth.rank_, truth.train_cx_median_, truth.n_train_ = 108, 0.5, n
    truth._prepare()
    y = truth.predict(X)
    fitted = SugenoYaw().fit(X, y)
    assert fitted.rank_ == 108
    assert np.array_equal(fitted.breakpoints_, truth.breakpoints_)
    assert np.allclose(fitted.coef_, truth.coef_, atol=1e-6)
    assert np.abs(fitted.predict(X) - y).max() < 1e-8


def test_sugeno_reports_rank_deficiency():
    # Targets never near the image edges: c_x constant leaves whole columns of Phi
    # collinear; lstsq still answers (minimum norm) and the rank says so.
    rng = np.random.default_rng(5)
    X = np.c_[np.full(500, 0.5), rng.uniform(0.01, 0.05, 500), rng.uniform(0.5, 1.5, 500)]
    s = SugenoYaw().fit(X, rng.normal(0, 1, 500))
    assert s.rank_ < 108
    assert np.isfinite(s.predict(X)).all()


def test_one_sample_path_matches_batch():
    rng = np.random.default_rng(2)
    X = np.c_[rng.uniform(-0.1, 1.1, 500), rng.uniform(1e-4, 0.3, 500), rng.uniform(0.2, 3, 500)]
    y = 30 * (X[:, 0] - 0.5) + 5 * X[:, 2]
    s = SugenoYaw().fit(X, y)
    one = np.array([s.predict_one(*map(float, x)) for x in X])
    assert np.abs(one - s.predict(X)).max() <= 1e-12 * max(1.0, np.abs(y).max())


# -- metrics (section 3.7) ----------------------------------------------------
def test_metrics_by_hand():
    m = compute_metrics([0, 1, 2, 3], [0.5, 1, 5, -3], c_x=[0.2, 0.5, 0.8, 0.9], cx_median=0.5)
    assert m['mae'] == 2.375
    assert m['rmse'] == math.sqrt((0.25 + 0 + 9 + 36) / 4)
    assert m['maxae'] == 6.0
    assert m['acc_1'] == 50.0
    assert m['acc_3'] == 75.0      # |e| <= tau counts: the error of exactly 3 is in
    assert m['acc_5'] == 75.0
    # sides from c_x: L, C, R, R; from yaw with delta 3: C, C, R, C (|-3| <= 3)
    assert m['side_consistency'] == 50.0
    assert m['n'] == 4


@pytest.mark.parametrize('model', [SugenoYaw, MamdaniYaw])
def test_fit_rejects_bad_training_sets(model):
    X = np.tile([0.5, 0.01, 1.0], (4, 1)) + np.arange(4)[:, None] * 0.01
    for bad in (np.nan, np.inf, 180.5, -1e200):
        with pytest.raises(InputError, match='yaw_deg must be a bearing in -180..180') as info:
            model().fit(X, [1.0, 2.0, bad, 3.0])
        assert info.value.row == 2
    model().fit(X, [-180.0, 2.0, 180.0, 3.0])        # the ends are bearings
    with pytest.raises(InputError, match='4 feature rows but 3 labels'):
        model().fit(X, [1.0, 2.0, 3.0])
    with pytest.raises(InputError, match='at least 2 training rows'):
        model().fit(X[:1], [1.0])


def test_regression_matrix_is_the_papers_stacking():
    s = _hand_sugeno()
    X = np.array([[0.35, 0.005, 0.4], [0.6, 0.07, 1.5], [0.9, 0.2, 3.0]])
    phi = s.regression_matrix(X)
    assert phi.shape == (3, 108)
    for n, x in enumerate(X):
        _, wbar = s.firing_strengths(x)
        expected = np.concatenate([wbar[i] * np.array([x[0], x[1], x[2], 1.0])
                                   for i in range(27)])
        assert np.allclose(phi[n], expected, rtol=1e-15, atol=0)
