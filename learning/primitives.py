"""Primitives of the library: a segment's description in its own frame, and matching.

A segment (one arm, between two boundaries of `learning/segmentation.py`) is described by its
position, orientation and force curves resampled at `CURVE_SAMPLES` points of normalized time
s in [0, 1], in a canonical frame: origin at the position centroid, axes the principal axes of
the positions (largest spread first) with signs fixed by the path itself (docs/learning-library.md).
Orientation is the rotation vector of q(0)^-1 q(s) (tool frame, so already independent of the
world frame); forces are rotated into the canonical frame.

A primitive keeps its instances' aligned curves; its mean is the canonical trajectory, given
as a Legendre series of degree `LEGENDRE_DEGREE` in normalized time (the functional
approximation), and the ranges of its parameters over the instances.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.polynomial import legendre

from learning.exceptions import LearningError
from learning.orientation import rotation_vectors

CURVE_SAMPLES = 32  # points of normalized time per curve
LEGENDRE_DEGREE = 7  # functional approximation of the mean curves
POS_FLOOR_M = 0.005  # m, added to the RMS radius that normalizes position distances
ORI_WEIGHT = 0.5  # per radian of orientation RMSD
FORCE_WEIGHT = 0.2  # per newton of force RMSD
DURATION_WEIGHT = 0.5  # per unit of |log duration ratio|
MAX_DURATION_RATIO = 2.0  # beyond this a segment cannot be an instance
GRIP_CLOSED_FRACTION = 0.5  # jaw opening below this fraction of the demo's range is closed
# Adaptive match threshold: mean + THRESHOLD_K x std of the instances' distances to the mean,
# clipped to [THRESHOLD_MIN, THRESHOLD_MAX]; a primitive with one instance uses THRESHOLD_INIT.
THRESHOLD_K = 3.0
THRESHOLD_MIN = 0.15
THRESHOLD_MAX = 0.6
THRESHOLD_INIT = 0.35


class PrimitiveError(LearningError):
    """A segment or primitive is unusable (too few samples, wrong shapes)."""


@dataclass(frozen=True)
class Segment:
    """One arm's stretch of a demonstration, described in its canonical frame.

    Attributes:
        pos: (M, 3) canonical positions at normalized time, m.
        ori: (M, 3) rotation vectors of q(0)^-1 q(s), rad.
        force: (M, 3) forces in the canonical frame, N.
        duration_s: s.
        grip: (closed at start, closed at end).
        source: where it came from: demo name, arm, start and end time (s).
    """

    pos: np.ndarray
    ori: np.ndarray
    force: np.ndarray
    duration_s: float
    grip: tuple[bool, bool]
    source: tuple[str, str, float, float] = ("", "", 0.0, 0.0)

    def params(self) -> dict[str, float]:
        """Scalar parameters whose ranges a primitive keeps."""
        return {
            "duration_s": self.duration_s,
            "path_length_m": float(np.sum(np.linalg.norm(np.diff(self.pos, axis=0), axis=1))),
            "extent_m": float(np.ptp(self.pos[:, 0])),
            "rotation_rad": float(np.linalg.norm(self.ori[-1])),
            "peak_force_n": float(np.max(np.linalg.norm(self.force, axis=1))),
        }


def canonical_frame(pos: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and principal axes of a path.

    Signs: axis 1 points from start to end (else towards the third moment's positive side);
    axis 2 towards the side holding the positive third moment of the projections; axis 3 is
    axis 1 x axis 2 (right-handed).

    Args:
        pos: (N, 3) positions, m.

    Returns:
        centroid (3,) m and rotation (3, 3) whose rows are the axes (canonical from world).
    """
    p = np.asarray(pos, dtype=np.float64)
    c = p.mean(axis=0)
    q = p - c
    _, vecs = np.linalg.eigh(q.T @ q)
    axes = vecs[:, ::-1].T.copy()
    proj = q @ axes[0]
    if abs(proj[-1] - proj[0]) > 1e-9 + 0.05 * np.ptp(proj):
        s1 = np.sign(proj[-1] - proj[0])
    else:
        s1 = np.sign(np.sum(proj**3)) or 1.0
    axes[0] *= s1
    axes[1] *= np.sign(np.sum((q @ axes[1]) ** 3)) or 1.0
    axes[2] = np.cross(axes[0], axes[1])
    return c, axes


def _resample(t: np.ndarray, x: np.ndarray, m: int) -> np.ndarray:
    s = (t - t[0]) / (t[-1] - t[0])
    u = np.linspace(0.0, 1.0, m)
    return np.column_stack([np.interp(u, s, x[:, k]) for k in range(x.shape[1])])


def describe_segment(
    t: npt.ArrayLike,
    pos: npt.ArrayLike,
    quat: npt.ArrayLike,
    force: npt.ArrayLike,
    grip: tuple[bool, bool],
    *,
    source: tuple[str, str, float, float] = ("", "", 0.0, 0.0),
    samples: int = CURVE_SAMPLES,
) -> Segment:
    """Describe one segment.

    Args:
        t: (N,) times, s, increasing.
        pos: (N, 3) tip positions, m, world frame.
        quat: (N, 4) tip orientation, wxyz.
        force: (N, 3) tip force, N, world frame.
        grip: jaws closed at the start and at the end.
        source: (demo name, arm, t0, t1) kept for the log.
        samples: points of normalized time.

    Raises:
        PrimitiveError: fewer than 4 samples, zero duration or mismatched shapes.
    """
    tt = np.asarray(t, dtype=np.float64)
    p = np.asarray(pos, dtype=np.float64)
    f = np.asarray(force, dtype=np.float64)
    if tt.ndim != 1 or tt.size < 4 or not tt[-1] > tt[0]:
        raise PrimitiveError(f"segment needs >= 4 increasing times, got {tt.size}")
    if p.shape != (tt.size, 3) or f.shape != (tt.size, 3):
        raise PrimitiveError(
            f"positions and forces must be ({tt.size}, 3), got {p.shape}, {f.shape}"
        )
    c, axes = canonical_frame(p)
    return Segment(
        pos=_resample(tt, (p - c) @ axes.T, samples),
        ori=_resample(tt, rotation_vectors(quat), samples),
        force=_resample(tt, f @ axes.T, samples),
        duration_s=float(tt[-1] - tt[0]),
        grip=grip,
        source=source,
    )


def _kabsch(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation R minimizing |a R^T - b| for centred (M, 3) curves (det +1)."""
    u, _, vt = np.linalg.svd(a.T @ b)
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    return vt.T @ np.diag([1.0, 1.0, d]) @ u.T


def align_to(seg: Segment, ref_pos: np.ndarray) -> Segment:
    """`seg` with its positions and forces rotated onto `ref_pos` (both canonical, centred)."""
    r = _kabsch(seg.pos, ref_pos)
    return Segment(seg.pos @ r.T, seg.ori, seg.force @ r.T, seg.duration_s, seg.grip, seg.source)


def curve_distance(a: Segment, b: Segment) -> float:
    """Dimensionless distance of two segments after rotating `a` onto `b`.

    Position RMSD / (RMS radius of b + `POS_FLOOR_M`) + `ORI_WEIGHT` x orientation RMSD (rad)
    + `FORCE_WEIGHT` x force RMSD (N) + `DURATION_WEIGHT` x |log duration ratio|; infinite when
    the gripper states differ or the durations differ by more than `MAX_DURATION_RATIO`.
    """
    if a.grip != b.grip:
        return float("inf")
    ratio = abs(np.log(a.duration_s / b.duration_s))
    if ratio > np.log(MAX_DURATION_RATIO):
        return float("inf")
    al = align_to(a, b.pos)
    radius = float(np.sqrt(np.mean(np.sum(b.pos**2, axis=1))))
    rms = lambda x, y: float(np.sqrt(np.mean(np.sum((x - y) ** 2, axis=1))))  # noqa: E731
    return (
        rms(al.pos, b.pos) / (radius + POS_FLOOR_M)
        + ORI_WEIGHT * rms(al.ori, b.ori)
        + FORCE_WEIGHT * rms(al.force, b.force)
        + DURATION_WEIGHT * float(ratio)
    )


@dataclass
class Primitive:
    """A primitive: its instances (aligned to the first), mean, ranges, usage and value.

    Attributes:
        id: unique within its library.
        instances: the segments it was learned from, rotated onto the mean.
        instance_skills: the skill of the demonstration each instance came from.
        value: estimate of its reliability in [0, 1] (docs/learning-library.md).
        updates: number of value updates so far.
    """

    id: int
    instances: list[Segment]
    instance_skills: list[str]
    value: float = 0.5
    updates: int = 0

    @property
    def skills(self) -> dict[str, int]:
        """Skill name -> number of instances from demonstrations of that skill."""
        out: dict[str, int] = {}
        for k in self.instance_skills:
            out[k] = out.get(k, 0) + 1
        return out

    @property
    def grip(self) -> tuple[bool, bool]:
        return self.instances[0].grip

    def mean(self) -> Segment:
        """The canonical trajectory: the mean of the aligned instances."""
        inst = self.instances
        return Segment(
            pos=np.mean([s.pos for s in inst], axis=0),
            ori=np.mean([s.ori for s in inst], axis=0),
            force=np.mean([s.force for s in inst], axis=0),
            duration_s=float(np.exp(np.mean([np.log(s.duration_s) for s in inst]))),
            grip=self.grip,
        )

    def legendre(self) -> dict[str, np.ndarray]:
        """Legendre coefficients, (LEGENDRE_DEGREE + 1, 3), of the mean curves over s in [-1, 1]."""
        m = self.mean()
        u = np.linspace(-1.0, 1.0, m.pos.shape[0])
        return {
            k: legendre.legfit(u, getattr(m, k), LEGENDRE_DEGREE) for k in ("pos", "ori", "force")
        }

    def ranges(self) -> dict[str, tuple[float, float]]:
        """(min, max) of each scalar parameter over the instances."""
        params = [s.params() for s in self.instances]
        return {k: (min(p[k] for p in params), max(p[k] for p in params)) for k in params[0]}

    def spread(self) -> np.ndarray:
        """(K,) distances of the instances to the mean."""
        m = self.mean()
        return np.array([curve_distance(s, m) for s in self.instances])

    def threshold(self) -> float:
        """Adaptive match threshold from the instances' spread."""
        if len(self.instances) < 2:
            return THRESHOLD_INIT
        d = self.spread()
        return float(np.clip(d.mean() + THRESHOLD_K * d.std(), THRESHOLD_MIN, THRESHOLD_MAX))

    def add(self, seg: Segment, skill: str) -> None:
        """Take `seg` as a new instance (rotated onto the current mean)."""
        self.instances.append(align_to(seg, self.mean().pos))
        self.instance_skills.append(skill)
