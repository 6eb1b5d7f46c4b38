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

"""CameraSugenoYaw.predict_one (the node's path) bit for bit as its earlier form (min/max)."""

import copy
import math
from pathlib import Path

from fuzzy_yaw_ros.core import load_model
import numpy as np
import pytest

CAMERA_MODEL = Path(__file__).resolve().parents[2] / 'params' / 'sugeno_camera.json'


def _reference(self, bearing, area, aspect_ratio, at_border=0.0, own_camera=True,
               target_bearing=None):
    """predict_one as it was written before its clamps were unrolled (kept as the reference)."""
    if self.base_ == 'target_centre' and target_bearing is not None and not at_border:
        bearing = target_bearing
    if not own_camera and self.platform_geometry_:
        return bearing
    (b_lo, b_hi), (a_lo, a_hi), (r_lo, r_hi) = self.interior_._range_py
    r = self.interior_.predict_one(min(max(bearing, b_lo), b_hi), min(max(area, a_lo), a_hi),
                                   min(max(aspect_ratio, r_lo), r_hi))
    if at_border:
        if not own_camera:
            return bearing
        if self.border_ is not None:
            (b_lo, b_hi), (a_lo, a_hi), (r_lo, r_hi) = self.border_._range_py
            r += self.border_.predict_one(min(max(bearing, b_lo), b_hi),
                                          min(max(area, a_lo), a_hi),
                                          min(max(aspect_ratio, r_lo), r_hi))
    return bearing + r


def _same(a, b):
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b) or (a != a and b != b)


@pytest.fixture(scope='module')
def model():
    m = load_model(CAMERA_MODEL)
    assert m.border_ is not None     # both residual parts are exercised
    return m


def test_predict_one_is_its_earlier_form_bit_for_bit(model):
    rng = np.random.default_rng(3)
    (b_lo, b_hi), (a_lo, a_hi), (r_lo, r_hi) = model.interior_._range_py
    # Inside, across and far outside the clamp ranges, on and off the border.
    bearing = rng.uniform(b_lo - 30, b_hi + 30, 3000)
    area = rng.uniform(a_lo - (a_hi - a_lo), a_hi + (a_hi - a_lo), 3000)
    ratio = rng.uniform(r_lo - 1, r_hi + 1, 3000)
    rows = list(zip(bearing, area, ratio, rng.integers(0, 2, 3000).astype(float),
                    rng.uniform(b_lo - 30, b_hi + 30, 3000)))
    rows += [(lo, a_lo, r_lo, 1.0, lo) for lo in (b_lo, b_hi)]      # on the range ends
    for own in (True, False):
        for b, a, r, border, target in rows:
            for t in (target, None):
                assert _same(model.predict_one(b, a, r, border, own, t),
                             _reference(model, b, a, r, border, own, t))


@pytest.mark.parametrize('value', [math.nan, -0.0, 0.0, math.inf, -math.inf])
def test_odd_inputs_give_what_they_gave(model, value):
    for border in (0.0, 1.0):
        assert _same(model.predict_one(value, value, value, border, True, value),
                     _reference(model, value, value, value, border, True, value))


def test_a_range_whose_ends_cross_clamps_as_min_of_max_did(model):
    odd = copy.deepcopy(model)
    for part in (odd.interior_, odd.border_):
        part._range_py = [(hi, lo) for lo, hi in part._range_py]   # lo > hi
    for b in np.linspace(-40.0, 40.0, 41):
        for border in (0.0, 1.0):
            assert _same(odd.predict_one(b, 0.01, 1.2, border, True, b),
                         _reference(odd, b, 0.01, 1.2, border, True, b))
