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
Our two models rebuilt in the libraries users would pick instead (the differential tests.

Test/test_peers.py, and bench/inference.py use them).

- scikit-fuzzy (skfuzzy.control) for the Mamdani model: same normalized [0, 1]
  antecedent partition (our own membership functions sampled on a fine
  universe that contains the breakpoints 0, 0.5, 1, so skfuzzy's linear
  interpolation reproduces them exactly), the same 27 rules and consequents,
  min t-norm (skfuzzy's default fmin), clipping, max aggregation (default
  fmax), consequent universe = our 1201-point grid with our five output sets
  sampled on it. Only the defuzzification differs (see test/core/test_peers.py).
- simpful for the Sugeno model: first-order TS with product AND, the same
  q05/q50/q95 breakpoints as point-based sets and the fitted coefficients.
  simpful normalizes by sum(w) with no epsilon.

Peers are test/bench dependencies only: imported inside the functions.
"""

import contextlib
import io

from fuzzy_yaw_ros.core.membership import EPS, three_terms, triangle
from fuzzy_yaw_ros.core.rules import MAMDANI_CONSEQUENTS, OUTPUT_LABELS, RULES, TERMS
import numpy as np

INPUTS = ('c_x', 'area', 'aspect_ratio')
# 0, 0.5 and 1 are exact nodes of this universe (step 1/2000).
ANTECEDENT_UNIVERSE_POINTS = 2001
CONSEQUENT = np.array([OUTPUT_LABELS.index(d) for d in MAMDANI_CONSEQUENTS])
INPUT_CUT_ERROR = 2.1e-9  # 1 - 0.5 / (0.5 + eps), rounded up
FLOAT_SLACK_DEG = 1e-9


def skfuzzy_mamdani(model):
    """
    Build a skfuzzy ControlSystemSimulation equal to `model` up to the centroid rule.

    `model` is a fitted MamdaniYaw; the inputs are the model's normalized features.
    """
    from skfuzzy import control as ctrl

    universe = np.linspace(0.0, 1.0, ANTECEDENT_UNIVERSE_POINTS)
    terms = three_terms(universe, 0.0, 0.5, 1.0)
    antecedents = []
    for name in INPUTS:
        var = ctrl.Antecedent(universe, name)
        for j, term in enumerate(TERMS[name]):
            var[term] = terms[j].copy()
        antecedents.append(var)
    yaw = ctrl.Consequent(model.grid_, 'yaw', defuzzify_method='centroid')
    for label, abc in zip(OUTPUT_LABELS, model.sets_):
        yaw[label] = triangle(model.grid_, *abc)
    rules = []
    for (ic, ia, ir), label in zip(RULES, MAMDANI_CONSEQUENTS):
        c, a, r = (antecedents[k][TERMS[name][i]]
                   for k, (name, i) in enumerate(zip(INPUTS, (ic, ia, ir))))
        rules.append(ctrl.Rule(c & a & r, yaw[label]))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


def skfuzzy_predict(sim, Xn):
    """Return skfuzzy's array mode (its fastest documented one) on normalized inputs."""
    Xn = np.asarray(Xn, dtype=float)
    for j, name in enumerate(INPUTS):
        sim.input[name] = Xn[:, j].copy()
    sim.compute()
    return np.asarray(sim.output['yaw'], dtype=float).reshape(-1)


def skfuzzy_predict_one(sim, xn):
    """Return skfuzzy one sample at a time (scalars in, float out)."""
    for name, v in zip(INPUTS, xn):
        sim.input[name] = float(v)
    sim.compute()
    return float(sim.output['yaw'])


def simpful_sugeno(model):
    """
    Build a simpful FuzzySystem equal to `model` (a fitted SugenoYaw).

    All but the epsilon of the weight normalization (and in the memberships).
    """
    import simpful as sf

    with contextlib.redirect_stdout(io.StringIO()):  # simpful prints its model type
        return _build_simpful(sf, model)


def _build_simpful(sf, model):
    fs = sf.FuzzySystem(operators=['AND_PRODUCT'], show_banner=False, verbose=False)
    for name, (lo, mid, hi) in zip(INPUTS, model.breakpoints_):
        lo, mid, hi = float(lo), float(mid), float(hi)
        low, centre, high = TERMS[name]
        sets = [
            sf.FuzzySet(points=[[lo, 1.0], [mid, 0.0]], term=low),
            sf.FuzzySet(points=[[lo, 0.0], [mid, 1.0], [hi, 0.0]], term=centre),
            sf.FuzzySet(points=[[mid, 0.0], [hi, 1.0]], term=high),
        ]
        fs.add_linguistic_variable(name, sf.LinguisticVariable(sets, concept=name))
    rules = []
    for i, ((ic, ia, ir), (p, q, s, t)) in enumerate(zip(RULES, model.coef_)):
        fs.set_output_function(f'f{i + 1}', f'{float(p)!r}*c_x + {float(q)!r}*area + '
                                            f'{float(s)!r}*aspect_ratio + {float(t)!r}')
        rules.append(f'IF (c_x IS {TERMS["c_x"][ic]}) AND (area IS {TERMS["area"][ia]}) '
                     f'AND (aspect_ratio IS {TERMS["aspect_ratio"][ir]}) THEN (yaw IS f{i + 1})')
    fs.add_rules(rules)
    return fs


def simpful_predict_one(fs, x):
    """Return simpful's only mode: one sample per Sugeno_inference call."""
    for name, v in zip(INPUTS, x):
        fs.set_variable(name, float(v), verbose=False)
    return float(fs.Sugeno_inference(['yaw'])['yaw'])


def centroid_rule_bound(model, x):
    """
    Upper bound of |skfuzzy centroid - our centroid| (deg) for one input.

    Mamdani vs scikit-fuzzy (skfuzzy.control), built with the same sets, rules and
    operators on the same grid (skfuzzy_mamdani above). Both evaluate the same
    aggregated output at the 1201 grid points; they differ only in the centroid:

    - ours: the plain sum  C = sum(theta_j mu_j) / sum(mu_j)  (docs/conventions.md);
    - skfuzzy: the exact integral of the piecewise-linear function G through the
      grid points PLUS the points where each output set crosses its cut level
      (it inserts those), C_sk = I(theta G) / I(G).

    Why the difference is small and how large it may be (the tolerance):
    1. Let l be the piecewise-linear function through the grid points only. On a
       uniform grid whose end values are 0 (asserted here), I(l) = h sum(mu_j)
       and I(theta l) = h sum(theta_j mu_j) exactly: the trapezoid rule is exact
       for l, and for theta*l (quadratic per cell) its per-cell error
       -h^2/6 (mu_{j+1} - mu_j) telescopes to -h^2/6 (mu_M - mu_0) = 0. So our
       plain sum IS the exact centroid of l (checked: skfuzzy's own defuzz on our
       grid values reproduces our centroid to rounding).
    2. With beta = G - l (non-zero only in cells holding an inserted point),
       C_sk - C = I((theta - C) beta) / I(G), exactly.
    3. In such a cell, G = max_k min(cut_k, m_k) over the sets with cut_k > 0,
       m_k their linear interpolants, so G is J/h-Lipschitz there, J = the
       largest jump of such a set between the cell's two grid points. At an
       inserted point at fraction t of the cell, beta = (1-t)(G - G_j) +
       t(G - G_j+1), so |beta| <= 2 J t (1-t); beta is linear between nodes and
       0 at the cell ends, so I(|beta|) <= h |beta| / 2 for one node and
       <= h max|beta| for several.
    So |C_sk - C| <= sum_cells max|theta - C| I(|beta|) / (h sum mu - sum I(|beta|)),
    a bound computed per sample from our own grid, sets and cut levels only (no
    skfuzzy number enters it). One more, tiny, input-side term: skfuzzy
    interpolates our antecedent terms on a universe whose nodes include 0, 0.5, 1,
    exactly except the eps step of the shoulders at 0 and 1 (1 vs
    0.5/(0.5+eps) = 1 - 2e-9), so cuts may differ by <= 2.1e-9 and G by as much
    pointwise: <= 2.1e-9 * L * max|theta - C| / I(G) on the centroid (L = grid span).
    Plus 1e-9 deg for floating-point summation over ~1200 cells.
    """
    grid = model.grid_
    h = grid[1] - grid[0]
    span = grid[-1] - grid[0]
    w = model.firing_strengths(x)
    cuts = np.array([w[CONSEQUENT == k].max() for k in range(5)])
    mu_sets = np.stack([triangle(grid, *abc) for abc in model.sets_])
    _, mu = model.aggregated_output(x)
    assert mu[0] == 0.0 and mu[-1] == 0.0  # precondition of the telescoping identity
    centre = (grid * mu).sum() / mu.sum()
    active = cuts > 0  # a set cut at 0 is identically 0 in G: it adds no slope
    m0, m1 = mu_sets[active, :-1], mu_sets[active, 1:]
    c = cuts[active, None]
    jump = np.abs(m1 - m0).max(axis=0)  # J per cell: G's Lipschitz constant times h
    crossing = ((m0 - c) * (m1 - c) <= 0) & (m1 != m0)  # where skfuzzy inserts a point
    t = np.where(crossing, (c - m0) / np.where(m1 != m0, m1 - m0, 1.0), 0.0)
    # |beta| at an inserted point at fraction t of its cell <= 2 J t (1 - t).
    node_bound = np.where(crossing, 2.0 * jump * t * (1.0 - t), 0.0)
    cells = crossing.any(axis=0)
    beta_max = node_bound.max(axis=0)[cells]
    # beta is linear between nodes and 0 at the cell ends: one node gives a
    # triangle (area h |beta| / 2), several at most h max|beta|.
    beta_area = h * beta_max * np.where(crossing.sum(axis=0)[cells] == 1, 0.5, 1.0)
    dist = np.maximum(np.abs(grid[:-1] - centre), np.abs(grid[1:] - centre))[cells]
    area = h * mu.sum()
    assert area > beta_area.sum()
    i_g = area - beta_area.sum()
    centroid_rule = (dist * beta_area).sum() / i_g
    input_side = INPUT_CUT_ERROR * span * np.abs(grid - centre).max() / i_g
    return centroid_rule + input_side + FLOAT_SLACK_DEG


def simpful_tolerance(model, x, ours):
    """
    Largest |simpful - ours| (deg) the missing eps and rounding explain.

    Sugeno vs simpful: same breakpoints (point-based sets, no eps), product AND,
    the same 27 fitted linear consequents. simpful normalizes by sum(w) where we
    use sum(w) + eps, so theirs = ours * (S + eps) / S: a difference of
    |y| eps / S (first order; sum(w) = S is ~1 for this partition). The membership
    eps cancels in the normalization (both non-zero terms of an input share the
    same denominator). Rounding: the 27-term sums run in a different order; allow
    1e-12 times the largest |w_i z_i| / S (thousands of ulps).
    """
    w, _ = model.firing_strengths(x)
    strength = w.sum()
    z = model.coef_[:, :3] @ np.asarray(x, dtype=float) + model.coef_[:, 3]
    return abs(ours) * EPS / strength * 1.01 + 1e-12 * np.abs(w * z).max() / strength + 1e-15
