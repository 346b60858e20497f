"""The instrument tie after the winding: the wound jaws take the tail, draw it through the loops,
and both instruments pull the knot tight and let go.

The thread is wound around the `wound` arm's jaws, pressed on the pad and pointing down, and
held near its free end by the `holder` arm. The holder lays the tail on the pad, turned across
its strand to the loops; the wound arm slides along the pad (pressed, so the loops cannot come
off its jaw ends) to just beyond the tail's end, turned across it, and opens. Then, as a
surgeon watching the monitor would, it servos: the wound arm turns its open jaws across the
tail (which swings as it is pushed) and the holder moves the tail so its last-but-one bead is
on the jaw axis, a few times; the wound arm closes, and tries again if it holds no bead. Turns
of the wound arm take the shorter way modulo half a turn (the jaws are symmetric) that keeps
its roll joint off its limit: a long clockwise turn there once hit the limit and threw the
jaws off the pad, shedding the loops. The holder lets go and takes the standing strand
(stitch side) next to the loops, drawing it away low, while the wound arm withdraws along its
jaw axis so the loops slide off the jaw ends onto the tail; then both pull apart at a held
force and let go. World frame, metres, seconds, newtons, radians.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from workcell.kinematics import inverse
from workcell.tasks.motions import CLOSE_TIME, GRASP_HEIGHT, OPEN_TIME, hold, jaws_down, move
from workcell.tasks.operator import Phase, TaskContext
from workcell.thread_monitor import JAW_LENGTH, held_beads, jaw_frames, winding_axis

TAIL_TURN = -np.pi / 2  # rad, the holder's turn laying the tail down (clockwise: unwinds roll)
BEYOND_END = 0.0025  # m from the tail's end to the wound jaw axis before the tail goes in
AIMS = 2  # times the wound arm lines up with the tail (the tail moves as it slides)
SLIDE_IN = 0.0035  # m the holder draws the tail back after a missed grasp
TAIL_TRIES = 3  # grasps of the tail before giving up
PUSH_STEPS = 3  # corrections of the tail's place between the open jaws
TAIL_BEADS = 3  # beads at the end of the thread that give the tail's direction
RISE = 0.008  # m the holder rises after letting go
LOOP_RADIUS = 0.004  # m from the jaw axis within which a node belongs to the loops
STANDING_GRASP_GAP = 5  # beads between the loops and the holder's grasp of the standing strand
STANDING_PULL = 0.006  # m the holder draws the standing strand away along the pad
WITHDRAW = 0.020  # m the wound arm backs out along its jaw axis
TIGHTEN_FORCE = 1.5  # N, each instrument's pull while the knot closes
TIGHTEN_GAIN = 0.004  # m/(N s), integral gain of the force loop (the servo sags under load)
TIGHTEN_TIME = 1.2  # s the force is held
TIGHTEN_MAX_TRAVEL = 0.03  # m, furthest each tip moves while tightening
BEAD_ON_PAD = 0.0004  # m, height of a bead centre resting on the pad
ABOVE_BEAD = 0.008  # m above a bead before descending on it


def _heading(v: np.ndarray) -> float:
    return float(np.arctan2(v[1], v[0]))


def _yaw_of(rotation: np.ndarray) -> float:
    """Heading (rad about z) of a world-from-tip rotation's x axis."""
    return _heading(rotation[:, 0])


def _unwinding_turn(yaw_from: float, yaw_to: float) -> float:
    """The turn (rad, in (-2 pi, 0]) from one heading to another, clockwise from above: the way
    that unwinds the roll joint after a counter-clockwise `wind`."""
    return -float((yaw_from - yaw_to) % (2 * np.pi))


def turn_to(
    ctx: TaskContext, arm: str, position: np.ndarray, yaw: float, nominal_s: float
) -> Iterator[None]:
    """Move with the jaws pointing down, turning clockwise (seen from above) to `yaw` (rad)."""
    target = ctx.targets[arm]
    p0, y0 = target.position.copy(), _yaw_of(target.rotation)
    y1 = y0 + _unwinding_turn(y0, yaw)
    n = max(1, round(ctx.duration(nominal_s) * 1000))
    for k in range(n):
        s = (k + 1) / n
        s = s * s * (3 - 2 * s)
        target.position = p0 + s * (position - p0)
        target.rotation = jaws_down(y0 + s * (y1 - y0))
        yield


def _half_turn(angle: float) -> float:
    """The smallest turn (rad, in [-pi/2, pi/2)) equivalent to `angle` for symmetric jaws."""
    return float((angle + np.pi / 2) % np.pi - np.pi / 2)


def _free_turn(ctx: TaskContext, arm: str, goal: np.ndarray, turn: float) -> float:
    """`turn` (rad) or the equivalent one half a turn the other way, whichever keeps `arm`'s
    roll joint off its limit at `goal` (m)."""
    yaw = _yaw_of(ctx.targets[arm].rotation)
    roll = float(ctx.workcell.joint_positions(arm)[3])
    for t in sorted((turn, turn - np.pi, turn + np.pi), key=abs):
        ik = inverse(ctx.workcell.geometry[arm], goal, jaws_down(yaw + t), previous_roll=roll)
        if not ik.limited:
            return t
    return turn


def turn_by(
    ctx: TaskContext, arm: str, position: np.ndarray, turn: float, nominal_s: float
) -> Iterator[None]:
    """Move with the jaws pointing down, turning them by `turn` (rad, counter-clockwise)."""
    target = ctx.targets[arm]
    p0, y0 = target.position.copy(), _yaw_of(target.rotation)
    n = max(1, round(ctx.duration(nominal_s) * 1000))
    for k in range(n):
        s = (k + 1) / n
        s = s * s * (3 - 2 * s)
        target.position = p0 + s * (position - p0)
        target.rotation = jaws_down(y0 + s * turn)
        yield


def loop_beads(ctx: TaskContext, arm: str) -> np.ndarray:
    """Indices (1..N) of the beads wound around `arm`'s jaws, anchor side first."""
    nodes = ctx.layout.nodes(ctx.workcell)
    pivot, z = winding_axis(ctx.workcell, arm)
    rel = nodes - pivot
    along = rel @ z
    radial = np.linalg.norm(rel - along[:, None] * z, axis=1)
    near = (radial < LOOP_RADIUS) & (along > -0.002) & (along < JAW_LENGTH + 0.003)
    return np.flatnonzero(near[1:]) + 1


def _holds(ctx: TaskContext, arm: str) -> bool:
    beads = ctx.layout.nodes(ctx.workcell)[1:]
    return bool(len(held_beads(beads, jaw_frames(ctx.workcell, arm)[0], ctx.layout.radius)))


def _tail_line(ctx: TaskContext) -> tuple[np.ndarray, np.ndarray]:
    """The free end's position (3,) m and its horizontal direction (3,) unit, outward."""
    nodes = ctx.layout.nodes(ctx.workcell)
    d = nodes[-1] - nodes[-1 - TAIL_BEADS]
    d[2] = 0.0
    return nodes[-1].copy(), d / np.linalg.norm(d)


def grasp_tail(holder: str, wound: str) -> Phase:
    """The holder lays the tail on the pad, the wound arm lines up beyond its end and opens, the
    holder pushes the tail between the open jaw ends and the wound arm closes on it."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        held = ctx.targets[holder]
        down = held.position.copy()
        down[2] = BEAD_ON_PAD + GRASP_HEIGHT
        yield from turn_to(ctx, holder, down, _yaw_of(held.rotation) + TAIL_TURN, 0.8)
        pressed_z = float(ctx.targets[wound].position[2])
        for k in range(AIMS):
            end, d = _tail_line(ctx)
            goal = np.r_[(end + BEYOND_END * d)[:2], pressed_z]
            yaw = _yaw_of(ctx.targets[wound].rotation)
            turn = _free_turn(ctx, wound, goal, _half_turn(_heading(d) - yaw))
            yield from turn_by(ctx, wound, goal, turn, 1.5 if k == 0 else 0.6)
        for _ in range(TAIL_TRIES):
            yield from hold(ctx, OPEN_TIME / ctx.time_scale, grip={wound: False})
            for _ in range(PUSH_STEPS):
                # keep the open jaws across the tail, which swings as it is pushed
                yaw = _yaw_of(ctx.targets[wound].rotation)
                turn = _half_turn(_heading(_tail_line(ctx)[1]) - yaw)
                here = ctx.targets[wound].position.copy()
                yield from turn_by(ctx, wound, here, _free_turn(ctx, wound, here, turn), 0.3)
                # servo the bead before the end onto the middle of the open jaws
                pivot, z = winding_axis(ctx.workcell, wound)
                miss = pivot - ctx.bead_position(ctx.layout.segments - 1)
                miss -= (miss @ z) * z
                miss[2] = 0.0
                yield from move(ctx, holder, held.position + miss, None, 0.35)
            yield from hold(ctx, 1.5 * CLOSE_TIME / ctx.time_scale, grip={wound: True})
            if _holds(ctx, wound):
                break
            yield from move(ctx, holder, held.position - SLIDE_IN * _tail_line(ctx)[1], None, 0.3)
        ctx.notes["tail_held"] = float(_holds(ctx, wound))

    return phase


def pull_through(holder: str, wound: str) -> Phase:
    """The holder lets go of the tail and takes the standing strand next to the loops, drawing
    it away along the pad; the wound arm backs out of the loops along its jaw axis, so they
    slide off its jaw ends onto the tail it holds."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        yield from hold(ctx, OPEN_TIME / ctx.time_scale, grip={holder: False})
        yield from move(ctx, holder, ctx.targets[holder].position + [0.0, 0.0, RISE], None, 0.6)
        loops = loop_beads(ctx, wound)
        bead = max(1, int(loops[0]) - STANDING_GRASP_GAP) if len(loops) else 40
        nodes = ctx.layout.nodes(ctx.workcell)
        yaw = _heading(nodes[bead - 1] - nodes[bead + 1])
        p = ctx.bead_position(bead)
        yield from turn_to(ctx, holder, p + [0.0, 0.0, ABOVE_BEAD], yaw, 0.7)
        p = ctx.bead_position(bead)
        yield from move(ctx, holder, p + [0.0, 0.0, GRASP_HEIGHT], jaws_down(yaw), 0.35)
        yield from hold(ctx, CLOSE_TIME / ctx.time_scale, grip={holder: True})
        away = ctx.bead_position(bead) - winding_axis(ctx.workcell, wound)[0]
        away[2] = 0.0
        away /= max(float(np.linalg.norm(away)), 1e-9)
        yield from move(ctx, holder, ctx.targets[holder].position + STANDING_PULL * away, None, 0.8)
        axis = ctx.targets[wound].rotation[:, 2]
        yield from move(ctx, wound, ctx.targets[wound].position - WITHDRAW * axis, None, 3.2)
        ctx.notes["standing_bead"] = bead

    return phase


def tighten(holder: str, wound: str) -> Phase:
    """Both instruments pull apart, horizontally, each holding TIGHTEN_FORCE N on its tip with
    an integral loop on its target (the servos sag under load) for TIGHTEN_TIME s."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        w = ctx.workcell
        a, b = ctx.targets[holder].position, ctx.targets[wound].position
        apart = b - a
        apart[2] = 0.0
        apart /= max(float(np.linalg.norm(apart)), 1e-9)
        # the wound arm comes down to the knot's height first, so both pull along the pad
        low = b.copy()
        low[2] = a[2] + 0.004
        yield from move(ctx, wound, low, None, 0.6)
        starts = {holder: ctx.targets[holder].position.copy(), wound: low}
        signs = {holder: -1.0, wound: 1.0}
        travel = {holder: 0.0, wound: 0.0}
        forces: list[float] = []
        for k in range(round(ctx.duration(TIGHTEN_TIME) * 1000)):
            for arm in (holder, wound):
                force = float(np.linalg.norm(w.tip_force(arm)))
                travel[arm] += TIGHTEN_GAIN * (TIGHTEN_FORCE - force) * 1e-3 * 20
                travel[arm] = float(np.clip(travel[arm], 0.0, TIGHTEN_MAX_TRAVEL))
                ctx.targets[arm].position = starts[arm] + signs[arm] * travel[arm] * apart
                if arm == holder and k % 10 == 0:
                    forces.append(force)
            yield
        ctx.notes["tighten_force_n"] = float(np.mean(forces[len(forces) // 2 :]))

    return phase


def let_go(*arms: str) -> Phase:
    """Open the given arms' jaws and raise them off the thread."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        yield from hold(ctx, OPEN_TIME / ctx.time_scale, grip={arm: False for arm in arms})
        n = max(1, round(ctx.duration(0.5) * 1000))
        starts = {arm: ctx.targets[arm].position.copy() for arm in arms}
        for k in range(n):
            s = (k + 1) / n
            s = s * s * (3 - 2 * s)
            for arm in arms:
                ctx.targets[arm].position = starts[arm] + [0.0, 0.0, 1.5 * RISE * s]
            yield

    return phase
