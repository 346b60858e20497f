"""The incremental primitive library: learn one demonstration at a time.

`Library.learn(demo)` segments the demonstration (`learning/segmentation.py`, boundaries shared
by both arms, segments taken per arm so the arms' segments may overlap in time; an arm that
does not move between two boundaries gives a hold segment), matches each against the
primitives (`learning/primitives.py`), makes unmatched
ones new primitives, then updates the values, fuses, splits and prunes; every change is returned
as a `Change` and appended to `Library.log`. The update rule is in docs/learning-library.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from learning.exceptions import LearningError
from learning.primitives import (
    Primitive,
    Segment,
    curve_distance,
    describe_segment,
    geodesic_angles,
    pooled_spread,
)
from learning.segmentation import detect_boundaries, jaw_levels

MIN_EXTENT_M = 0.003  # m, bounding-box diagonal below which a segment is still (path length
# is not used: tremor adds to it in proportion to the duration)
MAX_HOLD_TURN_RAD = float(np.radians(10.0))  # rad, a still segment's tool turns less than this from
# its first orientation (at rest tremor turns it under 1 degree; an instrument turning its jaws
# in place, aiming them, turns 15-90 degrees and is a motion, not a hold)
MIN_SEGMENT_S = 0.15  # s, shorter segments are boundary jitter
UNKNOWN_COST = 2.0  # per second of a run that matches no primitive (a match costs d / tau <= 1)
MERGE_COST = 1e-3  # per joined piece: with nothing known, the boundaries' own pieces win
GRIP_INSET_S = 0.1  # s inside a segment's ends where its gripper states are read
LOADED_FORCE_N = 0.5  # N, median tip force from which a hold is loaded (a pull or a press held
# still: tightening, a fork pressed on the other jaws); below it contact noise


@dataclass(frozen=True)
class ArmTrack:
    """One arm's signals: pos (N, 3) m, quat (N, 4) wxyz, force (N, 3) N, grip (N,) jaw opening."""

    pos: np.ndarray
    quat: np.ndarray
    force: np.ndarray
    grip: np.ndarray


@dataclass(frozen=True)
class Demonstration:
    """A demonstration without labels: its name, the skill the operator named, t (N,) s, arms."""

    name: str
    skill: str
    t: np.ndarray
    arms: dict[str, ArmTrack]


@dataclass(frozen=True)
class Change:
    """One logged change: kind ("create", "instance", "fuse", "split", "prune"), ids, reason."""

    kind: str
    primitives: tuple[int, ...]
    reason: str
    demo: str = ""
    numbers: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class LibraryConfig:
    """Learning options; the defaults are documented in docs/learning-library.md."""

    alpha: float = 0.3  # value step, V <- V + alpha (r - V)
    initial_value: float = 0.5
    prune_value: float = 0.2  # pruned below this ...
    min_updates: int = 3  # ... after at least this many updates
    fuse_distance: float = 0.25  # means closer than this fuse
    split_min: int = 3  # each side of a split needs this many instances
    split_gap: float = 3.0  # between-cluster / within-cluster mean distance to split
    threshold_scale: float = 1.0  # multiplies each primitive's adaptive threshold
    vertical: bool = True  # canonical frames keep world z (gravity and the pad fix it)
    holds: bool = True  # still stretches become hold segments (matched by gripper state)
    max_run: int = 3  # adjacent pieces that decompose() may join into one segment


@dataclass(frozen=True)
class Decomposed:
    """One run of `Library.decompose`: its segment, the primitive it matches (None if it
    matches nothing), the distance to the nearest primitive and that primitive's threshold,
    and how many adjacent pieces it joins."""

    segment: Segment
    primitive: int | None
    distance: float
    threshold: float
    pieces: int


@dataclass(frozen=True)
class _ArmPieces:
    demo: str
    t: np.ndarray
    name: str
    arm: ArmTrack
    closed: np.ndarray
    ranges: list[tuple[int, int]]


@dataclass
class Library:
    """Primitives, the demonstrations learned and the change log."""

    primitives: dict[int, Primitive] = field(default_factory=dict)
    demos: list[str] = field(default_factory=list)
    log: list[Change] = field(default_factory=list)
    next_id: int = 1
    config: LibraryConfig = field(default_factory=LibraryConfig)
    _prior: float | None = field(default=None, init=False, repr=False, compare=False)

    def prior_spread(self) -> float:
        """The primitives' prior spread (`pooled_spread`), as the library stood after the last
        demonstration it learned (computed once per demonstration)."""
        if self._prior is None:
            self._prior = pooled_spread(self.primitives.values())
        return self._prior

    def _pieces(self, demo: Demonstration) -> list[_ArmPieces]:
        """Per arm, the sample ranges between consecutive boundaries (shared by the arms)."""
        t = np.asarray(demo.t, dtype=np.float64)
        arms = list(demo.arms.items())
        idx = np.searchsorted(t, piece_cuts(demo))
        out = []
        for name, arm in arms:
            closed = closed_jaws(t, arm.grip)
            ranges = []
            for i0, j in zip(idx[:-1], idx[1:], strict=True):
                i1 = min(int(j), t.size - 1)
                if i1 - i0 < 4 or t[i1] - t[i0] < MIN_SEGMENT_S:
                    continue
                if is_still(arm, int(i0), i1) and not self.config.holds:
                    continue
                ranges.append((int(i0), i1))
            out.append(_ArmPieces(demo.name, t, name, arm, closed, ranges))
        return out

    def _describe(self, pieces: _ArmPieces, i0: int, i1: int) -> Segment:
        t, arm, sl = pieces.t, pieces.arm, slice(i0, i1 + 1)
        still = is_still(arm, i0, i1)
        return describe_segment(
            t[sl],
            arm.pos[sl],
            arm.quat[sl],
            arm.force[sl],
            grip_state(t, pieces.closed, i0, i1),
            source=(pieces.demo, pieces.name, float(t[i0]), float(t[i1])),
            vertical=self.config.vertical,
            still=still,
            loaded=still and is_loaded(arm, i0, i1),  # motions are never loaded holds
        )

    def segments(self, demo: Demonstration) -> list[Segment]:
        """The per-arm segments between consecutive boundaries (holds included when
        `config.holds`), arm by arm, in time order."""
        return [self._describe(p, i0, i1) for p in self._pieces(demo) for i0, i1 in p.ranges]

    def decompose(self, demo: Demonstration) -> list[Decomposed]:
        """The demonstration as known primitives where it can be, arm by arm, in time order.

        Each arm's pieces (`segments`) are grouped into runs of 1 to `config.max_run`
        adjacent pieces by dynamic programming, minimizing the sum over runs of duration x
        (distance / threshold of the matched primitive, or `UNKNOWN_COST` if the run matches
        nothing), plus `MERGE_COST` per merged piece: a stop that the boundaries found in this
        demonstration but not in the primitive's instances (or the reverse) does not turn one
        action into two unknown ones. Nothing is changed.
        """
        out: list[Decomposed] = []
        for pieces in self._pieces(demo):
            r = pieces.ranges
            n = len(r)
            best = [0.0] + [float("inf")] * n
            choice: list[Decomposed | None] = [None] * (n + 1)
            for j in range(1, n + 1):
                for k in range(1, min(self.config.max_run, j) + 1):
                    i = j - k
                    if any(r[m][1] != r[m + 1][0] for m in range(i, j - 1)):
                        break  # a dropped piece between: not adjacent
                    seg = self._describe(pieces, r[i][0], r[j - 1][1])
                    p, d, tau = self.match(seg)
                    ratio = d / tau if p is not None and tau > 0 else UNKNOWN_COST
                    cost = best[i] + seg.duration_s * ratio + MERGE_COST * (k - 1)
                    if cost < best[j]:
                        best[j] = cost
                        choice[j] = Decomposed(seg, p.id if p else None, d, tau, k)
            runs = []
            j = n
            while j > 0:
                c = choice[j]
                assert c is not None
                runs.append(c)
                j -= c.pieces
            out += runs[::-1]
        return out

    def best_match(self, seg: Segment) -> tuple[Primitive | None, float]:
        """The nearest primitive and its distance (inf when there is none)."""
        best: tuple[Primitive | None, float] = (None, float("inf"))
        for p in self.primitives.values():
            d = curve_distance(seg, p.mean())
            if d < best[1]:
                best = (p, d)
        return best

    def match(self, seg: Segment) -> tuple[Primitive | None, float, float]:
        """The primitive `seg` is an instance of (None if it is within no primitive's
        threshold), the distance to the nearest primitive and that primitive's threshold
        (0 when there is none)."""
        p, d = self.best_match(seg)
        if p is None:
            return None, d, 0.0
        tau = self.config.threshold_scale * p.threshold(self.prior_spread())
        return (p if d <= tau else None), d, tau

    def learn(self, demo: Demonstration) -> list[Change]:
        """Learn one demonstration; returns the changes it made (also appended to `log`)."""
        changes: list[Change] = []
        before = set(self.primitives)
        matched: set[int] = set()
        for run in self.decompose(demo):
            seg = run.segment
            src = {"t0_s": seg.source[2], "t1_s": seg.source[3]}
            what = f"{seg.source[1]} {_kind(seg)}" + (
                f" of {run.pieces} pieces" if run.pieces > 1 else ""
            )
            p: Primitive | None
            if run.primitive is not None:
                p, d, tau = self.primitives[run.primitive], run.distance, run.threshold
            else:  # perhaps a primitive created from an earlier part of this demonstration
                p, d, tau = self.match(seg)
            if p is not None:
                p.add(seg, demo.skill)
                matched.add(p.id)
                changes.append(
                    Change(
                        "instance",
                        (p.id,),
                        f"{what} within threshold",
                        demo.name,
                        {"distance": d, "threshold": tau, **src},
                    )
                )
            else:
                new = Primitive(self.next_id, [seg], [demo.skill], self.config.initial_value)
                nearest = {"nearest": d, **src} if np.isfinite(d) else src  # JSON has no inf
                self.primitives[new.id] = new
                self.next_id += 1
                changes.append(
                    Change("create", (new.id,), f"{what} matched no primitive", demo.name, nearest)
                )
        self._update_values(demo, before, matched)
        changes += self._fuse(demo.name) + self._split(demo.name) + self._prune(demo.name)
        self._prior = None
        self.demos.append(demo.name)
        self.log += changes
        return changes

    def _update_values(self, demo: Demonstration, before: set[int], matched: set[int]) -> None:
        """V <- V + alpha (r - V) with r = 1 if matched, 0 if not, for the primitives that
        existed before this demonstration and were seen in its skill."""
        a = self.config.alpha
        for pid in before:
            p = self.primitives[pid]
            if demo.skill in p.skills:
                p.value += a * (float(pid in matched) - p.value)
                p.updates += 1

    def approve(self, pid: int, approved: bool) -> None:
        """Operator evidence on a completion built from primitive `pid` (same update rule)."""
        p = self.primitives[pid]
        p.value += self.config.alpha * (float(approved) - p.value)
        p.updates += 1

    def _fuse(self, demo: str) -> list[Change]:
        changes = []
        merged = True
        while merged:
            merged = False
            ids = sorted(self.primitives)
            for i, a in enumerate(ids):
                for b in ids[i + 1 :]:
                    pa, pb = self.primitives[a], self.primitives[b]
                    d = curve_distance(pb.mean(), pa.mean())
                    if d < self.config.fuse_distance:
                        for s, skill in zip(pb.instances, pb.instance_skills, strict=True):
                            pa.add(s, skill)
                        n = len(pa.instances)
                        pa.value = (
                            (n - len(pb.instances)) * pa.value + len(pb.instances) * pb.value
                        ) / n
                        pa.updates = max(pa.updates, pb.updates)
                        del self.primitives[b]
                        changes.append(
                            Change(
                                "fuse",
                                (a, b),
                                f"means {d:.3f} apart, below {self.config.fuse_distance}",
                                demo,
                                {"distance": d},
                            )
                        )
                        merged = True
                        break
                if merged:
                    break
        return changes

    def _split(self, demo: str) -> list[Change]:
        changes = []
        k = self.config.split_min
        for pid in sorted(self.primitives):
            p = self.primitives[pid]
            n = len(p.instances)
            if n < 2 * k:
                continue
            dist = np.array([[curve_distance(x, y) for y in p.instances] for x in p.instances])
            dist = np.minimum(dist, dist.T)
            labels = _two_medoids(dist)
            if labels is None or min(labels.sum(), n - labels.sum()) < k:
                continue
            within = np.mean([dist[np.ix_(labels == c, labels == c)].mean() for c in (0, 1)])
            between = float(dist[np.ix_(labels == 0, labels == 1)].mean())
            if not np.isfinite(between) or between <= self.config.split_gap * max(within, 1e-9):
                continue
            pairs = list(zip(p.instances, p.instance_skills, strict=True))
            moved = [x for x, c in zip(pairs, labels, strict=True) if c == 1]
            kept = [x for x, c in zip(pairs, labels, strict=True) if c == 0]
            p.instances, p.instance_skills = [x[0] for x in kept], [x[1] for x in kept]
            new = Primitive(self.next_id, [moved[0][0]], [moved[0][1]], p.value, p.updates)
            for s, skill in moved[1:]:
                new.add(s, skill)
            self.primitives[new.id] = new
            self.next_id += 1
            changes.append(
                Change(
                    "split",
                    (pid, new.id),
                    f"instances form two clusters "
                    f"(between {between:.3f} > {self.config.split_gap} x within "
                    f"{within:.3f})",
                    demo,
                    {"between": between, "within": float(within)},
                )
            )
        return changes

    def _prune(self, demo: str) -> list[Change]:
        changes = []
        for pid in sorted(self.primitives):
            p = self.primitives[pid]
            if p.instances[0].still:
                continue  # a hold is known by its gripper states and load: never unreliable
            if p.value < self.config.prune_value and p.updates >= self.config.min_updates:
                del self.primitives[pid]
                changes.append(
                    Change(
                        "prune",
                        (pid,),
                        f"value {p.value:.3f} below "
                        f"{self.config.prune_value} after {p.updates} updates",
                        demo,
                        {"value": p.value},
                    )
                )
        return changes

    def summary(self) -> dict[str, Any]:
        """Plain numbers describing the library (for printing)."""
        return {
            "demos": list(self.demos),
            "primitives": [
                {
                    "id": p.id,
                    "instances": len(p.instances),
                    "skills": dict(p.skills),
                    "value": p.value,
                    "updates": p.updates,
                    "grip": list(p.grip),
                    "kind": _kind(p.instances[0]),
                    "threshold": p.threshold(self.prior_spread()),
                    "ranges": {k: list(v) for k, v in p.ranges().items()},
                }
                for p in self.primitives.values()
            ],
        }


def piece_cuts(demo: Demonstration) -> np.ndarray:
    """The times (s) that cut a demonstration into the library's pieces: its first and last
    sample and the segmentation's boundaries (`detect_boundaries` on every arm's positions,
    jaws and forces), none closer than `MIN_SEGMENT_S` to the previous.

    Raises:
        LearningError: fewer than 8 samples or no arm.
    """
    t = np.asarray(demo.t, dtype=np.float64)
    if t.ndim != 1 or t.size < 8 or not demo.arms:
        raise LearningError(f"{demo.name}: need >= 8 samples and one arm, got {t.size}")
    arms = list(demo.arms.values())
    seg = detect_boundaries(
        t, [a.pos for a in arms], grips=[a.grip for a in arms], forces=[a.force for a in arms]
    )
    return _without_short_pieces(
        np.unique(np.concatenate([[t[0]], seg.boundaries, [t[-1]]])), MIN_SEGMENT_S
    )


def closed_jaws(t: npt.ArrayLike, grip: npt.ArrayLike) -> np.ndarray:
    """(N,) True where the jaws are closed: the opening below half-way between the closed and
    open levels of the demonstration so far (`learning.segmentation.jaw_levels`)."""
    g = np.asarray(grip, dtype=np.float64)
    lo, hi = jaw_levels(t, g)
    return g < lo + 0.5 * (hi - lo)


def is_still(arm: ArmTrack, i0: int, i1: int) -> bool:
    """Samples i0..i1 of an arm are a hold: the tip positions' bounding box has a diagonal below
    `MIN_EXTENT_M` (path length is not used: tremor adds to it with time) and the tool turns
    less than `MAX_HOLD_TURN_RAD` from its first orientation."""
    p = np.asarray(arm.pos)[i0 : i1 + 1]
    if float(np.linalg.norm(np.ptp(p, axis=0))) >= MIN_EXTENT_M:
        return False
    q = np.asarray(arm.quat, dtype=np.float64)[i0 : i1 + 1]
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    return bool(geodesic_angles(q, np.broadcast_to(q[0], q.shape)).max() < MAX_HOLD_TURN_RAD)


def is_loaded(arm: ArmTrack, i0: int, i1: int) -> bool:
    """Samples i0..i1 of an arm push or pull: their median tip force is at least
    `LOADED_FORCE_N` (a hold under load is another primitive than a slack one)."""
    f = np.asarray(arm.force, dtype=np.float64)[i0 : i1 + 1]
    return bool(np.median(np.linalg.norm(f, axis=1)) >= LOADED_FORCE_N)


def hold_state(
    t: npt.ArrayLike, arm: ArmTrack, closed: np.ndarray, i0: int, i1: int
) -> tuple[bool, bool, bool] | None:
    """The gripper states (closed at start, at end) and the load (`is_loaded`) of samples
    i0..i1 if they are a hold (`is_still`), else None: what a hold primitive is matched by."""
    if i1 <= i0 or not is_still(arm, i0, i1):
        return None
    grip = grip_state(np.asarray(t, dtype=np.float64), closed, i0, i1)
    return (*grip, is_loaded(arm, i0, i1))


def grip_state(t: np.ndarray, closed: np.ndarray, i0: int, i1: int) -> tuple[bool, bool]:
    """Jaws closed at the start and at the end of samples i0..i1, read `GRIP_INSET_S` (or a
    quarter of the segment) inside it: the cuts sit on gripper events, where the state read at
    the cut itself is whichever side the sample fell on."""
    inset = min(GRIP_INSET_S, 0.25 * float(t[i1] - t[i0]))
    j0 = min(int(np.searchsorted(t, t[i0] + inset)), i1)
    j1 = max(int(np.searchsorted(t, t[i1] - inset)), i0)
    return bool(closed[j0]), bool(closed[j1])


def _kind(seg: Segment) -> str:
    """What a segment is, for the log and the listing: "segment" (a motion), "hold" or
    "loaded hold"."""
    return ("loaded hold" if seg.loaded else "hold") if seg.still else "segment"


def _without_short_pieces(cuts: np.ndarray, min_s: float) -> np.ndarray:
    """Cut times (first and last kept) with every piece shorter than `min_s` merged into the
    piece before it (the first into the one after), so that the pieces tile the record."""
    kept = [float(cuts[0])]
    for c in cuts[1:-1]:
        if c - kept[-1] >= min_s:
            kept.append(float(c))
    if len(kept) > 1 and cuts[-1] - kept[-1] < min_s:
        kept.pop()
    return np.asarray([*kept, float(cuts[-1])])


def _two_medoids(dist: np.ndarray, iters: int = 20) -> np.ndarray | None:
    """Labels (0/1) of a 2-medoids clustering of a distance matrix, seeded by its farthest pair."""
    finite = np.where(np.isfinite(dist), dist, np.nanmax(np.where(np.isfinite(dist), dist, 0)) * 10)
    i, j = np.unravel_index(np.argmax(finite), finite.shape)
    if i == j:
        return None
    medoids = [int(i), int(j)]
    labels = np.zeros(len(dist), dtype=int)
    for _ in range(iters):
        labels = (finite[:, medoids[1]] < finite[:, medoids[0]]).astype(int)
        new = [
            int(
                np.flatnonzero(labels == c)[
                    np.argmin(finite[np.ix_(labels == c, labels == c)].sum(axis=1))
                ]
            )
            for c in (0, 1)
        ]
        if new == medoids:
            break
        medoids = new
    return labels
