"""Local alignment of two trajectories by their coordinate-free angle sequences (Smith-Waterman).

The sequence (docs/learning-alignment.md): the curve is resampled equidistantly in arc length
(`step_m` apart), a natural spline goes through those samples (learning.splines) and, between
successive samples, the angle between the tangents and the angle between the (sign-continuous)
normals of the Frenet trihedron are the two features. Both are invariant to rotation and
translation. Optional channels: the rotation angle between successive tool orientations and the
force magnitude.

Similarity of feature vectors u, v (the paper's, with channel weights w, all 1 by default):
`s = 1 - 25 * sum_c w_c (u_c - v_c)^2`. The paper's alignment keeps to diagonal runs (no
insertions or deletions); `gapped=True` is Smith-Waterman with a linear gap cost instead.

Non-overlapping matches: once a match is taken, its feature ranges in both sequences (a-range
and b-range) are excluded, and later matches must lie outside both; the k matches are therefore
disjoint in A and disjoint in B. Feature i lies between samples i and i + 1, so consecutive
matches may share one end sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from learning import alignment_kernels as kernels
from learning.exceptions import LearningError
from learning.orientation import continuous_quaternions
from learning.preprocess import arc_length, as_samples, resample_arc_length
from learning.splines import fit_spline, frames

SIMILARITY_SCALE = 25.0  # the paper's factor in s = -25((n1 - n2)^2 + (t1 - t2)^2) + 1
DEFAULT_STEP_M = 1e-3  # m between equidistant samples
DEFAULT_CONTROL_M = 2e-3  # m between the spline's control points (smooths below this scale)
DEFAULT_GAP = 1.0  # score lost per inserted or deleted sample (gapped variant)
DEFAULT_MIN_SCORE = 5.0  # matches scoring less are not reported
# Channel weights w_c of s = 1 - 25 sum_c w_c (u_c - v_c)^2; angles in radians (w = 1 is the
# paper's similarity; w = (180 / pi)^2 would compare degrees). Force magnitudes in newtons.
DEFAULT_WEIGHTS = {"tangent_rad": 1.0, "normal_rad": 1.0, "orientation_rad": 1.0, "force_n": 1.0}
PARALLEL_CHUNKS = 16  # prange iterations of the gap-free kernel (bands dealt round-robin)


class AlignmentError(LearningError):
    """Alignment inputs are unusable: bad step, too short a curve, mismatched channels."""


@dataclass(frozen=True)
class AngleSequence:
    """Coordinate-free features of one trajectory at M equidistant samples.

    Attributes:
        features: (C, M - 1) feature c between samples i and i + 1 (radians, newtons).
        names: (C,) channel names, e.g. "tangent_rad", "normal_rad".
        s: (M,) arc length of the samples, m.
        points: (M, 3) the equidistant samples, m.
        t: (M,) time of each sample in the input's clock, s (None if no times were given).
    """

    features: np.ndarray
    names: tuple[str, ...]
    s: np.ndarray
    points: np.ndarray
    t: np.ndarray | None


@dataclass(frozen=True)
class Match:
    """One local alignment of sequence A's features with sequence B's.

    Attributes:
        start_a, start_b: first matched feature index in A and B.
        length_a, length_b: matched features in A and B (equal for the gap-free variant).
        score: alignment score (sum of similarities minus gap costs).
        pairs: (K, 2) matched feature indices (i in A, j in B), increasing.
    """

    start_a: int
    start_b: int
    length_a: int
    length_b: int
    score: float
    pairs: np.ndarray

    def sample_pairs(self) -> np.ndarray:
        """(K + 1, 2) matched *sample* indices: each feature pair's start, then the last end."""
        last = self.pairs[-1:] + 1
        return np.concatenate([self.pairs, last])


def _angles(u: np.ndarray) -> np.ndarray:
    """(M - 1,) angle between successive unit vectors (M, 3), radians, accurate near 0."""
    cross = np.linalg.norm(np.cross(u[:-1], u[1:]), axis=1)
    return np.arctan2(cross, np.sum(u[:-1] * u[1:], axis=1))


def angle_sequence(
    points: npt.ArrayLike,
    *,
    step_m: float = DEFAULT_STEP_M,
    control_m: float = DEFAULT_CONTROL_M,
    t: npt.ArrayLike | None = None,
    wxyz: npt.ArrayLike | None = None,
    forces: npt.ArrayLike | None = None,
) -> AngleSequence:
    """The angle sequence of a trajectory (see the module docstring).

    Args:
        points: (N, 3) positions, m (smooth tremor first: learning.preprocess).
        step_m: arc length between equidistant samples, m; the same for curves to be compared.
        control_m: arc length between the spline's control points, m (>= step_m).
        t: (N,) sample times, s; mapped to the equidistant samples along the arc length.
        wxyz: (N, 4) tool orientations; adds "orientation_rad", the rotation angle between
            successive samples' orientations.
        forces: (N, 3) forces, N; adds "force_n", the force magnitude between successive samples.

    Raises:
        AlignmentError: a step <= 0 or a curve shorter than 3 steps.
    """
    arr = as_samples(points, min_samples=3, name="points")
    if not step_m > 0:
        raise AlignmentError(f"step_m must be > 0, got {step_m}")
    if not control_m >= step_m:
        raise AlignmentError(f"control_m {control_m} must be >= step_m {step_m}")
    s_in = arc_length(arr)
    count = int(np.floor(s_in[-1] / step_m)) + 1
    if count < 4:
        raise AlignmentError(f"curve of {s_in[-1]:.3g} m is shorter than 3 steps of {step_m} m")
    # The spline goes through control points control_m apart (sampling the input polyline
    # itself at step_m would put its corners into the angles); it is sampled step_m apart in its
    # own arc length (the speed integrated on a grid 8 times finer than the samples).
    _, control = resample_arc_length(arr, max(4, int(np.ceil(s_in[-1] / control_m)) + 1))
    spline = fit_spline(control)
    fine = np.linspace(spline.x[0], spline.x[-1], 8 * count + 1)
    speed = np.linalg.norm(spline(fine, 1), axis=1)
    s_fine = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(fine))])
    s_spline = np.arange(int(np.floor(s_fine[-1] / step_m)) + 1) * step_m
    if s_spline.size < 4:
        raise AlignmentError(f"curve of {s_fine[-1]:.3g} m is shorter than 3 steps of {step_m} m")
    fr = frames(spline, np.interp(s_spline, s_fine, fine))
    samples = fr.points
    s_new = s_spline * (s_in[-1] / s_fine[-1])  # on the input polyline's arc length (for times)
    keep = np.concatenate([[True], np.diff(s_in) > 0])
    feats = [_angles(fr.tangent), _angles(fr.normal)]
    names = ["tangent_rad", "normal_rad"]
    source = np.interp(s_new, s_in[keep], np.flatnonzero(keep).astype(np.float64))
    mid = 0.5 * (source[:-1] + source[1:])
    if wxyz is not None:
        q = continuous_quaternions(wxyz)
        if q.shape[0] != arr.shape[0]:
            raise AlignmentError(f"wxyz has {q.shape[0]} rows, points {arr.shape[0]}")
        qs = q[np.rint(source).astype(np.int64)]  # nearest input sample's orientation
        qs = qs / np.linalg.norm(qs, axis=1)[:, None]
        dots = np.abs(np.sum(qs[:-1] * qs[1:], axis=1))
        feats.append(2.0 * np.arccos(np.clip(dots, 0.0, 1.0)))
        names.append("orientation_rad")
    if forces is not None:
        f = as_samples(forces, name="forces")
        if f.shape != arr.shape:
            raise AlignmentError(f"forces have shape {f.shape}, points {arr.shape}")
        mag = np.linalg.norm(f, axis=1)
        feats.append(np.interp(mid, np.arange(mag.size), mag))
        names.append("force_n")
    times = None
    if t is not None:
        tt = np.asarray(t, dtype=np.float64)
        if tt.shape != (arr.shape[0],):
            raise AlignmentError(f"t has shape {tt.shape}, expected ({arr.shape[0]},)")
        times = np.interp(source, np.arange(tt.size), tt)
    return AngleSequence(np.array(feats), tuple(names), s_new, samples, times)


def scaled_features(
    seq: AngleSequence, weights: dict[str, float] | None = None, *, dtype: type = np.float64
) -> np.ndarray:
    """(C, M - 1) features times sqrt(25 w_c): the kernels' similarity is then 1 - sum diff^2."""
    w = DEFAULT_WEIGHTS | (weights or {})
    unknown = set(weights or {}) - set(DEFAULT_WEIGHTS)
    if unknown:
        raise AlignmentError(f"unknown channel weights {sorted(unknown)}")
    factors = np.array([np.sqrt(SIMILARITY_SCALE * w[name]) for name in seq.names])
    return np.ascontiguousarray(seq.features * factors[:, None], dtype=dtype)


def best_run(x: np.ndarray, y: np.ndarray) -> Match | None:
    """Best gap-free run of scaled features x (C, n) against y (C, m), or None if none > 0."""
    score, end_i, end_j, length = kernels.diagonal_runs(x, y, PARALLEL_CHUNKS)
    if length <= 0:
        return None
    i0 = int(end_i) - int(length) + 1
    j0 = int(end_j) - int(length) + 1
    k = np.arange(int(length))
    return Match(i0, j0, int(length), int(length), score, np.column_stack([i0 + k, j0 + k]))


def best_gapped(x: np.ndarray, y: np.ndarray, gap: float) -> Match | None:
    """Best gapped local alignment of scaled features x (C, n) and y (C, m), or None."""
    score, end_i, end_j = kernels.gapped_best(x, np.ascontiguousarray(y[:, ::-1]), gap)
    if end_i < 0:
        return None
    # The same alignment read backwards from its end finds its start (ties aside).
    xr = np.ascontiguousarray(x[:, end_i::-1])
    _, back_i, back_j = kernels.gapped_best(xr, np.ascontiguousarray(y[:, : end_j + 1]), gap)
    i0, j0 = end_i - back_i, end_j - back_j
    pairs, _ = kernels.gapped_traceback(x, y, gap, i0, end_i + 1, j0, end_j + 1)
    if pairs.shape[0] == 0:
        return None
    return Match(
        int(pairs[0, 0]),
        int(pairs[0, 1]),
        int(pairs[-1, 0] - pairs[0, 0] + 1),
        int(pairs[-1, 1] - pairs[0, 1] + 1),
        float(score),
        pairs,
    )


def _minus(lo: int, hi: int, cut_lo: int, cut_hi: int) -> list[tuple[int, int]]:
    """[lo, hi) without [cut_lo, cut_hi), as a list of non-empty intervals."""
    if cut_hi <= lo or cut_lo >= hi:
        return [(lo, hi)]
    return [(a, b) for a, b in ((lo, cut_lo), (cut_hi, hi)) if b > a]


def align(
    a: AngleSequence,
    b: AngleSequence,
    *,
    k: int = 1,
    gapped: bool = False,
    gap: float = DEFAULT_GAP,
    weights: dict[str, float] | None = None,
    min_score: float = DEFAULT_MIN_SCORE,
    dtype: type = np.float64,
) -> list[Match]:
    """The best k non-overlapping local alignments of A and B, best first.

    Args:
        a, b: angle sequences with the same channels (and the same step).
        k: matches wanted (fewer are returned if nothing else scores >= min_score).
        gapped: allow insertions and deletions (linear gap cost `gap`).
        weights: channel weights, defaults DEFAULT_WEIGHTS.
        min_score: matches below it are not reported.
        dtype: np.float64 or np.float32 for the kernels (float32: faster, scores drift ~1e-6).

    Returns:
        Matches in A's and B's feature indices, each disjoint in A and in B from the others.
    """
    if a.names != b.names:
        raise AlignmentError(f"channels differ: {a.names} and {b.names}")
    if k < 1:
        raise AlignmentError(f"k must be >= 1, got {k}")
    if gapped and not gap > 0:
        raise AlignmentError(f"gap must be > 0, got {gap}")
    x = scaled_features(a, weights, dtype=dtype)
    y = scaled_features(b, weights, dtype=dtype)

    def solve(a0: int, a1: int, b0: int, b1: int) -> Match | None:
        xs = np.ascontiguousarray(x[:, a0:a1])
        ys = np.ascontiguousarray(y[:, b0:b1])
        found = best_gapped(xs, ys, gap) if gapped else best_run(xs, ys)
        if found is None:
            return None
        pairs = found.pairs + np.array([a0, b0])
        return Match(
            found.start_a + a0, found.start_b + b0, found.length_a, found.length_b,
            found.score, pairs,
        )  # fmt: skip

    # Free rectangles of the score matrix with their best match (recomputed only when split).
    rects = [((0, x.shape[1], 0, y.shape[1]), solve(0, x.shape[1], 0, y.shape[1]))]
    out: list[Match] = []
    while len(out) < k:
        scored = [(m.score, i) for i, (_, m) in enumerate(rects) if m is not None]
        if not scored or max(scored)[0] < min_score:
            break
        best = rects[max(scored)[1]][1]
        assert best is not None
        out.append(best)
        cut_a = (best.start_a, best.start_a + best.length_a)
        cut_b = (best.start_b, best.start_b + best.length_b)
        kept = []
        for (a0, a1, b0, b1), m in rects:
            pa = _minus(a0, a1, *cut_a)
            pb = _minus(b0, b1, *cut_b)
            if pa == [(a0, a1)] and pb == [(b0, b1)]:
                kept.append(((a0, a1, b0, b1), m))
                continue
            for ra in pa:
                for rb in pb:
                    kept.append(((*ra, *rb), solve(*ra, *rb)))
        rects = kept
    return out
