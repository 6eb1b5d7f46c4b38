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

"""The paper's seeded 70/30 split rule (docs/conventions.md, numerical choices)."""

from fractions import Fraction
import math

import numpy as np


def n_train_for(n: int, train_frac: float = 0.7) -> int:
    """floor(train_frac * n), exact for decimal fractions."""
    if not 0.0 < train_frac < 1.0:
        raise ValueError(f'train fraction must be in (0, 1), got {train_frac}')
    return math.floor(Fraction(str(train_frac)) * n)


def split_indices(n: int, seed: int, train_frac: float = 0.7) -> tuple[np.ndarray, np.ndarray]:
    """(train_idx, test_idx): disjoint, covering range(n), sizes floor(0.7n), n - floor(0.7n)."""
    perm = np.random.default_rng(seed).permutation(n)
    k = n_train_for(n, train_frac)
    return perm[:k], perm[k:]
