"""Angle sequences and Smith-Waterman alignment (gap-free and gapped) of trajectories."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from synthetic_curves import STEP, chain, smooth_curve

from learning import alignment_kernels as kernels
from learning.alignment import AngleSequence, align, angle_sequence


def numpy_diagonal_reference(x: np.ndarray, y: np.ndarray) -> tuple[float, int, int, int]:
    """(score, end_i, end_j, length) of the best gap-free run, plain numpy row sweep."""
    s = 1.0 - sum((x[f][:, None] - y[f][None, :]) ** 2 for f in range(x.shape[0]))
    h = np.zeros((x.shape[1] + 1, y.shape[1] + 1))
    run = np.zeros_like(h, dtype=np.int64)
    for i in range(x.shape[1]):
        v = h[i, :-1] + s[i]
        h[i + 1, 1:] = np.maximum(v, 0.0)
        run[i + 1, 1:] = np.where(v > 0, run[i, :-1] + 1, 0)
    bi, bj = (int(v) for v in np.unravel_index(int(np.argmax(h)), h.shape))
    return float(h[bi, bj]), bi - 1, bj - 1, int(run[bi, bj])


def python_gapped_reference(x: np.ndarray, y: np.ndarray, gap: float) -> tuple[float, int, int]:
    s = 1.0 - sum((x[f][:, None] - y[f][None, :]) ** 2 for f in range(x.shape[0]))
    h = np.zeros((x.shape[1] + 1, y.shape[1] + 1))
    for i in range(1, x.shape[1] + 1):
        for j in range(1, y.shape[1] + 1):
            h[i, j] = max(0.0, h[i - 1, j - 1] + s[i - 1, j - 1], h[i - 1, j] - gap,
                          h[i, j - 1] - gap)  # fmt: skip
    bi, bj = (int(v) for v in np.unravel_index(int(np.argmax(h)), h.shape))
    return float(h[bi, bj]), bi - 1, bj - 1


@pytest.fixture(scope="module", autouse=True)
def warm_kernels() -> None:
    """Compile (or load from the numba cache) every kernel once for the module."""
    x = np.zeros((2, 8))
    kernels.diagonal_runs(x, x, 2)
    kernels.gapped_best(x, x, 1.0)
    kernels.gapped_traceback(x, x, 1.0, 0, 8, 0, 8)


def planted(seed: int) -> tuple[AngleSequence, AngleSequence, tuple[float, float], float]:
    """A primitive (200 mm) rotated and translated inside two unrelated random curves.

    Returns the sequences, the primitive's start in A and B (m of arc length) and its length.
    """
    rng = np.random.default_rng(seed)
    primitive = smooth_curve(rng, 1000)
    rot = Rotation.random(random_state=seed + 10).as_matrix()
    a = chain([smooth_curve(rng, 2000), primitive, smooth_curve(rng, 1500)])
    moved = primitive @ rot.T + [0.3, -0.2, 0.1]
    b = chain([smooth_curve(rng, 1500), moved, smooth_curve(rng, 2500)])
    return angle_sequence(a), angle_sequence(b), (2000 * STEP, 1500 * STEP), 999 * STEP


@pytest.mark.parametrize(("n", "m", "features"), [(150, 230, 2), (260, 90, 2), (120, 140, 3)])
def test_diagonal_kernel_matches_numpy_reference(n: int, m: int, features: int) -> None:
    rng = np.random.default_rng(n)
    x = rng.normal(0.0, 0.6, (features, n))
    y = rng.normal(0.0, 0.6, (features, m))
    if n > m:  # plant on a diagonal below the main one (i > j)
        x[:, 150:190] = y[:, 20:60]
    else:
        y[:, 100:140] = x[:, 10:50]
    got = kernels.diagonal_runs(x, y, 4)
    want = numpy_diagonal_reference(x, y)
    assert got[0] == pytest.approx(want[0], abs=1e-9)
    assert tuple(int(v) for v in got[1:]) == want[1:]


@pytest.mark.parametrize(("n", "m"), [(70, 90), (600, 40)])
def test_gapped_kernel_matches_reference(n: int, m: int) -> None:
    rng = np.random.default_rng(m)
    x = rng.normal(0.0, 0.5, (2, n))
    y = rng.normal(0.0, 0.5, (2, m))
    y[:, 5:35] = np.delete(x[:, 20:52], [7, 19], axis=1)  # two deletions
    score, i, j = kernels.gapped_best(x, np.ascontiguousarray(y[:, ::-1]), 0.5)
    want = python_gapped_reference(x, y, 0.5)
    assert score == pytest.approx(want[0], abs=1e-9)
    assert (i, j) == want[1:]


def test_float32_kernels_drift_little() -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(0.0, 0.3, (2, 3000))
    y = rng.normal(0.0, 0.3, (2, 2000))
    y[:, 500:900] = x[:, 1000:1400]
    s64 = kernels.diagonal_runs(x, y, 4)
    s32 = kernels.diagonal_runs(x.astype(np.float32), y.astype(np.float32), 4)
    assert s32[0] == pytest.approx(s64[0], rel=1e-5)
    assert s32[1:] == s64[1:]


def test_sequence_is_rotation_and_translation_invariant() -> None:
    rng = np.random.default_rng(4)
    curve = smooth_curve(rng, 1500)
    rot = Rotation.random(random_state=4).as_matrix()
    a = angle_sequence(curve)
    b = angle_sequence(curve @ rot.T + 5.0)
    assert a.names == ("tangent_rad", "normal_rad")
    np.testing.assert_allclose(b.features, a.features, atol=1e-9)
    assert a.features.shape[1] == a.s.size - 1
    np.testing.assert_allclose(np.diff(a.s), np.diff(a.s)[0], rtol=1e-9)


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("gapped", [False, True])
def test_planted_primitive_is_found_in_both(seed: int, gapped: bool) -> None:
    a, b, (start_a, start_b), length = planted(seed)
    best = align(a, b, k=1, gapped=gapped)[0]
    pairs = best.sample_pairs()
    s_a, s_b = a.s[pairs[:, 0]], b.s[pairs[:, 1]]
    # inside the primitive in both (1 mm of slack at its ends), at the same place in it
    assert s_a.min() >= start_a - 1e-3 and s_a.max() <= start_a + length + 1e-3
    assert s_b.min() >= start_b - 1e-3 and s_b.max() <= start_b + length + 1e-3
    # within one sample step (the grids start at different phases of the primitive)
    np.testing.assert_allclose(s_a - start_a, s_b - start_b, atol=3e-3 if gapped else 1.5e-3)
    assert s_a.max() - s_a.min() >= 0.75 * length


def test_top_k_matches_are_disjoint_in_both_sequences() -> None:
    a, b, _, _ = planted(1)
    for gapped in (False, True):
        found = align(a, b, k=4, gapped=gapped, min_score=0.0)
        assert len(found) == 4
        assert [m.score for m in found] == sorted((m.score for m in found), reverse=True)
        for side in ("a", "b"):
            spans = sorted(
                (
                    getattr(m, f"start_{side}"),
                    getattr(m, f"start_{side}") + getattr(m, f"length_{side}"),
                )
                for m in found
            )
            assert all(prev[1] <= nxt[0] for prev, nxt in zip(spans, spans[1:]))


def test_gapped_variant_matches_a_rescaled_primitive() -> None:
    """The same motion 15 % larger: more samples in B; the gapped variant bridges them."""
    rng = np.random.default_rng(7)
    primitive = smooth_curve(rng, 1000, sigma=20.0)
    a = angle_sequence(chain([smooth_curve(rng, 1500), primitive, smooth_curve(rng, 1500)]))
    b = angle_sequence(chain([smooth_curve(rng, 1500), 1.15 * primitive, smooth_curve(rng, 1500)]))
    plain = align(a, b, k=1)[0]
    gapped = align(a, b, k=1, gapped=True)[0]
    assert gapped.length_b > gapped.length_a  # B's copy is longer
    assert gapped.length_a >= 1.5 * plain.length_a
    pairs = gapped.sample_pairs()
    assert a.s[pairs[0, 0]] >= 0.3 - 2e-3 and a.s[pairs[-1, 0]] <= 0.5 + 2e-3
