"""Primitives of the library: a segment's description in its own frame, and matching.

A segment (one arm, between two boundaries of `learning/segmentation.py`) is described by its
position, orientation and force curves resampled at `CURVE_SAMPLES` points of normalized time
s in [0, 1], in a canonical frame: origin at the position centroid, axes the principal axes of
the positions (largest spread first) with signs fixed by the path itself, or, for a "vertical"
segment, the world z axis kept and the principal axis of the horizontal projection first (where
gravity and the tissue plane fix the vertical, a lift and a slide along the pad must differ;
docs/learning-library.md). A "still" segment is a hold: the arm does not move; holds match by
gripper state alone.
Orientation is the rotation vector of q(0)^-1 q(s) (tool frame, so already independent of the
world frame); forces are rotated into the canonical frame.

A primitive keeps its instances' aligned curves; its mean is the canonical trajectory, given
as a Legendre series of degree `LEGENDRE_DEGREE` in normalized time (the functional
approximation), and the ranges of its parameters over the instances.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from numpy.polynomial import legendre

from learning.exceptions import LearningError
from learning.orientation import rotation_vectors

CURVE_SAMPLES = 32  # points of normalized time per curve
LEGENDRE_DEGREE = 7  # functional approximation of the mean curves
POS_FLOOR_M = 0.005  # m, added to the RMS radius that normalizes position distances
ORI_WEIGHT = 0.5  # per radian of RMS geodesic angle between the orientations
FORCE_WEIGHT = 0.3  # per unit of force RMSD / (RMS force of the reference + FORCE_FLOOR_N)
FORCE_FLOOR_N = 0.5  # N: below this a force difference is contact noise
DURATION_WEIGHT = 0.5  # per unit of |log duration ratio|
MAX_DURATION_RATIO = 2.0  # beyond this a segment cannot be an instance
GRIP_CLOSED_FRACTION = 0.5  # jaw opening below this fraction of the demo's range is closed
# Adaptive match threshold (`Primitive.threshold`): THRESHOLD_K x the RMS distance of the
# instances to their mean, with a prior of PRIOR_INSTANCES pseudo-instances at a prior spread so
# that a primitive seen once or twice is neither blind nor greedy. The prior spread is the
# library's own (`pooled_spread`: the primitives seen PRIOR_MIN_INSTANCES times or more), or
# PRIOR_SPREAD while it has none; THRESHOLD_INIT is what a one-instance primitive then gets.
THRESHOLD_K = 2.5
PRIOR_SPREAD = 0.25  # dimensionless, as curve_distance
PRIOR_INSTANCES = 2
PRIOR_MIN_INSTANCES = 3  # instances a primitive needs for its spread to count in the prior
THRESHOLD_MIN = 0.2
THRESHOLD_MAX = 0.9
THRESHOLD_INIT = float(
    THRESHOLD_K * PRIOR_SPREAD * np.sqrt(PRIOR_INSTANCES / (PRIOR_INSTANCES + 1))
)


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
        vertical: the canonical frame keeps the world z axis (rotations about z only).
        still: a hold (the arm does not move); compared by gripper state and load alone.
        loaded: a hold under load (the arm holds still while pulling or pressing,
            `learning.library.is_loaded`); False for motions.
    """

    pos: np.ndarray
    ori: np.ndarray
    force: np.ndarray
    duration_s: float
    grip: tuple[bool, bool]
    source: tuple[str, str, float, float] = ("", "", 0.0, 0.0)
    vertical: bool = False
    still: bool = False
    loaded: bool = False

    @functools.cached_property
    def quats(self) -> np.ndarray:
        """(M, 4) wxyz quaternions of `ori` (for the geodesic orientation distance)."""
        return _quats(self.ori)

    def params(self) -> dict[str, float]:
        """Scalar parameters whose ranges a primitive keeps."""
        return {
            "duration_s": self.duration_s,
            "path_length_m": float(np.sum(np.linalg.norm(np.diff(self.pos, axis=0), axis=1))),
            "extent_m": float(np.ptp(self.pos[:, 0])),
            "rotation_rad": float(np.linalg.norm(self.ori[-1])),
            "peak_force_n": float(np.max(np.linalg.norm(self.force, axis=1))),
        }


def _signed_axis(proj: np.ndarray) -> float:
    """Sign that makes an axis point from start to end (else to the third moment's side)."""
    if abs(proj[-1] - proj[0]) > 1e-9 + 0.05 * np.ptp(proj):
        return float(np.sign(proj[-1] - proj[0]))
    return float(np.sign(np.sum(proj**3)) or 1.0)


def _vertical_frame(q: np.ndarray) -> np.ndarray:
    """Axes keeping world z: axis 1 the principal axis of the horizontal projection."""
    xy = q[:, :2]
    _, vecs = np.linalg.eigh(xy.T @ xy)
    e = vecs[:, -1] * _signed_axis(xy @ vecs[:, -1])
    return np.array([[e[0], e[1], 0.0], [-e[1], e[0], 0.0], [0.0, 0.0, 1.0]])


def canonical_frame(pos: npt.ArrayLike, *, vertical: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and principal axes of a path.

    Signs: axis 1 points from start to end (else towards the third moment's positive side);
    axis 2 towards the side holding the positive third moment of the projections; axis 3 is
    axis 1 x axis 2 (right-handed). With `vertical`, axis 3 is world z and axis 1 the signed
    principal axis of the path's horizontal projection.

    Args:
        pos: (N, 3) positions, m.
        vertical: keep the world z axis.

    Returns:
        centroid (3,) m and rotation (3, 3) whose rows are the axes (canonical from world).
    """
    p = np.asarray(pos, dtype=np.float64)
    c = p.mean(axis=0)
    q = p - c
    if vertical:
        return c, _vertical_frame(q)
    _, vecs = np.linalg.eigh(q.T @ q)
    axes = vecs[:, ::-1].T.copy()
    axes[0] *= _signed_axis(q @ axes[0])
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
    vertical: bool = False,
    still: bool = False,
    loaded: bool = False,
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
        vertical: keep the world z axis in the canonical frame.
        still: the arm holds still (matched by gripper state and load alone).
        loaded: the hold is under load (see `Segment.loaded`).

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
    c, axes = canonical_frame(p, vertical=vertical)
    # orientations at 8 x `samples` instants are plenty for `samples` points (and cheaper)
    sub = np.unique(np.linspace(0, tt.size - 1, min(tt.size, 8 * samples)).round().astype(int))
    return Segment(
        pos=_resample(tt, (p - c) @ axes.T, samples),
        ori=_resample(tt[sub], rotation_vectors(np.asarray(quat)[sub]), samples),
        force=_resample(tt, f @ axes.T, samples),
        duration_s=float(tt[-1] - tt[0]),
        grip=grip,
        source=source,
        vertical=vertical,
        still=still,
        loaded=still and loaded,
    )


def _kabsch(a: np.ndarray, b: np.ndarray, *, vertical: bool = False) -> np.ndarray:
    """Rotation R minimizing |a R^T - b| for centred (M, 3) curves (det +1); about z only
    when `vertical`."""
    if vertical:
        h = a[:, :2].T @ b[:, :2]
        angle = np.arctan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
        c, s = np.cos(angle), np.sin(angle)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    u, _, vt = np.linalg.svd(a.T @ b)
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    return vt.T @ np.diag([1.0, 1.0, d]) @ u.T


def align_to(seg: Segment, ref_pos: np.ndarray) -> Segment:
    """`seg` with its positions and forces rotated onto `ref_pos` (both canonical, centred)."""
    r = _kabsch(seg.pos, ref_pos, vertical=seg.vertical)
    return dataclasses.replace(seg, pos=seg.pos @ r.T, force=seg.force @ r.T)


def _quats(rv: np.ndarray) -> np.ndarray:
    """(M, 4) unit quaternions wxyz of (M, 3) rotation vectors."""
    angle = np.sqrt(np.sum(rv * rv, axis=1))
    axis = rv / np.maximum(angle, 1e-12)[:, None]
    return np.column_stack([np.cos(angle / 2), np.sin(angle / 2)[:, None] * axis])


def geodesic_angles(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """(M,) angles, rad in [0, pi], between the rotations of two (M, 4) unit quaternion curves."""
    w = np.sum(qa * qb, axis=1)  # scalar part of qa^-1 qb
    a, b = qa[:, 1:], qb[:, 1:]
    cross = np.column_stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ]
    )
    v = qa[:, :1] * b - qb[:, :1] * a - cross
    return 2.0 * np.arctan2(np.sqrt(np.sum(v * v, axis=1)), np.abs(w))  # precise near 0


def curve_distance(a: Segment, b: Segment) -> float:
    """Dimensionless distance of two segments after rotating `a` onto `b`.

    Position RMSD / (RMS radius of b + `POS_FLOOR_M`) + `ORI_WEIGHT` x RMS geodesic angle
    between the orientations (rad; rotations compared on SO(3), so a turn past pi does not jump)
    + `FORCE_WEIGHT` x force RMSD / (RMS force of b + `FORCE_FLOOR_N`) + `DURATION_WEIGHT` x
    |log duration ratio|; infinite when
    the gripper states differ or the durations differ by more than `MAX_DURATION_RATIO`. Two
    holds (`still`) with the same gripper states and load (`loaded`) are 0 apart, a slack and a
    loaded hold, or a hold and a motion, infinitely.

    Raises:
        PrimitiveError: one segment keeps the vertical and the other does not.
    """
    if a.vertical != b.vertical:
        raise PrimitiveError("cannot compare a vertical-frame segment with a free-frame one")
    if a.grip != b.grip or a.still != b.still:
        return float("inf")
    if a.still:
        return 0.0 if a.loaded == b.loaded else float("inf")
    ratio = abs(np.log(a.duration_s / b.duration_s))
    if ratio > np.log(MAX_DURATION_RATIO):
        return float("inf")
    al = align_to(a, b.pos)
    radius = float(np.sqrt(np.mean(np.sum(b.pos**2, axis=1))))
    rms = lambda x, y: float(np.sqrt(np.mean(np.sum((x - y) ** 2, axis=1))))  # noqa: E731
    return (
        rms(al.pos, b.pos) / (radius + POS_FLOOR_M)
        + ORI_WEIGHT * float(np.sqrt(np.mean(geodesic_angles(al.quats, b.quats) ** 2)))
        + FORCE_WEIGHT * rms(al.force, b.force) / (rms(b.force, 0.0 * b.force) + FORCE_FLOOR_N)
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
    # mean() of the instances as they were: the list it was computed from and its length, since
    # instances are only appended (add) or the list is replaced (split); holding the list keeps
    # its identity from being reused by another one
    _mean: tuple[list[Segment], int, Segment] | None = field(
        default=None, repr=False, compare=False
    )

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
        if self._mean is None or self._mean[0] is not inst or self._mean[1] != len(inst):
            self._mean = (inst, len(inst), self._compute_mean())
        return self._mean[2]

    def _compute_mean(self) -> Segment:
        inst = self.instances
        return Segment(
            pos=np.mean([s.pos for s in inst], axis=0),
            ori=np.mean([s.ori for s in inst], axis=0),
            force=np.mean([s.force for s in inst], axis=0),
            duration_s=float(np.exp(np.mean([np.log(s.duration_s) for s in inst]))),
            grip=self.grip,
            vertical=inst[0].vertical,
            still=inst[0].still,
            loaded=inst[0].loaded,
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

    def threshold(self, prior_spread: float = PRIOR_SPREAD) -> float:
        """Adaptive match threshold: `THRESHOLD_K` x the RMS of the instances' distances to
        the mean, shrunk towards `prior_spread` (the library's `pooled_spread`) as if
        `PRIOR_INSTANCES` more instances had that distance, clipped to [`THRESHOLD_MIN`,
        `THRESHOLD_MAX`]."""
        d = self.spread() if len(self.instances) > 1 else np.zeros(1)
        rms = np.sqrt(
            (PRIOR_INSTANCES * prior_spread**2 + np.sum(d**2)) / (PRIOR_INSTANCES + d.size)
        )
        return float(np.clip(THRESHOLD_K * rms, THRESHOLD_MIN, THRESHOLD_MAX))

    def add(self, seg: Segment, skill: str) -> None:
        """Take `seg` as a new instance (rotated onto the current mean)."""
        self.instances.append(align_to(seg, self.mean().pos))
        self.instance_skills.append(skill)


def pooled_spread(primitives: Iterable[Primitive]) -> float:
    """The prior spread of a library: the RMS distance of the instances to their mean over
    the motion primitives (holds are 0 apart) with at least `PRIOR_MIN_INSTANCES` instances,
    and at least `PRIOR_SPREAD`. How far apart instances of one primitive lie depends on the
    task (a servoed knot step varies more than a handover's grasp), so a primitive seen once
    takes the spread its library has seen; never less than the default, for a primitive seen
    once cannot know it is a tight one (its own instances tighten it)."""
    squares = [
        p.spread() ** 2
        for p in primitives
        if len(p.instances) >= PRIOR_MIN_INSTANCES and not p.instances[0].still
    ]
    if not squares:
        return PRIOR_SPREAD
    return max(PRIOR_SPREAD, float(np.sqrt(np.mean(np.concatenate(squares)))))
