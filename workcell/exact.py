"""Small vector algebra whose results do not depend on the CPU.

numpy hands `a @ b`, `np.dot` and the vector `np.linalg.norm` to BLAS (OpenBLAS), which picks
its kernels for the CPU it runs on, and runs `np.sin`, `np.arctan2` and the like through loops
it picks for the CPU too (AVX-512 ones where the CPU has it). Either can change the last bit of a
result from one machine to another, and the simulation is chaotic in those bits: a scripted knot
seed that tied on one machine failed on another. So everything that feeds the physics
(teleoperation, kinematics, the scripted operators, the checks that decide a retake) computes
with these instead: products as multiplications added in index order (compiled loops,
`workcell/exact_kernels.py`), and the C library's functions (Python's `math`) element by
element: the same whichever kernels numpy and BLAS pick (tests/test_exact.py forces another
CPU's; docs/workcell.md, "Reproducible across machines"). Only for short axes and small arrays;
for large products, use numpy.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from types import ModuleType
from typing import Any

import numpy as np
import numpy.typing as npt

# Written into every recording (`settings.arithmetic_version`): 1 since these helpers; a
# recording without it was made with numpy's CPU-dependent kernels (docs/workcell.md).
ARITHMETIC_VERSION = 1


def arithmetic_version_of(settings: Mapping[str, Any]) -> int:
    """The arithmetic a recording's `settings` name (0 for one made before they named it)."""
    return int(settings.get("arithmetic_version", 0))


_LOOPS: ModuleType | None = None


def dot(a: npt.ArrayLike, b: npt.ArrayLike) -> Any:
    """`a @ b` for a (..., n) and b (n,) or (n, m), summed over n in index order.

    Vector-vector gives a scalar, matrix-vector a vector, matrix-matrix a matrix, and a stack
    of row vectors (N, n) times a matrix (n, m) gives (N, m), as `@` would.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    rows = a.reshape(-1, a.shape[-1])
    if b.ndim == 1:
        out = _loops().matmul(rows, b.reshape(-1, 1))
        return out[0, 0] if a.ndim == 1 else out.reshape(a.shape[:-1])
    return _loops().matmul(rows, b).reshape(*a.shape[:-1], b.shape[1])


def norm(v: npt.ArrayLike, axis: int = -1) -> Any:
    """Euclidean length along `axis` (a scalar for a vector), squares added in index order."""
    v = np.asarray(v, dtype=float)
    if v.ndim == 1:
        return _loops().row_norms(v.reshape(1, -1))[0]
    moved = np.moveaxis(v, axis, -1)
    return _loops().row_norms(moved.reshape(-1, moved.shape[-1])).reshape(moved.shape[:-1])


def _loops() -> ModuleType:
    """The compiled loops (`workcell/exact_kernels.py`), imported on first use."""
    global _LOOPS  # noqa: PLW0603 - a lazy import, set once
    if _LOOPS is None:
        from workcell import exact_kernels  # noqa: PLC0415 - numba only where it is used

        _LOOPS = exact_kernels
    return _LOOPS


def _each(fn: Callable[..., float], per_element: np.ufunc, *args: Any) -> Any:
    """`fn` of scalars as a float; of arrays element by element (`per_element`, the same `fn`
    as a ufunc), as a float array."""
    if all(np.ndim(a) == 0 for a in args):
        return fn(*(float(a) for a in args))
    return per_element(*args).astype(float)


# math's functions as (object) ufuncs, built once: the tremor takes a sine per tick and arm
_SIN, _COS = np.frompyfunc(math.sin, 1, 1), np.frompyfunc(math.cos, 1, 1)
_ACOS, _ATAN2 = np.frompyfunc(math.acos, 1, 1), np.frompyfunc(math.atan2, 2, 1)


def sin(x: npt.ArrayLike) -> Any:
    """Sine (x in rad), a float for a scalar, else a float array."""
    return _each(math.sin, _SIN, x)


def cos(x: npt.ArrayLike) -> Any:
    """Cosine (x in rad), a float for a scalar, else a float array."""
    return _each(math.cos, _COS, x)


def arccos(x: npt.ArrayLike) -> Any:
    """Arc cosine, rad in [0, pi]; x must lie in [-1, 1]."""
    return _each(math.acos, _ACOS, x)


def arctan2(y: npt.ArrayLike, x: npt.ArrayLike) -> Any:
    """Angle of (x, y), rad in [-pi, pi]."""
    return _each(math.atan2, _ATAN2, y, x)


def wrap_angle(a: npt.ArrayLike) -> np.ndarray:
    """Angles (rad) wrapped to [-pi, pi] by whole turns."""
    a = np.asarray(a, dtype=float)
    return a - 2 * math.pi * np.round(a / (2 * math.pi))
