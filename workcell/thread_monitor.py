"""Watching the suture thread: where its nodes are, whether it went through a jaw or the pad,
and how far it is wound around an instrument's jaws."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from workcell.exact import dot
from workcell.exceptions import InputError
from workcell.thread_layout import PAD_HALF_SIZE
from workcell.winding import winding_turns
from workcell.workcell import Workcell, quat_to_mat

JAW_PIVOT = 0.008  # m from the tip site back along the tip z axis to the jaw pivot
JAW_LENGTH = 0.010  # m from the jaw pivot to the jaw ends
JAW_BACK_RADIUS = 0.0014  # m, radius of each jaw's half-cylinder back (instrument.xml)
JAW_BACK_OFFSET = 0.00025  # m from a jaw's mid-plane to the flat face of its back
JAW_CORE_MARGIN = 0.0004  # m: a segment chord may cut this deep into a jaw it wraps
PAD_TOLERANCE = 0.0001  # m below z = 0 at which a bead centre counts as through the pad
MONITOR_EVERY = 10  # physics steps between monitor samples
WINDING_JUMP = 0.5  # turns between two monitor samples that only a pass-through explains
CHORD_SAMPLES = 5  # points tested along each segment chord


@dataclass(frozen=True)
class ThreadLayout:
    """Where the thread lives in the model: node 0 is the anchor, nodes 1..N the beads."""

    anchor_body: int
    bead_bodies: np.ndarray  # (N,) body ids of beads 1..N
    segment_tendons: np.ndarray  # (N,) tendon ids, segment i joins node i-1 and node i
    rest_lengths: np.ndarray  # (N,) m
    radius: float  # m

    @classmethod
    def of(cls, workcell: Workcell) -> ThreadLayout:
        m = workcell.model
        anchor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "thread/anchor_link")
        beads: list[int] = []
        tendons: list[int] = []
        while True:
            i = len(beads) + 1
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"thread/bead{i}_link")
            if b < 0:
                break
            beads.append(b)
            tendons.append(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, f"thread/segment{i}"))
        if anchor < 0 or not beads:
            raise InputError("the model has no thread (thread/anchor_link, thread/bead1_link)")
        geom = m.body_geomadr[beads[0]]
        return cls(
            anchor_body=int(anchor),
            bead_bodies=np.array(beads),
            segment_tendons=np.array(tendons),
            rest_lengths=m.tendon_length0[tendons].copy(),
            radius=float(m.geom_size[geom, 0]),
        )

    @property
    def segments(self) -> int:
        return len(self.bead_bodies)

    def nodes(self, workcell: Workcell) -> np.ndarray:
        """(N+1, 3) node positions, metres, world frame; row 0 is the anchor."""
        return workcell.data.xpos[np.r_[self.anchor_body, self.bead_bodies]]

    def stretch(self, workcell: Workcell, bead_index: int) -> float:
        """Strain of the thread from the anchor to bead `bead_index` (0.01 = 1 %)."""
        lengths = workcell.data.ten_length[self.segment_tendons[:bead_index]]
        return float(lengths.sum() / self.rest_lengths[:bead_index].sum() - 1.0)


@dataclass(frozen=True)
class JawFrame:
    """A jaw's body frame: origin at the pivot, z toward the jaw end, +y out of its back.

    origin: (3,) m, world; rotation: (3, 3) world-from-jaw, with y flipped for the lower jaw.
    """

    origin: np.ndarray
    rotation: np.ndarray


def jaw_frames(workcell: Workcell, arm: str) -> list[JawFrame]:
    """The two jaws of `arm`, each with +y pointing out of its back."""
    m, d = workcell.model, workcell.data
    frames = []
    for name, sign in (("jaw_upper_link", 1.0), ("jaw_lower_link", -1.0)):
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{arm}/{name}")
        rot = d.xmat[body].reshape(3, 3) * np.array([sign, sign, 1.0])  # rotate 180 deg about z
        frames.append(JawFrame(d.xpos[body].copy(), rot))
    return frames


def inside_jaw(points: np.ndarray, jaw: JawFrame, margin: float = 0.0) -> np.ndarray:
    """Which points (K, 3) lie inside the jaw (its back shrunk by `margin` m), (K,) bool."""
    p = dot(points - jaw.origin, jaw.rotation)
    y = p[:, 1] - JAW_BACK_OFFSET
    r = JAW_BACK_RADIUS - margin
    in_length = (p[:, 2] > margin) & (p[:, 2] < JAW_LENGTH - margin)
    in_back = (y > -JAW_BACK_OFFSET + margin) & (p[:, 0] ** 2 + np.maximum(y, 0.0) ** 2 < r * r)
    return in_length & in_back


def inside_closed_jaws(points: np.ndarray, jaw: JawFrame, margin: float = 0.0) -> np.ndarray:
    """Points inside the hull of both closed jaws (a rounded rod), given the upper jaw's frame."""
    p = dot(points - jaw.origin, jaw.rotation)
    y = np.maximum(np.abs(p[:, 1]) - JAW_BACK_OFFSET, 0.0)
    r = JAW_BACK_RADIUS - margin
    in_length = (p[:, 2] > margin) & (p[:, 2] < JAW_LENGTH - margin)
    return in_length & (p[:, 0] ** 2 + y**2 < r * r)


def chord_points(nodes: np.ndarray) -> np.ndarray:
    """(N, CHORD_SAMPLES, 3) points along each segment chord, ends excluded."""
    s = np.linspace(0.0, 1.0, CHORD_SAMPLES + 2)[1:-1]
    a, b = nodes[:-1], nodes[1:]
    return a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]


def held_beads(beads: np.ndarray, jaw: JawFrame, radius: float) -> np.ndarray:
    """Indices (into `beads`) of beads pinched between a pair of jaws, given the upper jaw."""
    p = dot(beads - jaw.origin, jaw.rotation)
    between = (np.abs(p[:, 1]) < JAW_BACK_OFFSET + radius) & (np.abs(p[:, 0]) < JAW_BACK_RADIUS)
    return np.flatnonzero(between & (p[:, 2] > 0.0) & (p[:, 2] < JAW_LENGTH))


def beads_between_jaws(workcell: Workcell, arm: str, layout: ThreadLayout) -> list[int]:
    """Indices (1..N) of the beads between `arm`'s jaws now, open or closed (`held_beads`)."""
    beads = layout.nodes(workcell)[1:]
    return [int(b) + 1 for b in held_beads(beads, jaw_frames(workcell, arm)[0], layout.radius)]


def winding_axis(workcell: Workcell, arm: str) -> tuple[np.ndarray, np.ndarray]:
    """Jaw pivot (3,) m and jaw direction (3,) unit, world frame, of `arm`."""
    pos, quat = workcell.tip_pose(arm)
    z = quat_to_mat(quat)[:, 2]
    return pos - JAW_PIVOT * z, z


def jaw_winding(workcell: Workcell, arm: str, layout: ThreadLayout | None = None) -> float:
    """Turns the thread makes around `arm`'s jaws (see `winding_turns`), signed."""
    layout = layout or ThreadLayout.of(workcell)
    pivot, z = winding_axis(workcell, arm)
    return winding_turns(layout.nodes(workcell), pivot, z, axial_range=(0.0, JAW_LENGTH))


@dataclass
class ThreadMonitor:
    """Samples the thread every MONITOR_EVERY steps while a scenario runs.

    Records the lowest bead centre over the pad (m), beads inside a jaw, segment chords through
    a jaw (its back shrunk by JAW_CORE_MARGIN), and, if `wound_arm` is set, the winding count
    around its closed jaws, with jumps of more than WINDING_JUMP turns between samples.
    """

    workcell: Workcell
    wound_arm: str | None = None
    layout: ThreadLayout = field(init=False)
    min_bead_z: float = np.inf
    bead_in_jaw: int = 0
    segment_through_jaw: int = 0
    winding_jumps: int = 0
    through_by_arm: dict[str, int] = field(default_factory=dict)  # chord samples per arm
    turns: list[float] = field(default_factory=list)
    _countdown: int = 0

    def __post_init__(self) -> None:
        self.layout = ThreadLayout.of(self.workcell)

    def step(self, n: int = 1) -> None:
        """Step the workcell n times, sampling on the way."""
        for _ in range(n):
            self.workcell.step()
            self._countdown -= 1
            if self._countdown <= 0:
                self.sample()

    def sample(self) -> None:
        self._countdown = MONITOR_EVERY
        nodes = self.layout.nodes(self.workcell)
        beads = nodes[1:]
        over_pad = (np.abs(beads[:, 0]) < PAD_HALF_SIZE[0]) & (
            np.abs(beads[:, 1]) < PAD_HALF_SIZE[1]
        )
        if np.any(over_pad):
            self.min_bead_z = min(self.min_bead_z, float(beads[over_pad, 2].min()))
        chords = chord_points(nodes)  # (N, CHORD_SAMPLES, 3); chord i ends at bead i + 1
        for arm in self.workcell.arms:
            jaws = jaw_frames(self.workcell, arm)
            # the two chords next to a bead held in these jaws bend round the jaw edges: allowed
            checked = np.ones(len(chords), dtype=bool)
            for b in held_beads(beads, jaws[0], self.layout.radius):
                checked[b : b + 2] = False
            points = chords[checked].reshape(-1, 3)
            through = 0
            for jaw in jaws:
                self.bead_in_jaw += int(inside_jaw(beads, jaw).sum())
                through += int(inside_jaw(points, jaw, JAW_CORE_MARGIN).sum())
            if arm == self.wound_arm:
                through += int(inside_closed_jaws(points, jaws[0], JAW_CORE_MARGIN).sum())
            self.segment_through_jaw += through
            self.through_by_arm[arm] = self.through_by_arm.get(arm, 0) + through
        if self.wound_arm is not None:
            turns = jaw_winding(self.workcell, self.wound_arm, self.layout)
            if self.turns and abs(turns - self.turns[-1]) > WINDING_JUMP:
                self.winding_jumps += 1
            self.turns.append(turns)

    @property
    def passed_through_pad(self) -> bool:
        return self.min_bead_z < -PAD_TOLERANCE

    @property
    def passed_through_jaw(self) -> bool:
        return self.bead_in_jaw > 0 or self.segment_through_jaw > 0 or self.winding_jumps > 0
