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

"""The paper's membership functions (sections 3.4, 3.6), piecewise to the last bit."""

import numpy as np
from numpy.typing import ArrayLike

EPS = 1e-9


def triangle(x: ArrayLike, a: float, b: float, c: float) -> np.ndarray:
    """max(0, min((x-a)/(b-a+eps), (c-x)/(c-b+eps)))."""
    x = np.asarray(x, dtype=float)
    return np.maximum(0.0, np.minimum((x - a) / (b - a + EPS), (c - x) / (c - b + EPS)))


def left_shoulder(x: ArrayLike, lo: float, mid: float) -> np.ndarray:
    """1 for x <= lo, (mid-x)/(mid-lo+eps) on (lo, mid), 0 for x >= mid."""
    x = np.asarray(x, dtype=float)
    return np.where(x <= lo, 1.0, np.where(x >= mid, 0.0, (mid - x) / (mid - lo + EPS)))


def right_shoulder(x: ArrayLike, mid: float, hi: float) -> np.ndarray:
    """0 for x <= mid, (x-mid)/(hi-mid+eps) on (mid, hi), 1 for x >= hi."""
    x = np.asarray(x, dtype=float)
    return np.where(x <= mid, 0.0, np.where(x >= hi, 1.0, (x - mid) / (hi - mid + EPS)))


def three_terms(x: ArrayLike, lo: float, mid: float, hi: float) -> np.ndarray:
    """
    Return the shoulder-triangle-shoulder partition: (3, ...) memberships of x.

    Terms come first, (low, centre, high), e.g. (Left, Center, Right), so that
    the sample axis stays the fast one in the models' broadcasting. The
    shoulders are computed as where(x <= lo, 1, max(slope, 0)), which is the
    same number as left_shoulder()/right_shoulder() in fewer passes.
    """
    x = np.asarray(x, dtype=float)
    out = np.empty((3,) + x.shape)
    left = (mid - x) / (mid - lo + EPS)
    np.maximum(left, 0.0, out=left)
    out[0] = np.where(x <= lo, 1.0, left)
    out[1] = triangle(x, lo, mid, hi)
    right = (x - mid) / (hi - mid + EPS)
    np.maximum(right, 0.0, out=right)
    out[2] = np.where(x >= hi, 1.0, right)
    return out


def three_terms_one(x: float, lo: float, mid: float,
                    hi: float) -> tuple[float, float, float]:
    """
    three_terms for one float, in plain Python (the live node's fast path).

    Same operations in the same order as the array version, so the values are
    bit-identical.
    """
    if x <= lo:
        left = 1.0
    elif x >= mid:
        left = 0.0
    else:
        left = (mid - x) / (mid - lo + EPS)
    centre = max(0.0, min((x - lo) / (mid - lo + EPS), (hi - x) / (hi - mid + EPS)))
    if x <= mid:
        right = 0.0
    elif x >= hi:
        right = 1.0
    else:
        right = (x - mid) / (hi - mid + EPS)
    return left, centre, right
