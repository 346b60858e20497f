"""Scripted thread handling on a `Workcell`: grasp, pull and wind, driven through `set_target`.

Everything is in the world frame (z up, origin at the centre of the pad's top surface), metres,
seconds and newtons. Each scenario steps the simulation itself and returns a small frozen result;
a `ThreadMonitor` watches the thread while it runs (thread below the pad, a bead inside a jaw, a
segment through a jaw, the winding count around the other instrument's jaws).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
import numpy.typing as npt

from workcell.exceptions import InputError
from workcell.winding import winding_turns
from workcell.workcell import Workcell, mat_to_quat, quat_to_mat

TIP_DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # wxyz: jaws pointing down, opening along world y
JAW_PIVOT = 0.008  # m from the tip site back along the tip z axis to the jaw pivot
JAW_LENGTH = 0.010  # m from the jaw pivot to the jaw ends
GRASP_HEIGHT = 0.0012  # m, tip site above a bead centre when closing on it
CLOSE_TIME = 0.4  # s for the jaw ramp to close on the thread (JAW_SPEED in workcell.py)
JAW_CORE_MARGIN = 0.0004  # m: a segment may cut this deep into a jaw at a corner it wraps
PAD_TOLERANCE = 0.0001  # m below z = 0 at which a bead centre counts as through the pad
PAD_HALF_SIZE = (0.09, 0.05)  # m, the pad's footprint (scene.xml)
MONITOR_EVERY = 10  # physics steps between monitor samples
FORCE_GAIN = 0.02  # m/(N s), integral gain holding a pull force (about 230 N/m at the tip)
WINDING_JUMP = 0.5  # turns between two monitor samples that only a pass-through explains


def yaw_quat(yaw: float, *, tilt: npt.ArrayLike | None = None) -> np.ndarray:
    """World-from-tip quaternion wxyz: jaws pointing down (tilted by `tilt`), rotated by `yaw`.

    Args:
        yaw: rad about world z of the tip x axis, measured from world x (the thread's exit
            direction from a grasp, perpendicular to the jaw opening).
        tilt: optional (3,) direction of the tip z axis (jaw axis), world frame; default down.
    """
    z = np.array([0.0, 0.0, -1.0]) if tilt is None else np.asarray(tilt, dtype=float)
    z = z / np.linalg.norm(z)
    x = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    x = x - (x @ z) * z
    x /= np.linalg.norm(x)
    return mat_to_quat(np.column_stack([x, np.cross(z, x), z]))


def _slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    q1 = q1 if q0 @ q1 >= 0 else -q1
    out = np.empty(4)
    dot = float(np.clip(q0 @ q1, -1.0, 1.0))
    theta = np.arccos(dot)
    if theta < 1e-6:
        out[:] = q1
    else:
        out[:] = (np.sin((1 - s) * theta) * q0 + np.sin(s * theta) * q1) / np.sin(theta)
    return out / np.linalg.norm(out)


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
        beads, tendons = [], []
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
class JawBox:
    """One jaw box: centre (3,) m, rotation (3, 3) world-from-box, half sizes (3,) m."""

    centre: np.ndarray
    rotation: np.ndarray
    half: np.ndarray


def jaw_boxes(workcell: Workcell, arm: str, *, combined: bool) -> list[JawBox]:
    """The jaws of `arm` as boxes, world frame.

    Args:
        combined: also return one box around both jaws, for closed, empty jaws (the thread cannot
            pass between them: the closed gap, 0.3 mm, is under the thread's diameter).
    """
    m, d = workcell.model, workcell.data
    boxes = []
    for name in ("jaw_upper", "jaw_lower"):
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{arm}/{name}")
        boxes.append(
            JawBox(
                d.geom_xpos[g].copy(), d.geom_xmat[g].reshape(3, 3).copy(), m.geom_size[g].copy()
            )
        )
    if combined:
        rot = boxes[0].rotation
        corners = []
        for b in boxes:
            for sign in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T:
                corners.append(rot.T @ (b.centre + b.rotation @ (sign * b.half)))
        corners = np.array(corners)
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        boxes.append(JawBox(rot @ ((lo + hi) / 2), rot, (hi - lo) / 2))
    return boxes


def segments_through_box(nodes: np.ndarray, box: JawBox, margin: float) -> np.ndarray:
    """Which segments (consecutive node pairs) cross the box shrunk by `margin` m, (N,) bool."""
    p = (nodes - box.centre) @ box.rotation  # node positions in the box frame
    a, b = p[:-1], p[1:]
    half = np.maximum(box.half - margin, 1e-9)
    d = b - a
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - a) / d
        t2 = (half - a) / d
    inside = np.abs(a) <= half
    lo = np.where(d == 0, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    hi = np.where(d == 0, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    t_in = np.maximum(lo.max(axis=1), 0.0)
    t_out = np.minimum(hi.min(axis=1), 1.0)
    return t_in <= t_out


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

    Records the lowest bead centre over the pad (m), beads inside a jaw, segments through a jaw
    (shrunk by JAW_CORE_MARGIN), and, if `wound_arm` is set, the winding count around its closed
    jaws with jumps of more than WINDING_JUMP turns between samples.
    """

    workcell: Workcell
    wound_arm: str | None = None
    layout: ThreadLayout = field(init=False)
    min_bead_z: float = np.inf
    bead_in_jaw: int = 0
    segment_through_jaw: int = 0
    winding_jumps: int = 0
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
        for arm in self.workcell.arms:
            for box in jaw_boxes(self.workcell, arm, combined=arm == self.wound_arm):
                inside = np.all(np.abs((beads - box.centre) @ box.rotation) < box.half, axis=1)
                self.bead_in_jaw += int(inside.sum())
                self.segment_through_jaw += int(
                    segments_through_box(nodes, box, JAW_CORE_MARGIN).sum()
                )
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


def move_tip(
    monitor: ThreadMonitor,
    arm: str,
    pos: npt.ArrayLike,
    quat: npt.ArrayLike,
    duration: float,
    *,
    grip_closed: bool,
) -> None:
    """Move `arm`'s tip target from its current pose to `pos` (m), `quat` (wxyz) in `duration` s.

    The path is a straight line with a smooth (C1) time law and a slerp of the orientation; the
    other arm keeps its target.
    """
    w = monitor.workcell
    start_pos, start_quat = w.tip_pose(arm)
    pos, quat = np.asarray(pos, dtype=float), np.asarray(quat, dtype=float)
    quat = quat / np.linalg.norm(quat)
    n = max(1, round(duration * 1000))
    for k in range(n):
        s = (k + 1) / n
        s = s * s * (3 - 2 * s)
        w.set_target(
            arm,
            start_pos + s * (pos - start_pos),
            _slerp(start_quat, quat, s),
            grip_closed=grip_closed,
        )
        monitor.step()


def hold(monitor: ThreadMonitor, duration: float) -> None:
    """Step `duration` s with both arms keeping their targets."""
    monitor.step(max(1, round(duration * 1000)))


def bead_in_tip_frame(workcell: Workcell, arm: str, bead_body: int) -> np.ndarray:
    """(3,) position of a bead in `arm`'s tip frame, metres."""
    pos, quat = workcell.tip_pose(arm)
    return quat_to_mat(quat).T @ (workcell.data.xpos[bead_body] - pos)


def sweep_tip(
    monitor: ThreadMonitor,
    arm: str,
    pos: npt.ArrayLike,
    yaws: tuple[float, float],
    duration: float,
    *,
    grip_closed: bool,
) -> None:
    """Like `move_tip` with the jaws pointing down, turning the yaw from yaws[0] to yaws[1] (rad).

    Unlike a slerp this can turn by more than half a turn, which winds the roll joint up (the
    inverse kinematics keeps roll continuous).
    """
    w = monitor.workcell
    start = w.tip_pose(arm)[0]
    pos = np.asarray(pos, dtype=float)
    n = max(1, round(duration * 1000))
    for k in range(n):
        s = (k + 1) / n
        s = s * s * (3 - 2 * s)
        w.set_target(
            arm,
            start + s * (pos - start),
            yaw_quat(yaws[0] + s * (yaws[1] - yaws[0])),
            grip_closed=grip_closed,
        )
        monitor.step()


@dataclass(frozen=True)
class Grasp:
    """A bead held by an arm's jaws.

    arm: which instrument; bead_index: 1..N; offset: (3,) bead position in the tip frame, m,
    right after lifting; yaw: rad, the tip x axis (the exit of the anchor-side strand) about z.
    """

    arm: str
    bead_index: int
    offset: np.ndarray
    yaw: float


def thread_yaw(monitor: ThreadMonitor, bead_index: int) -> float:
    """Heading (rad about world z) from bead `bead_index` toward the anchor side of the thread."""
    nodes = monitor.layout.nodes(monitor.workcell)
    i = bead_index
    d = nodes[i - 1] - nodes[min(i + 1, len(nodes) - 1)]
    return float(np.arctan2(d[1], d[0]))


def grasp_thread(
    monitor: ThreadMonitor,
    arm: str,
    bead_index: int,
    *,
    approach_yaw: float | None = None,
    lift: float = 0.006,
    slack: float = 0.004,
    approach_time: float = 0.6,
) -> Grasp:
    """Pick bead `bead_index` off the pad with `arm`, jaws pointing down across the thread.

    The tip comes down over the bead (yaw turning from `approach_yaw`, default its final yaw, so
    the caller can wind the roll joint up for a later circle), closes its jaws GRASP_HEIGHT above
    the bead centre and lifts by `lift` m while moving `slack` m toward the anchor, so the lift
    does not tug on the stitch.

    Raises:
        InputError: bead_index outside 1..N.
    """
    layout = monitor.layout
    if not 1 <= bead_index <= layout.segments:
        raise InputError(f"bead_index {bead_index} outside 1..{layout.segments}")
    w = monitor.workcell
    bead = layout.bead_bodies[bead_index - 1]
    yaw = thread_yaw(monitor, bead_index)
    p0 = w.data.xpos[bead].copy()
    above = p0 + [0.0, 0.0, 0.010]
    sweep_tip(
        monitor,
        arm,
        above,
        (yaw if approach_yaw is None else approach_yaw, yaw),
        approach_time,
        grip_closed=False,
    )
    move_tip(monitor, arm, p0 + [0.0, 0.0, GRASP_HEIGHT], yaw_quat(yaw), 0.3, grip_closed=False)
    move_tip(
        monitor, arm, p0 + [0.0, 0.0, GRASP_HEIGHT], yaw_quat(yaw), CLOSE_TIME, grip_closed=True
    )
    toward_anchor = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    move_tip(
        monitor,
        arm,
        p0 + [0.0, 0.0, GRASP_HEIGHT + lift] + slack * toward_anchor,
        yaw_quat(yaw),
        0.5,
        grip_closed=True,
    )
    return Grasp(arm, bead_index, bead_in_tip_frame(w, arm, bead), yaw)


@dataclass(frozen=True)
class PullResult:
    """A pull on the thread held at its peak.

    mean_force, min_force: N, magnitude of the arm's tip force over the hold; hold_time: s;
    slip_speed: m/s, drift of the grasped bead in the tip frame over the hold divided by its
    duration; max_stretch: strain from the anchor to the grasped bead (0.01 = 1 %), over the hold;
    travel: m the target moved before the force was reached.
    """

    mean_force: float
    min_force: float
    hold_time: float
    slip_speed: float
    max_stretch: float
    travel: float


def pull_until(
    monitor: ThreadMonitor,
    grasp: Grasp,
    force: float,
    *,
    speed: float = 0.004,
    hold_time: float = 1.0,
    max_travel: float = 0.04,
) -> PullResult:
    """Pull the grasped thread away from the anchor until the tip force reaches `force` N.

    The tip target moves horizontally away from the anchor at `speed` m/s until the tip force
    (mean over 20 ms) reaches `force`, then holds that force for `hold_time` s (a slow integral
    loop on the target, since the arm's servo gives way under load).

    Raises:
        InputError: the force was not reached within `max_travel` m.
    """
    w, arm = monitor.workcell, grasp.arm
    bead = monitor.layout.bead_bodies[grasp.bead_index - 1]
    pos, quat = w.tip_pose(arm)
    anchor = w.data.xpos[monitor.layout.anchor_body]
    away = pos - anchor
    away[2] = 0.0
    away /= np.linalg.norm(away)
    start = pos.copy()
    travel = 0.0
    recent: list[float] = []
    while True:
        travel += speed * 1e-3
        if travel > max_travel:
            raise InputError(
                f"{arm}: tip force {np.mean(recent):.2f} N after {max_travel} m pull,"
                f" expected {force} N"
            )
        w.set_target(arm, start + travel * away, quat, grip_closed=True)
        monitor.step()
        recent = [*recent[-19:], float(np.linalg.norm(w.tip_force(arm)))]
        if len(recent) == 20 and np.mean(recent) >= force:
            break
    offset0 = bead_in_tip_frame(w, arm, bead)
    forces, stretch = [], 0.0
    for _ in range(round(hold_time * 1000)):
        # integral force control: the servo sags under load, so nudge the target to keep `force`
        travel += FORCE_GAIN * (force - np.mean(recent)) * 1e-3
        w.set_target(arm, start + travel * away, quat, grip_closed=True)
        monitor.step()
        recent = [*recent[-19:], float(np.linalg.norm(w.tip_force(arm)))]
        forces.append(recent[-1])
        stretch = max(stretch, monitor.layout.stretch(w, grasp.bead_index))
    drift = np.linalg.norm(bead_in_tip_frame(w, arm, bead) - offset0)
    return PullResult(
        float(np.mean(forces)),
        float(np.min(forces)),
        hold_time,
        float(drift / hold_time),
        stretch,
        float(travel),
    )


@dataclass(frozen=True)
class WindingResult:
    """How a winding went.

    peak_turns, final_turns: turns around the wound arm's jaws (absolute values), the most seen
    and after the closing hold; max_force: N, the winding arm's largest tip force; grasp_slip: m,
    how far the grasped bead moved in the winding arm's tip frame; passed_through_jaw,
    passed_through_pad: from the monitor; min_bead_z: m; sim_time, wall-clock-free: s simulated.
    """

    peak_turns: float
    final_turns: float
    max_force: float
    grasp_slip: float
    passed_through_jaw: bool
    passed_through_pad: bool
    min_bead_z: float
    sim_time: float


def wind_around(
    monitor: ThreadMonitor,
    winding_arm: str,
    other_arm: str,
    turns: float,
    *,
    centre: npt.ArrayLike = (-0.02, 0.0),
    radius: float = 0.008,
    height: float = 0.005,
    end_height: float | None = None,
    period: float = 2.0,
    bead_index: int = 76,
    jaw_lift: float = 0.0005,
    start_azimuth: float = 0.75 * np.pi,
    roll_budget: float = 9.0,
    settle_time: float = 0.5,
) -> WindingResult:
    """Wrap the thread `turns` times around `other_arm`'s closed jaws, counter-clockwise from above.

    The other arm rests its closed jaws pointing down at `centre` (x, y, m), their ends
    `jaw_lift` m above the pad so loops cannot slide off. The winding arm picks bead `bead_index`
    (near the free end: a short tail, the rest is the slack the loops use up) and circles the
    jaw axis at `radius` m, its tip `height` m above the pad (4 mm higher at the start,
    descending to `end_height`), one turn per `period` s. Its jaws turn with the circle so the
    thread leaves them pointing at the other instrument; the roll joint allows about 1.5 turns
    of that (`roll_budget` rad), so the
    difference is spread evenly over the circle.
    """
    w = monitor.workcell
    monitor.wound_arm = other_arm
    t0 = w.time
    cx, cy = np.asarray(centre, dtype=float)
    jaw_tip_z = jaw_lift + (JAW_LENGTH - JAW_PIVOT)  # tip site above the jaw ends
    move_tip(monitor, other_arm, (cx, cy, 0.015), TIP_DOWN, 0.5, grip_closed=True)
    # The winding arm comes in with yaw turned half a turn the other way: sweeping it back winds
    # the roll joint toward the end of its range that the circle then unwinds.
    grasp = grasp_thread(
        monitor, winding_arm, bead_index, approach_yaw=grasp_yaw_offset(monitor, bead_index)
    )
    move_tip(monitor, other_arm, (cx, cy, jaw_tip_z), TIP_DOWN, 0.4, grip_closed=True)
    bead = monitor.layout.bead_bodies[bead_index - 1]
    sweep = 2 * np.pi * turns
    kappa = min(1.0, roll_budget / sweep)
    yaw_lead = (1 - kappa) * sweep / 2

    def pose(phi: float, h: float) -> tuple[np.ndarray, float]:
        pos = np.array([cx + radius * np.cos(phi), cy + radius * np.sin(phi), h])
        yaw = start_azimuth + np.pi + yaw_lead + kappa * (phi - start_azimuth)
        return pos, yaw

    pos, yaw = pose(start_azimuth, height + 0.004)
    sweep_tip(
        monitor,
        winding_arm,
        pos,
        (grasp.yaw, yaw - 2 * np.pi * round((yaw - grasp.yaw) / (2 * np.pi))),
        0.8,
        grip_closed=True,
    )
    yaw_offset = 2 * np.pi * round((yaw - grasp.yaw) / (2 * np.pi))
    end_height = height if end_height is None else end_height
    n = round(turns * period * 1000)
    offset0 = bead_in_tip_frame(w, winding_arm, bead)
    max_force, slip = 0.0, 0.0
    for k in range(n):
        s = (k + 1) / n
        pos, yaw = pose(
            start_azimuth + sweep * s,
            height + 0.004 * (1 - min(1, 8 * s)) + (end_height - height) * s,
        )
        w.set_target(winding_arm, pos, yaw_quat(yaw - yaw_offset), grip_closed=True)
        monitor.step()
        max_force = max(max_force, float(np.linalg.norm(w.tip_force(winding_arm))))
        if k % MONITOR_EVERY == 0:
            slip = max(
                slip, float(np.linalg.norm(bead_in_tip_frame(w, winding_arm, bead) - offset0))
            )
    hold(monitor, settle_time)
    monitor.sample()
    return WindingResult(
        peak_turns=float(np.max(np.abs(monitor.turns))),
        final_turns=float(abs(monitor.turns[-1])),
        max_force=max_force,
        grasp_slip=slip,
        passed_through_jaw=monitor.passed_through_jaw,
        passed_through_pad=monitor.passed_through_pad,
        min_bead_z=monitor.min_bead_z,
        sim_time=w.time - t0,
    )


def grasp_yaw_offset(monitor: ThreadMonitor, bead_index: int) -> float:
    """Approach yaw half a turn counter-clockwise of the thread's heading at the bead, rad."""
    return thread_yaw(monitor, bead_index) + np.pi
