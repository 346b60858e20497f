"""Speed of the low-level learning stage on a 60 s two-arm trajectory at 500 Hz.

The trajectory is synthetic and seeded (smooth multi-sine motion of a few centimetres, 0.2 mm of
10 Hz tremor, forces with contact stretches, orientations turning about a drifting axis), so the
bench needs no recording. Figures: the vectorized pipeline (learning.pipeline.arm_low_level for
both arms: smoothing, orientation curve, arc-length resampling, spline, frames at every sample,
both chain codes, Fourier descriptors of POS, ORI and FORCE, window features), and a plain-Python
reference loop computing the same per-sample and per-step results (moving averages, arc length,
resampling, curvature and torsion, voxel path, Freeman codes, Fourier sums, window means) with
the same scipy spline, checked against the pipeline. Ends with one JSON line.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np

from learning.fourier import elliptic_fourier
from learning.pipeline import ArmLowLevel, arm_low_level
from learning.preprocess import FORCE_WINDOW, POSITION_WINDOW
from learning.representation import CONTROL_EVERY, MIN_CONTROL

RATE_HZ = 500.0
DURATION_S = 60.0


def _arm(rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    t = np.arange(0.0, DURATION_S, 1.0 / RATE_HZ)
    pos = np.zeros((t.size, 3))
    for k in range(3):
        for f in (0.05, 0.13, 0.31, 0.7):
            pos[:, k] += 0.01 * rng.uniform(0.3, 1) * np.sin(2 * np.pi * f * t + rng.uniform(0, 6))
    pos += 0.0002 * np.sin(2 * np.pi * 10.0 * t + rng.uniform(0, 6, 3)[None, :].T).T
    contact = (np.sin(2 * np.pi * 0.07 * t) > 0.3).astype(float)
    force = contact[:, None] * (0.5 + 0.3 * np.sin(2 * np.pi * 0.4 * t))[:, None] * [1, 0.5, 0.2]
    force += 0.02 * rng.standard_normal(force.shape)
    angle = 0.8 * np.sin(2 * np.pi * 0.1 * t)
    axis = np.column_stack([np.ones_like(t), 0.3 * np.sin(0.2 * t), 0.2 * np.cos(0.3 * t)])
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    quat = np.column_stack([np.cos(angle / 2), np.sin(angle / 2)[:, None] * axis])
    return t, pos, quat, force


def _moving_average_loop(x: np.ndarray, window: int) -> list[list[float]]:
    n, half = len(x), window // 2
    out = []
    for i in range(n):
        row = []
        for k in range(x.shape[1]):
            acc = 0.0
            for j in range(i - half, i + half + 1):
                if j < 0:
                    v = 2 * x[0, k] - x[-j, k]
                elif j >= n:
                    v = 2 * x[n - 1, k] - x[2 * (n - 1) - j, k]
                else:
                    v = x[j, k]
                w = 0.5 if window % 2 == 0 and abs(j - i) == half else 1.0
                acc += w * v
            row.append(acc / window)
        out.append(row)
    return out


def _reference(t: np.ndarray, pos: np.ndarray, force: np.ndarray, res: ArmLowLevel) -> dict:
    """Plain-Python loops for the same results as the pipeline's (reusing its spline)."""
    smooth = _moving_average_loop(pos, POSITION_WINDOW)
    fsmooth = _moving_average_loop(force, FORCE_WINDOW)
    s = [0.0]
    for i in range(1, len(smooth)):
        s.append(s[-1] + math.dist(smooth[i], smooth[i - 1]))
    count = max(MIN_CONTROL, len(smooth) // CONTROL_EVERY)
    control, j = [], 0
    for m in range(count):
        target = s[-1] * m / (count - 1)
        while j < len(s) - 2 and s[j + 1] < target:
            j += 1
        f = (target - s[j]) / (s[j + 1] - s[j]) if s[j + 1] > s[j] else 0.0
        control.append([smooth[j][k] + f * (smooth[j + 1][k] - smooth[j][k]) for k in range(3)])
    spline = res.position.spline  # same scipy spline; evaluated point by point below
    c, x = spline.c, spline.x
    curvature = []
    for si in s:
        u = x[0] + si * (x[-1] - x[0]) / s[-1]
        i = min(max(int(np.searchsorted(x, u, side="right")) - 1, 0), len(x) - 2)
        h = u - x[i]
        d1 = [3 * c[0, i, k] * h * h + 2 * c[1, i, k] * h + c[2, i, k] for k in range(3)]
        d2 = [6 * c[0, i, k] * h + 2 * c[1, i, k] for k in range(3)]
        cr = [
            d1[1] * d2[2] - d1[2] * d2[1],
            d1[2] * d2[0] - d1[0] * d2[2],
            d1[0] * d2[1] - d1[1] * d2[0],
        ]
        curvature.append(math.hypot(*cr) / math.hypot(*d1) ** 3)
    lat = res.position.lattice
    span = x[-1] - x[0]
    n = int(math.ceil(span / (lat.cell * 0.5))) + 1
    cells: list[tuple[int, ...]] = []
    for p in spline(np.linspace(x[0], x[-1], n)).tolist():
        v = tuple(
            min(
                max(math.floor((p[k] - lat.centre[k]) / lat.cell + lat.cells / 2), 0), lat.cells - 1
            )
            for k in range(3)
        )
        if not cells or cells[-1] != v:
            if len(cells) >= 2 and cells[-2] == v:
                cells.pop()
            else:
                cells.append(v)
    freeman = []
    for a, b in zip(cells, cells[1:], strict=False):
        idx = (b[0] - a[0] + 1) * 9 + (b[1] - a[1] + 1) * 3 + (b[2] - a[2] + 1)
        freeman.append(idx - (idx > 13))
    contour = cells + cells[-2::-1]
    seg = [(contour[i], contour[i + 1]) for i in range(len(contour) - 1)]
    period = sum(math.dist(a, b) for a, b in seg)
    a1 = [0.0, 0.0, 0.0]
    tt = 0.0
    for a, b in seg:
        dt = math.dist(a, b)
        for k in range(3):
            a1[k] += (
                (b[k] - a[k])
                / dt
                * (math.cos(2 * math.pi * (tt + dt) / period) - math.cos(2 * math.pi * tt / period))
            )
        tt += dt
    a1 = [v * period / (2 * math.pi**2) for v in a1]
    fmag = [math.hypot(*f) for f in fsmooth]
    means = []
    for start in range(0, len(t) - 128 + 1, 64):
        means.append(sum(fmag[start : start + 128]) / 128)
    return {
        "smooth": smooth,
        "control": control,
        "curvature": curvature,
        "freeman": freeman,
        "a1": a1,
        "force": means,
    }


def main() -> None:
    rng = np.random.default_rng(0)
    arms = [_arm(rng) for _ in range(2)]
    print(f"{len(arms)} arms x {arms[0][0].size} samples ({DURATION_S:.0f} s at {RATE_HZ:.0f} Hz)")
    arm_low_level(*arms[0])  # warm-up: imports, caches
    runs = []
    for _ in range(5):
        start = time.perf_counter()
        results = [arm_low_level(*a) for a in arms]
        runs.append(time.perf_counter() - start)
    fast = float(np.median(runs))
    print(f"vectorized pipeline, both arms: median {fast * 1e3:.0f} ms of 5 runs")
    start = time.perf_counter()
    refs = [_reference(a[0], a[1], a[3], r) for a, r in zip(arms, results, strict=True)]
    slow = time.perf_counter() - start
    print(f"plain-Python reference loop, both arms: {slow:.1f} s")
    worst = 0.0
    for ref, res in zip(refs, results, strict=True):
        np.testing.assert_allclose(ref["smooth"], res.positions, atol=1e-12)
        np.testing.assert_allclose(ref["control"], res.position.control_points, atol=1e-12)
        kappa = res.position.sample_frames.curvature
        np.testing.assert_allclose(ref["curvature"], kappa, rtol=1e-6, atol=1e-9)
        np.testing.assert_array_equal(ref["freeman"], res.position.freeman)
        efd = elliptic_fourier(res.position.path, 1, closed=False)
        np.testing.assert_allclose(ref["a1"], efd.a[0], atol=1e-9)
        np.testing.assert_allclose(ref["force"], res.features.values[:, 3], atol=1e-12)
        worst = max(
            worst, float(np.max(np.abs(np.asarray(ref["curvature"]) - kappa) / kappa.max()))
        )
    print(f"results agree (largest curvature difference {worst:.1e} of the maximum)")
    shapes = [r.features.values.shape for r in results]
    print(
        json.dumps(
            {
                "samples_per_arm": int(arms[0][0].size),
                "pipeline_two_arms_s": round(fast, 4),
                "reference_loop_two_arms_s": round(slow, 2),
                "speedup_vs_reference": round(slow / fast, 1),
                "target_s": 0.5,
                "chain_code_steps": [int(r.position.freeman.size) for r in results],
                "feature_matrix_shape": list(shapes[0]),
            }
        )
    )


if __name__ == "__main__":
    main()
