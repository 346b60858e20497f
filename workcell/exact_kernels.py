"""numba loops behind `workcell/exact.py`: sums of products in index order, no fastmath.

Without fastmath, LLVM neither reorders the additions nor fuses a multiplication and an
addition into one FMA, so these round exactly as the element-wise numpy expressions they
replace, on any CPU. Loaded on first use, so that commands which never step a simulation do
not import numba.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """(n, k) @ (k, m), each entry a[i, 0] b[0, j] + a[i, 1] b[1, j] + ... in that order."""
    n, k = a.shape
    m = b.shape[1]
    out = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            s = a[i, 0] * b[0, j]
            for p in range(1, k):
                s += a[i, p] * b[p, j]
            out[i, j] = s
    return out


@njit(cache=True)
def row_norms(v: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """(n, k) -> (n,) Euclidean lengths of the rows, squares added in index order."""
    n, k = v.shape
    out = np.empty(n)
    for i in range(n):
        s = v[i, 0] * v[i, 0]
        for p in range(1, k):
            s += v[i, p] * v[i, p]
        out[i] = math.sqrt(s)
    return out
