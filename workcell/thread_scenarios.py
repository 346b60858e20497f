"""Scripted thread handling on a `Workcell`: grasp, pull and wind, driven through `set_target`.

Everything is in the world frame (z up, origin at the centre of the pad's top surface), metres,
seconds and newtons. Each scenario steps the simulation itself and returns a small frozen result;
a `ThreadMonitor` watches the thread while it runs (thread below the pad, a bead inside a jaw, a
segment through a jaw, the winding count around the other instrument's jaws).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workcell.exact import dot, norm
from workcell.exceptions import InputError
from workcell.tasks import primitives as p
from workcell.tasks.direct import run_direct
from workcell.thread_monitor import ThreadMonitor
from workcell.workcell import Workcell, quat_to_mat

FORCE_GAIN = 0.02  # m/(N s), integral gain holding a pull force (about 230 N/m at the tip)


def bead_in_tip_frame(workcell: Workcell, arm: str, bead_body: int) -> np.ndarray:
    """(3,) position of a bead in `arm`'s tip frame, metres."""
    pos, quat = workcell.tip_pose(arm)
    return dot(quat_to_mat(quat).T, workcell.data.xpos[bead_body] - pos)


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


def grasp_thread(monitor: ThreadMonitor, arm: str, bead_index: int) -> Grasp:
    """Pick bead `bead_index` off the pad with `arm` and lift it (the task primitives `grasp`
    and `lift`: jaws down across the thread, lifted 6 mm and 4 mm toward the stitch).

    Raises:
        InputError: bead_index outside 1..N.
    """
    layout = monitor.layout
    if not 1 <= bead_index <= layout.segments:
        raise InputError(f"bead_index {bead_index} outside 1..{layout.segments}")
    operator = run_direct(monitor, [("grasp", p.grasp(arm, bead_index)), ("lift", p.lift(arm))])
    bead = layout.bead_bodies[bead_index - 1]
    yaw = operator.ctx.notes[f"grasp_yaw_{arm}"]
    return Grasp(arm, bead_index, bead_in_tip_frame(monitor.workcell, arm, bead), yaw)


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
    away /= norm(away)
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
        recent = [*recent[-19:], float(norm(w.tip_force(arm)))]
        if len(recent) == 20 and np.mean(recent) >= force:
            break
    offset0 = bead_in_tip_frame(w, arm, bead)
    forces, stretch = [], 0.0
    for _ in range(round(hold_time * 1000)):
        # integral force control: the servo sags under load, so nudge the target to keep `force`
        travel += FORCE_GAIN * (force - float(np.mean(recent))) * 1e-3
        w.set_target(arm, start + travel * away, quat, grip_closed=True)
        monitor.step()
        recent = [*recent[-19:], float(norm(w.tip_force(arm)))]
        forces.append(recent[-1])
        stretch = max(stretch, monitor.layout.stretch(w, grasp.bead_index))
    drift = norm(bead_in_tip_frame(w, arm, bead) - offset0)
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
