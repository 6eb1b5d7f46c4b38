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
Fuzzed boxes: box -> features, scalar and vectorized.

Any values of any type and shape end in finite features (and finite yaws from
both models) or in an InputError on one line; the scalar path and the vectorized
one agree on both.
"""

import math
import warnings

from fuzzing import note, predict_finite
from fuzzy_yaw_ros.core import box_features
from fuzzy_yaw_ros.core.features import box_features_one, MAX_IMAGE_SIDE
from fuzzy_yaw_ros.errors import InputError
import numpy as np
from optional import need
import pytest

hypothesis = need('hypothesis')
given, settings, st = hypothesis.given, hypothesis.settings, hypothesis.strategies

_ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)
_EDGE_FLOATS = st.sampled_from([0.0, -0.0, 1.0, -1.0, 5e-324, -5e-324, 2.2e-308, 1e-300,
                                1e300, 1e308, -1e308, 1.7976931348623157e308, math.inf,
                                -math.inf, math.nan, 640.0, 480.0, 639.999999, 1e-3])
_NUMBER = st.one_of(_ANY_FLOAT, _EDGE_FLOATS, st.floats(-50, 5000), st.integers(-10, 5000),
                    st.integers(), st.just(10**400), st.booleans())
_NOT_A_NUMBER = st.one_of(st.none(), st.text(max_size=5), st.just('1.5'), st.just([1.0]),
                          st.just({}), st.just(1j), st.just(b'1'))
_ANY_VALUE = st.one_of(_NUMBER, _NOT_A_NUMBER)


def _check_features(f):
    """Return accept features are finite with a positive area and aspect ratio."""
    f = np.asarray(f, dtype=float)
    assert np.isfinite(f).all()
    assert (f[..., 2] > 0).all() and (f[..., 3] > 0).all()


def _outcome(fn, *args):
    """('ok', value) or ('error', InputError); any other exception fails the test."""
    try:
        value = fn(*args)
    except InputError as err:
        assert str(err) and '\n' not in str(err)
        note(f'{fn.__name__}: InputError {err.reason or "(shape)"}')
        return 'error', err
    note(f'{fn.__name__}: features')
    return 'ok', value


@st.composite
def _numeric_boxes(draw):
    """
    (box, width, height).

    A box inside its image, some of the six values then replaced by arbitrary numbers (all six now
    and then).
    """
    w = draw(st.one_of(st.integers(1, 5000), st.floats(1e-3, 1e6)), label='width')
    h = draw(st.one_of(st.integers(1, 5000), st.floats(1e-3, 1e6)), label='height')
    x1, x2 = sorted(draw(st.floats(0, 1), label='x') * w for _ in range(2))
    y1, y2 = sorted(draw(st.floats(0, 1), label='y') * h for _ in range(2))
    values = [x1, y1, x2, y2, w, h]
    for i in draw(st.sets(st.integers(0, 5), max_size=6), label='replaced'):
        values[i] = draw(_NUMBER, label=f'value {i}')
    return tuple(values[:4]), values[4], values[5]


@settings(max_examples=1500, deadline=None)
@given(_numeric_boxes())
def test_numeric_boxes_scalar_and_vectorized_agree(case):
    box, width, height = case
    kind_one, one = _outcome(box_features_one, *box, width, height)
    kind_vec, vec = _outcome(box_features, [list(box)], width, height)
    assert kind_one == kind_vec
    if kind_one == 'error':
        assert one.reason == vec.reason
        if all(abs(v) < 1e308 for v in (*box, width, height) if isinstance(v, int)):
            assert str(one) == str(vec)  # (a 10**400 is named by the scalar path only)
        return
    assert one == tuple(vec[0])
    _check_features(vec)
    predict_finite(vec)


@settings(max_examples=400, deadline=None)
@given(_numeric_boxes(), st.integers(0, 5), _NOT_A_NUMBER, st.lists(_ANY_VALUE, max_size=6))
def test_scalar_path_takes_values_of_any_type(case, at, odd, others):
    """One argument (and maybe more) that is not a number: '1.5' works as float() reads it."""
    box, width, height = case
    values = list(box) + [width, height]
    values[:len(others)] = others
    values[at] = odd
    kind, out = _outcome(box_features_one, *values)
    if kind == 'ok':
        _check_features(out)


def _nested(leaf):
    return st.recursive(leaf, lambda inner: st.lists(inner, max_size=5), max_leaves=24)


_IMAGE_SIZE = st.one_of(_ANY_VALUE, st.lists(_NUMBER, max_size=4),
                        st.lists(st.lists(_NUMBER, max_size=2), max_size=2))


@settings(max_examples=600, deadline=None)
@given(st.one_of(_nested(_ANY_VALUE),
                 st.lists(st.lists(_NUMBER, min_size=4, max_size=4), max_size=6),
                 st.sampled_from([np.empty((0, 4)), np.empty(0), np.empty((2, 0)),
                                  np.zeros((1, 1, 4))])),
       _IMAGE_SIZE, _IMAGE_SIZE)
def test_vectorized_path_takes_any_shape_and_type(boxes, width, height):
    kind, out = _outcome(box_features, boxes, width, height)
    if kind == 'ok':
        assert out.ndim == 2 and out.shape[1] == 4
        _check_features(out)
        predict_finite(out)


def _magnitude(lo, hi):
    """Positive floats spread over decades (10**lo .. 10**hi), subnormals included."""
    return st.floats(lo, hi).map(lambda e: 10.0 ** e).filter(lambda v: v > 0)


@st.composite
def _extreme_valid_boxes(draw):
    """Boxes inside images of any size, of any size down to subnormal pixels."""
    w, h = draw(_magnitude(-300, 308)), draw(_magnitude(-300, 308))
    bw = min(w, draw(_magnitude(-325, 308)))
    bh = min(h, draw(_magnitude(-325, 308)))
    x1 = draw(st.floats(0, 1)) * (w - bw)
    y1 = draw(st.floats(0, 1)) * (h - bh)
    return (x1, y1, x1 + bw, y1 + bh), w, h


@settings(max_examples=800, deadline=None)
@given(_extreme_valid_boxes())
def test_extreme_box_sizes_give_finite_yaws_or_an_input_error(case):
    box, w, h = case
    kind_one, one = _outcome(box_features_one, *box, w, h)
    kind_vec, vec = _outcome(box_features, [box], w, h)
    assert kind_one == kind_vec
    if kind_one == 'ok':
        assert one == tuple(vec[0])
        _check_features(vec)
        predict_finite(vec)
    else:  # images beyond MAX_IMAGE_SIDE px a side are no camera's
        expected = 'bad_image_size' if max(w, h) > MAX_IMAGE_SIDE else 'degenerate'
        assert one.reason == vec.reason == expected


# Regressions: the smallest inputs of the bugs the tests above found.

def test_image_whose_area_underflows_is_a_degenerate_box():
    """box_features_one raised ZeroDivisionError (W*H == 0.0); box_features warned."""
    box, size = (0.0, 0.0, 1e-24, 1e-300), (1e-24, 1e-300)
    with pytest.raises(InputError, match='features are not finite') as one:
        box_features_one(*box, *size)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        with pytest.raises(InputError, match='features are not finite') as vec:
            box_features([box], *size)
    assert one.value.reason == vec.value.reason == 'degenerate'


def test_image_of_the_largest_float_size_is_refused_without_overflow():
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        with pytest.raises(InputError, match='exceeds 65535 px a side') as err:
            box_features([[0.0, 0.0, 1.0, 1.0]], 1.7976931348623157e308, 1.0)
    assert err.value.reason == 'bad_image_size' and err.value.column == 'image_width'
    assert np.isfinite(box_features([[0.0, 0.0, 1.0, 1.0]], 65535.0, 1.0)).all()


@pytest.mark.parametrize('call', [
    lambda: box_features_one(None, 0, 1, 1, 10, 10),               # was TypeError
    lambda: box_features_one('a', 0, 1, 1, 10, 10),                # was TypeError
    lambda: box_features_one(0, 0, 1, 1, 10**400, 10),             # was OverflowError
    lambda: box_features([[0, 0, 1, 1]], 10**400, 10),             # was OverflowError
    lambda: box_features([[0, 0, 1, 10**5000]], 10, 10),           # (and too long to print)
    lambda: box_features([[0, 0, 1, 1], [0, 0, 1]], 10, 10),       # was ValueError (ragged)
    lambda: box_features([[0, 0, 1, 1]], [10, 10], 10),            # was ValueError (broadcast)
    lambda: box_features([['a', 0, 1, 1]], 10, 10),                # was ValueError
])
def test_values_that_are_not_numbers_are_input_errors(call):
    with pytest.raises(InputError, match='must be real numbers'):
        call()


@pytest.mark.parametrize('box,size', [
    ((0.0, 0.0, 1e-5, 65535.0), (65535.0, 65535.0)),  # aspect ratio 6.6e9 (Sugeno: inf)
    ((0.0, 0.0, 60000.0, 1e-5), (60000.0, 60000.0)),  # aspect ratio 1.7e-10
    ((0.0, 0.0, 1e4, 5e-324), (1e4, 1e-300)),         # aspect ratio 0.0 (underflow)
])
def test_boxes_that_are_lines_are_degenerate(box, size):
    with pytest.raises(InputError, match='a line, not a box') as one:
        box_features_one(*box, *size)
    with pytest.raises(InputError, match='a line, not a box') as vec:
        box_features([box], *size)
    assert str(one.value) == str(vec.value) and one.value.reason == 'degenerate'


def test_the_tallest_accepted_box_gives_finite_yaws():
    side = float(MAX_IMAGE_SIDE)  # aspect ratio 1e9 (within an ulp) in the largest image
    feats = box_features([[0.0, 0.0, side / 1e9 * (1 + 1e-15), side]], side, side)
    assert feats[0, 3] > 0.999999e9
    predict_finite(feats)
