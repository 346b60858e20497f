"""Cells per second of the Smith-Waterman kernels on two 10 000-sample angle sequences.

The sequences are the (tangent, normal) angle sequences of two seeded random smooth curves 10 m
long sampled every millimetre, with a shared 1 m primitive (rotated in the second). Figures, each
the median of REPEATS runs after a warm-up (numba JIT, cached): the gap-free kernel (the paper's
variant) and the gapped kernel (linear gap cost), in float64 and float32, beside plain numpy
references measured in the same run (gap-free: all diagonals advanced together, one row at a time;
gapped: the same row sweep, the horizontal gap chain as a running maximum,
max_k<=j (T[k] + g k) - g j). The best scores are checked against the references. Ends with one
JSON line.
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from learning import alignment_kernels as kernels
from learning.alignment import PARALLEL_CHUNKS, angle_sequence, scaled_features

LENGTH = 10_000  # samples per sequence
STEP_M = 1e-3
GAP = 1.0
REPEATS = 5


def _curve(rng: np.random.Generator, n: int) -> np.ndarray:
    noise = gaussian_filter1d(rng.normal(0.0, 1.0, (n, 3)), 50, axis=0)
    noise /= noise.std()
    tangent = rng.normal(0.0, 1.0, 3) / 3 + 3.0 * noise
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    return np.cumsum(tangent * 2e-4, axis=0)


def _chain(parts: list[np.ndarray]) -> np.ndarray:
    out = [parts[0]]
    for part in parts[1:]:
        out.append(part - part[0] + out[-1][-1])
    return np.concatenate(out)


def _sequences() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    prim = _curve(rng, 5000) @ Rotation.random(random_state=1).as_matrix().T
    a = _chain([_curve(rng, 20000), prim, _curve(rng, 26000)])
    b = _chain([_curve(rng, 30000), prim, _curve(rng, 16000)])
    x = scaled_features(angle_sequence(a, step_m=STEP_M))[:, :LENGTH]
    y = scaled_features(angle_sequence(b, step_m=STEP_M))[:, :LENGTH]
    return np.ascontiguousarray(x), np.ascontiguousarray(y)


def numpy_gap_free(x: np.ndarray, y: np.ndarray) -> float:
    """Best diagonal-run score, numpy row sweep (all diagonals at once)."""
    h = np.zeros(y.shape[1] + 1)
    best = 0.0
    for i in range(x.shape[1]):
        s = 1.0 - (x[0, i] - y[0]) ** 2 - (x[1, i] - y[1]) ** 2
        row = np.empty_like(h)
        row[0] = 0.0
        np.maximum(np.add(h[:-1], s, out=row[1:]), 0.0, out=row[1:])
        h = row
        best = max(best, float(row.max()))
    return best


def numpy_gapped(x: np.ndarray, y: np.ndarray, gap: float) -> float:
    """Best gapped local score, numpy row sweep with the horizontal chain as a running max."""
    m = y.shape[1]
    ramp = gap * np.arange(m + 1)
    h = np.zeros(m + 1)
    best = 0.0
    for i in range(x.shape[1]):
        s = 1.0 - (x[0, i] - y[0]) ** 2 - (x[1, i] - y[1]) ** 2
        t = np.empty(m + 1)
        t[0] = 0.0
        np.maximum(np.maximum(h[:-1] + s, h[1:] - gap), 0.0, out=t[1:])
        h = np.maximum.accumulate(t + ramp) - ramp
        best = max(best, float(h.max()))
    return best


def _time(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    times = []
    out: object = None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def main() -> None:
    x, y = _sequences()
    cells = float(x.shape[1] * y.shape[1])
    print(f"sequences {x.shape[1]} x {y.shape[1]} = {cells:.2e} cells, {x.shape[0]} features")
    rates: dict[str, float] = {}
    scores: dict[str, float] = {}
    ref_t, ref_score = _time(lambda: numpy_gap_free(x, y), 1)
    rates["numpy_gap_free"] = cells / ref_t
    scores["numpy_gap_free"] = float(ref_score)  # type: ignore[arg-type]
    print(f"numpy gap-free reference: {rates['numpy_gap_free']:.2e} cells/s, best {ref_score:.4f}")
    gref_t, gref_score = _time(lambda: numpy_gapped(x, y, GAP), 1)
    rates["numpy_gapped"] = cells / gref_t
    scores["numpy_gapped"] = float(gref_score)  # type: ignore[arg-type]
    print(f"numpy gapped reference:   {rates['numpy_gapped']:.2e} cells/s, best {gref_score:.4f}")
    for dtype in (np.float64, np.float32):
        xs, ys = x.astype(dtype), y.astype(dtype)
        yrev = np.ascontiguousarray(ys[:, ::-1])
        gap = dtype(GAP)
        kernels.diagonal_runs(xs, ys, PARALLEL_CHUNKS)  # warm-up (JIT or cache load)
        kernels.gapped_best(xs, yrev, gap)
        name = np.dtype(dtype).name
        t, out = _time(lambda: kernels.diagonal_runs(xs, ys, PARALLEL_CHUNKS), REPEATS)
        rates[f"numba_gap_free_{name}"] = cells / t
        scores[f"numba_gap_free_{name}"] = out[0]  # type: ignore[index]
        print(f"numba gap-free {name}: {cells / t:.2e} cells/s, best {out[0]:.4f}")  # type: ignore[index]
        t, out = _time(lambda: kernels.gapped_best(xs, yrev, gap), REPEATS)
        rates[f"numba_gapped_{name}"] = cells / t
        scores[f"numba_gapped_{name}"] = out[0]  # type: ignore[index]
        print(f"numba gapped   {name}: {cells / t:.2e} cells/s, best {out[0]:.4f}")  # type: ignore[index]
    print(
        json.dumps(
            {
                "cells": cells,
                "units": "cells/s",
                "rates": {k: float(f"{v:.3g}") for k, v in rates.items()},
                "gap_free_vs_numpy": {
                    k: round(v / rates["numpy_gap_free"], 1)
                    for k, v in rates.items()
                    if k.startswith("numba_gap_free")
                },
                "gapped_vs_numpy": {
                    k: round(v / rates["numpy_gapped"], 1)
                    for k, v in rates.items()
                    if k.startswith("numba_gapped")
                },
                "targets": {"gap_free": 4e9, "gapped": 1e9},
                "best_scores": {k: round(v, 4) for k, v in scores.items()},
            }
        )
    )


if __name__ == "__main__":
    main()
