"""Scripted thread handling on a `Workcell`: grasp, pull and wind, driven through `set_target`.

Everything is in the world frame (z up, origin at the centre of the pad's top surface), metres,
seconds and newtons. Each scenario steps the simulation itself and returns a small frozen result;
a `ThreadMonitor` watches the thread while it runs (thread below the pad, a bead inside a jaw, a
segment through a jaw, the winding count around the other instrument's jaws).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from workcell.exceptions import InputError
from workcell.thread_monitor import ThreadMonitor
from workcell.workcell import Workcell, mat_to_quat, quat_to_mat

TIP_DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # wxyz: jaws pointing down, opening along world y
GRASP_HEIGHT = 0.0012  # m, tip site above a bead centre when closing on it
CLOSE_TIME = 0.4  # s for the jaw ramp to close on the thread (JAW_SPEED in workcell.py)
FORCE_GAIN = 0.02  # m/(N s), integral gain holding a pull force (about 230 N/m at the tip)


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
    goal_pos = np.asarray(pos, dtype=float)
    goal_quat = np.asarray(quat, dtype=float)
    goal_quat = goal_quat / np.linalg.norm(goal_quat)
    n = max(1, round(duration * 1000))
    for k in range(n):
        s = (k + 1) / n
        s = s * s * (3 - 2 * s)
        w.set_target(
            arm,
            start_pos + s * (goal_pos - start_pos),
            _slerp(start_quat, goal_quat, s),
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
        travel += FORCE_GAIN * (force - float(np.mean(recent))) * 1e-3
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
    and after the closing hold; passed_through_jaw, passed_through_pad: from the monitor;
    min_bead_z: m; sim_time: s simulated.
    """

    peak_turns: float
    final_turns: float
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
    centre: tuple[float, float] = (-0.02, 0.0),
    bead_index: int = 76,
    radius: float = 0.008,
    period: float = 2.0,
) -> WindingResult:
    """Wrap the thread `turns` times around `other_arm`'s closed jaws, pressed on the pad at
    `centre` (x, y m), with the task primitives of `workcell.tasks` (no variation): place the
    jaws, grasp bead `bead_index`, lift, press the jaws, wind at `radius` m, `period` s a turn.
    """
    from workcell.tasks import primitives as p
    from workcell.tasks.direct import run_direct

    w = monitor.workcell
    monitor.wound_arm = other_arm
    t0 = w.time
    run_direct(
        monitor,
        [
            ("place_jaws", p.place_jaws(other_arm, centre, press=False)),
            ("grasp", p.grasp(winding_arm, bead_index, approach_turn=np.pi)),
            ("lift", p.lift(winding_arm)),
            ("press_jaws", p.place_jaws(other_arm, None, press=True)),
            ("wind", p.wind(winding_arm, other_arm, turns, radius=radius, period=period)),
        ],
    )
    monitor.sample()
    return WindingResult(
        peak_turns=float(np.max(np.abs(monitor.turns))),
        final_turns=float(abs(monitor.turns[-1])),
        passed_through_jaw=monitor.passed_through_jaw,
        passed_through_pad=monitor.passed_through_pad,
        min_bead_z=monitor.min_bead_z,
        sim_time=w.time - t0,
    )
