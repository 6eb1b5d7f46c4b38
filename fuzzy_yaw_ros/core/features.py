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

"""Box -> the paper's features (section 3.3; docs/conventions.md), vectorized over boxes."""

import math

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError

FEATURE_NAMES = ('c_x', 'c_y', 'area', 'aspect_ratio')
MODEL_INPUTS = ('c_x', 'area', 'aspect_ratio')
# Where the model inputs sit in box_features' rows (c_y is left out).
MODEL_COLUMNS = [FEATURE_NAMES.index(name) for name in MODEL_INPUTS]

# Detectors report boxes a little outside the frame (sub-pixel corners,
# unclipped regressions). Up to this fraction of the image size is accepted.
OUTSIDE_TOLERANCE = 0.01

# A box a billion times taller than wide (or wider than tall) is a line, not a
# detection; unbounded aspect ratios would also overflow the Sugeno consequents
# (s * aspect_ratio) to an infinite yaw.
MAX_ASPECT_RATIO = 1e9

# Labels are bearings (docs/conventions.md); beyond this a label is not one, and far
# beyond it the fits overflow.
MAX_ABS_LABEL_DEG = 180.0

# Image sizes beyond this many pixels a side are no camera's (CameraInfo's uint32
# width 4294967295 is a garbage or uninitialised field): extract, the CSV reader
# and the node reject them like a size of 0.
MAX_IMAGE_SIDE = 65535


def valid_image_size(width: float, height: float) -> bool:
    """Tell whether (width, height) in pixels is usable: 0 < each side <= MAX_IMAGE_SIDE."""
    return 0 < width <= MAX_IMAGE_SIDE and 0 < height <= MAX_IMAGE_SIDE


# Why a box was rejected (InputError.reason), for counters such as the node's.
NON_FINITE = 'non_finite'
DEGENERATE = 'degenerate'
OUTSIDE_IMAGE = 'outside_image'
BAD_IMAGE_SIZE = 'bad_image_size'


def _first_bad(mask):
    return int(np.flatnonzero(mask)[0])


def box_features(boxes: ArrayLike, width: ArrayLike, height: ArrayLike) -> np.ndarray:
    """
    Return an (N, 4) array (c_x, c_y, area, aspect_ratio) for (N, 4) boxes.

    `boxes` holds (x1, y1, x2, y2) in pixels; `width`/`height` are scalars or
    (N,) arrays in pixels. Raises InputError naming the first bad row (its
    index is in `.row`, the reason code in `.reason`) and what is wrong with it.
    """
    try:
        b = np.asarray(boxes, dtype=float)
    except (TypeError, ValueError, OverflowError):  # ragged lists, words, 10**400
        raise _not_numbers('boxes', (boxes,), NON_FINITE, None) from None
    shape = b.shape
    if b.ndim == 1:
        b = b.reshape(1, -1)
    if b.ndim != 2 or b.shape[1] != 4:
        raise InputError(f'boxes must have shape (N, 4), got {shape}')
    n = b.shape[0]
    try:
        w_img = np.broadcast_to(np.asarray(width, dtype=float), (n,))
        h_img = np.broadcast_to(np.asarray(height, dtype=float), (n,))
    except (TypeError, ValueError, OverflowError):
        raise _not_numbers('image width and height (one number, or one per box)',
                           (width, height), BAD_IMAGE_SIZE, None) from None
    x1, y1, x2, y2 = b.T

    checks = (
        (~np.isfinite(b).all(axis=1), NON_FINITE, 'box coordinates are not finite', None),
        (~(np.isfinite(w_img) & np.isfinite(h_img)), BAD_IMAGE_SIZE, 'image size is not finite',
         None),
        ((w_img <= 0) | (h_img <= 0), BAD_IMAGE_SIZE, 'image size must be positive', None),
        (w_img > MAX_IMAGE_SIDE, BAD_IMAGE_SIZE, _TOO_LARGE, 'image_width'),
        (h_img > MAX_IMAGE_SIDE, BAD_IMAGE_SIZE, _TOO_LARGE, 'image_height'),
        (x2 <= x1, DEGENERATE, 'degenerate box: x2 <= x1', 'x2'),
        (y2 <= y1, DEGENERATE, 'degenerate box: y2 <= y1', 'y2'),
    )
    for mask, reason, what, column in checks:
        if mask.any():
            row = _first_bad(mask)
            raise _box_error(row, reason, what, b[row], w_img[row], h_img[row], column)
    outside = outside_image(x1, y1, x2, y2, w_img, h_img)
    if outside.any():
        row = _first_bad(outside)
        raise _box_error(row, OUTSIDE_IMAGE, _OUTSIDE, b[row], w_img[row], h_img[row], None)

    out = np.empty((n, 4))
    # Overflow (boxes of 1e300 px, or of 1e-300; images whose W*H underflows to 0) is
    # caught by the finite check below.
    with np.errstate(over='ignore', under='ignore', divide='ignore', invalid='ignore'):
        bw = x2 - x1
        bh = y2 - y1
        out[:, 0] = (x1 + x2) / 2.0 / w_img
        out[:, 1] = (y1 + y2) / 2.0 / h_img
        out[:, 2] = bw * bh / (w_img * h_img)
        out[:, 3] = bh / bw
    # A box of a few 1e-300 px gives an infinite aspect ratio or a zero area, one of
    # 1e300 px an infinite area.
    tiny = ~np.isfinite(out).all(axis=1) | (out[:, 2] <= 0)
    if tiny.any():
        row = _first_bad(tiny)
        raise _box_error(row, DEGENERATE, _TINY, b[row], w_img[row], h_img[row], None)
    line = ~((out[:, 3] >= 1.0 / MAX_ASPECT_RATIO) & (out[:, 3] <= MAX_ASPECT_RATIO))
    if line.any():
        row = _first_bad(line)
        raise _box_error(row, DEGENERATE, _line_text(out[row, 3]), b[row], w_img[row],
                         h_img[row], None)
    return out


def box_features_one(x1: float, y1: float, x2: float, y2: float, width: float,
                     height: float) -> tuple[float, float, float, float]:
    """
    box_features for one box in plain Python: (c_x, c_y, area, aspect_ratio).

    The live node's path (a few us instead of ~50 us of numpy overhead). Same
    checks in the same order and the same arithmetic, so the values and the
    InputError reasons are identical to box_features'.
    """
    try:  # ints become the floats box_features computes with; None or a list raise
        values = x1, y1, x2, y2 = float(x1), float(y1), float(x2), float(y2)
    except (TypeError, ValueError, OverflowError):
        raise _not_numbers('box coordinates', (x1, y1, x2, y2), NON_FINITE, 0) from None
    try:
        width, height = float(width), float(height)
    except (TypeError, ValueError, OverflowError):
        raise _not_numbers('image width and height', (width, height), BAD_IMAGE_SIZE,
                           0) from None
    if not all(math.isfinite(v) for v in values):
        reason, what, column = NON_FINITE, 'box coordinates are not finite', None
    elif not (math.isfinite(width) and math.isfinite(height)):
        reason, what, column = BAD_IMAGE_SIZE, 'image size is not finite', None
    elif width <= 0 or height <= 0:
        reason, what, column = BAD_IMAGE_SIZE, 'image size must be positive', None
    elif width > MAX_IMAGE_SIDE:
        reason, what, column = BAD_IMAGE_SIZE, _TOO_LARGE, 'image_width'
    elif height > MAX_IMAGE_SIDE:
        reason, what, column = BAD_IMAGE_SIZE, _TOO_LARGE, 'image_height'
    elif x2 <= x1:
        reason, what, column = DEGENERATE, 'degenerate box: x2 <= x1', 'x2'
    elif y2 <= y1:
        reason, what, column = DEGENERATE, 'degenerate box: y2 <= y1', 'y2'
    elif (x1 < -(OUTSIDE_TOLERANCE * width) or y1 < -(OUTSIDE_TOLERANCE * height)
          or x2 > width + OUTSIDE_TOLERANCE * width or y2 > height + OUTSIDE_TOLERANCE * height):
        reason, what, column = OUTSIDE_IMAGE, _OUTSIDE, None
    else:
        bw = x2 - x1
        bh = y2 - y1
        try:  # W*H underflows to 0 for an image of 1e-200 px
            area = bw * bh / (width * height)
            ar = bh / bw
        except (OverflowError, ZeroDivisionError):
            area = ar = math.inf
        if not (math.isfinite(area) and math.isfinite(ar) and area > 0):
            reason, what, column = DEGENERATE, _TINY, None
        elif not 1.0 / MAX_ASPECT_RATIO <= ar <= MAX_ASPECT_RATIO:
            reason, what, column = DEGENERATE, _line_text(ar), None
        else:
            return (x1 + x2) / 2.0 / width, (y1 + y2) / 2.0 / height, area, ar
    raise _box_error(0, reason, what, values, width, height, column)


_TOO_LARGE = f'image size exceeds {MAX_IMAGE_SIDE} px a side'
_TINY = 'degenerate box: its features are not finite (too small or too large)'
_OUTSIDE = f'box lies outside the image by more than {OUTSIDE_TOLERANCE:.0%} of its size'


def outside_image(x1: np.ndarray, y1: np.ndarray, x2: np.ndarray, y2: np.ndarray,
                  width: np.ndarray, height: np.ndarray) -> np.ndarray:
    """
    Mask of the boxes that overhang the image by more than OUTSIDE_TOLERANCE of its size.

    The rule's one statement for arrays: box_features raises on the first such
    box, the recording reader drops and counts them (box_features_one writes
    the same arithmetic out for one box).
    """
    tol_x = OUTSIDE_TOLERANCE * width
    tol_y = OUTSIDE_TOLERANCE * height
    with np.errstate(over='ignore'):  # an image of 1e308 px: its tolerance reaches inf
        return (x1 < -tol_x) | (y1 < -tol_y) | (x2 > width + tol_x) | (y2 > height + tol_y)


def _line_text(ar):
    return (f'degenerate box: aspect ratio {ar:g} is outside {1.0 / MAX_ASPECT_RATIO:g}..'
            f'{MAX_ASPECT_RATIO:g} (a line, not a box)')


def _not_numbers(what, values, reason, row):
    return InputError(f'{what} must be real numbers, got ' + ', '.join(map(_shown, values)),
                      row=row, reason=reason)


def _shown(value):
    try:
        return f'{value!r:.40}'
    except ValueError:  # holds an int of more than 4300 digits
        return f'a {type(value).__name__} too long to show'


def _box_error(row, reason, what, box, width, height, column):
    return InputError(f'{what} (box x1={box[0]:g} y1={box[1]:g} x2={box[2]:g} y2={box[3]:g}, '
                      f'image {width:g}x{height:g})', row=row, column=column, reason=reason)


def model_inputs(features: ArrayLike) -> np.ndarray:
    """Take the (..., 3) model inputs (c_x, area, aspect_ratio) of (..., 4) feature rows."""
    return np.asarray(features)[..., MODEL_COLUMNS]


def validate_features(X: ArrayLike) -> np.ndarray:
    """
    Check an (N, 3) array of model inputs (c_x, area, aspect_ratio).

    Returns it as a float array; raises InputError naming the first bad row
    and column (in `.row` and `.column`).
    """
    X = np.asarray(X, dtype=float)
    if X.ndim == 1 and X.shape[0] == 3:
        X = X.reshape(1, 3)
    if X.ndim != 2 or X.shape[1] != 3:
        raise InputError(f'features must have shape (N, 3) (c_x, area, aspect_ratio), '
                         f'got {np.shape(X)}')
    for j, name in enumerate(MODEL_INPUTS):
        col = X[:, j]
        bad = ~np.isfinite(col)
        what = 'is not finite'
        if not bad.any() and name in ('area', 'aspect_ratio'):
            bad = col <= 0
            what = 'must be positive'
        if bad.any():
            row = _first_bad(bad)
            raise InputError(f'{name} {what} (value {col[row]!r})', row=row, column=name)
    return X


def validate_training_set(X: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(X, y) checked for fitting: valid features, one finite label per row, >= 2 rows."""
    X = validate_features(X)
    y = np.asarray(y, dtype=float).reshape(-1)
    if len(y) != len(X):
        raise InputError(f'{len(X)} feature rows but {len(y)} labels')
    bad = ~(np.abs(y) <= MAX_ABS_LABEL_DEG)
    if bad.any():
        row = _first_bad(bad)
        raise InputError(f'yaw_deg must be a bearing in -{MAX_ABS_LABEL_DEG:g}..'
                         f'{MAX_ABS_LABEL_DEG:g} degrees (value {float(y[row])!r})',
                         row=row, column='yaw_deg')
    if len(X) < 2:
        raise InputError(f'need at least 2 training rows, got {len(X)}')
    return X, y
