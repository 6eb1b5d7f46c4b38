"""The paper's split rule (docs/conventions.md, numerical choices).

Shuffle indices with numpy's seeded default generator
(`numpy.random.default_rng(seed).permutation(n)`); the first floor(0.7 N)
are train, the rest test. The floor is taken exactly on the decimal value of
the fraction (0.7 * 10 is 7, not 6.999...).
"""

import math
from fractions import Fraction

import numpy as np


def n_train_for(n, train_frac=0.7):
    """floor(train_frac * n), exact for decimal fractions."""
    if not 0.0 < train_frac < 1.0:
        raise ValueError(f'train fraction must be in (0, 1), got {train_frac}')
    return math.floor(Fraction(str(train_frac)) * n)


def split_indices(n, seed, train_frac=0.7):
    """(train_idx, test_idx): disjoint, covering range(n), sizes floor(0.7n), n - floor(0.7n)."""
    perm = np.random.default_rng(seed).permutation(n)
    k = n_train_for(n, train_frac)
    return perm[:k], perm[k:]
