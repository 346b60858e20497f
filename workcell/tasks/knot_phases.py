"""The instrument tie after the winding: the wound jaws take the tail, the holder strips the loops
off them onto it, and both instruments pull the knot tight and let go.

The thread is wound around the `wound` arm's jaws, pressed on the pad and pointing down, and
held near its free end by the `holder` arm. The holder lays the tail on the pad, turned across
its strand to the loops; the wound arm slides along the pad (pressed, so the loops cannot come
off its jaw ends) to just beyond the tail's end, turned across it, and opens. Then, as a
surgeon watching the monitor would, it servos: the wound arm turns its open jaws across the
tail (which swings as it is pushed) and the holder moves the tail so its last-but-one bead is
on the jaw axis, a few times; the holder lifts the tail a little up the open jaws and the
wound arm closes, and tries again if it holds no bead. Each turn of the wound arm is one of
the three equivalent ones (the jaws are symmetric under half a turn) that brings the jaws back
nearest the heading they had when the line-up began, and keeps the roll joint off its limit (a
long clockwise turn there once hit the limit and threw the jaws off the pad, shedding the
loops). The loop grips the jaws, so a turn of them about their axis winds it on or off; taking
the shortest turn each time, the line-up and the corrections turned the jaws up to 0.8-2.9 rad
from where they began (docs/demonstrations.md, "The tail grasp turns the wound jaws back").

The loops, wound tight, grip the jaws: a coil of two turns on the jaws' polished backs
(friction 0.2) holds about e^(0.2 * 4 pi) = 12 times the pull on its ends, so neither pulling
the standing strand nor backing the jaws out slides it off; it rides up the jaws. So the holder
lets go of the tail, holds its open jaws level across the wound jaws just above the loops, the
tail in the slot between its two jaws, and the wound arm backs out upward through that slot: the
loops are stripped off the jaw ends onto the tail, which passes the slot untouched. The holder
then takes the standing strand (stitch side) beside the knot and both pull apart at a held
force and let go. Letting go, an instrument opens and draws back along its shaft: risen
straight up, the holder's open jaws and inclined shaft lifted the loop beside them, and at the
end the two opened the knot (docs/demonstrations.md, "The instruments let go by drawing back
along their shafts"). Each phase names its motions (`ctx.step`: lay_tail, line_up, slacken, grasp,
slide_in; let_go_tail, fork, strip, unfork, press_again, take_standing; lower, pull), the
ground truth the segmentation and discovery benches score against. World frame, metres,
seconds, newtons, radians.
"""

from __future__ import annotations

from collections.abc import Generator, Iterator

import numpy as np

from workcell.exact import arctan2, cos, dot, norm, sin
from workcell.kinematics import inverse
from workcell.knot_check import threaded_determinant
from workcell.tasks.motions import (
    CLOSE_TIME,
    GRASP_HEIGHT,
    OPEN_TIME,
    hold,
    jaws_down,
    move,
    turn_down,
)
from workcell.tasks.operator import Phase, TaskContext
from workcell.thread_monitor import (
    JAW_LENGTH,
    JAW_PIVOT,
    beads_between_jaws,
    jaw_winding,
    winding_axis,
)
from workcell.workcell import quat_to_mat

TAIL_TURN = -np.pi / 2  # rad, the holder's turn laying the tail down (clockwise: unwinds roll)
BEYOND_END = 0.0025  # m from the tail's end to the wound jaw axis before the tail goes in
AIMS = 2  # times the wound arm lines up with the tail (the tail moves as it slides)
SLIDE_IN = 0.0035  # m the holder draws the tail back after a missed grasp
SLACK_FORCE = 1.1  # N on the holder's tip, at least, over the last SLACK_WINDOW of lining up:
#   the thread from the loops to its grasp is taut, and the holder moves toward the wound jaws
#   (SLACK_STEP at a time, SLACK_STEPS at most) before they open. Seeds that tie stay at 0.94 N
#   or less (knot2 6, knot1 0), so they run as before; it moves on knot1 seeds 4, 6, 7, 12 and
#   knot2 seed 13 (1.25 N), whose bead 76 still creeps out of the holder's jaws. knot1 seed 4
#   ties since (docs/demonstrations.md)
SLACK_WINDOW = 100  # ticks (1 ms each)
SLACK_STEP = 0.001  # m
SLACK_STEPS = 4
TAIL_TRIES = 3  # grasps of the tail before giving up
PUSH_STEPS = 3  # corrections of the tail's place between the open jaws
TAIL_BEADS = 3  # beads at the end of the thread that give the tail's direction
TAIL_LIFT = 0.004  # m the holder raises the tail up the open wound jaws before they close: a
#   bead squeezed at the very jaw ends is swept out by the loops as they are stripped over it
RISE = 0.008  # m the holder draws back along its shaft after letting go of the tail
LOOP_RADIUS = 0.004  # m from the jaw axis within which a node belongs to the loops
FORK_AT = 0.0035  # m from the holder's jaw pivot to the wound jaw axis, for a single loop: its
#   open jaws (0.3 rad each) leave a slot about 2 * 3.5 mm * sin(0.3) = 2.1 mm wide there, wide
#   enough for the held tail; a single loop lies slack on the jaws and squeezes through a wider
#   slot (knot1 seeds 0 and 3 at 7 mm)
FORK_AT_COIL = 0.007  # m, the same for a coil of COIL_TURNS or more: a 4.1 mm slot, wider than
#   the wound jaws (3.3 mm across their backs), narrower than the tight coil around them. In the
#   2.1 mm slot the wound jaws wedged in, spread it and dragged the holder up on its serrated
#   faces, so the coil stalled at the jaw ends (knot2 seeds 1 and 6)
COIL_TURNS = 1.5  # turns wound (peak) from which the loops are a coil
FORK_CLEAR = 0.0022  # m from the top of the loops up to the fork's axis (jaw half-thickness)
FORK_APPROACH = 0.012  # m the fork slides in along its jaws to reach across the wound jaws
FORK_TILTS = (0.0, 0.35, 0.7, 1.0)  # rad below level, tried in turn if the fork cannot be level
STRIP = 0.018  # m the wound arm backs out through the fork (loops start up to 12 mm up its jaws)
STRIP_STEP = 0.003  # m further, each time the loops are still on the jaws after backing out
STRIP_MORE = 4  # such steps at most
STRIPPED_TURNS = 0.5  # turns around the jaws below which the loops are off them. Once the jaws
#   hold the tail this misreads a single loop (0.07 turns with the loop on them); a count of the
#   loop's beads around the jaws instead tied no more (docs/demonstrations.md, "What the strip
#   does to a single loop")
STRIP_TRIES = 2  # forks and strips of a single loop: one that rode up with the jaws (STRIPPED_TURNS
#   or more still on them) is pressed back on the pad with them and stripped again (knot1 seed
#   2 ties). Not a coil: the tail threaded through it still counts as wound after a good strip,
#   and knot2 seed 0, stripped twice, no longer tied
STANDING_NEAR = 0.006  # m (horizontal) from the wound jaw axis within which the thread is knot
STANDING_FAR = 0.010  # m: the holder takes the standing strand at least this far from the knot
STANDING_LOW = 0.002  # m: and where it lies on the pad (bead centre below this): the knot, on
#   the tail the wound jaws hold up, lifts the strand beside it, and a bead taken there in the
#   air is next to the tail, which the holder then took instead (knot2 seed 5)
STANDING_TRIES = 2  # grasps of the standing strand before tightening with what it holds
TIGHTEN_FORCE = 1.5  # N, each instrument's pull while the knot closes
TIGHTEN_GAIN = 0.004  # m/(N s), integral gain of the force loop (the servo sags under load)
TIGHTEN_TIME = 1.2  # s the force is held
TIGHTEN_MAX_TRAVEL = 0.03  # m, furthest each tip moves while tightening
BEAD_ON_PAD = 0.0004  # m, height of a bead centre resting on the pad
ABOVE_BEAD = 0.008  # m above a bead before descending on it


def _heading(v: np.ndarray) -> float:
    return float(arctan2(v[1], v[0]))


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


def _home_turn(ctx: TaskContext, arm: str, goal: np.ndarray, turn: float) -> float:
    """`turn` (rad) or an equivalent one half a turn either way, whichever brings `arm`'s jaws
    back nearest the heading they had when the line-up began and keeps its roll joint off
    its limit at `goal` (m). Counts the turn chosen in `ctx.notes["wound_turned"]` (rad)."""
    yaw = _yaw_of(ctx.targets[arm].rotation)
    roll = float(ctx.workcell.joint_positions(arm)[3])
    turned = float(ctx.notes.get("wound_turned", 0.0))
    chosen = turn
    for t in sorted((turn, turn - np.pi, turn + np.pi), key=lambda t: abs(turned + t)):
        ik = inverse(ctx.workcell.geometry[arm], goal, jaws_down(yaw + t), previous_roll=roll)
        if not ik.limited:
            chosen = t
            break
    ctx.notes["wound_turned"] = turned + chosen
    return chosen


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
    along = dot(rel, z)
    radial = norm(rel - along[:, None] * z, axis=1)
    near = (radial < LOOP_RADIUS) & (along > -0.002) & (along < JAW_LENGTH + 0.003)
    return np.flatnonzero(near[1:]) + 1


def _held(ctx: TaskContext, arm: str) -> list[int]:
    """Indices (1..N) of the beads between `arm`'s jaws."""
    return beads_between_jaws(ctx.workcell, arm, ctx.layout)


def _holds(ctx: TaskContext, arm: str) -> bool:
    return bool(_held(ctx, arm))


def _tail_line(ctx: TaskContext) -> tuple[np.ndarray, np.ndarray]:
    """The free end's position (3,) m and its horizontal direction (3,) unit, outward."""
    nodes = ctx.layout.nodes(ctx.workcell)
    d = nodes[-1] - nodes[-1 - TAIL_BEADS]
    d[2] = 0.0
    return nodes[-1].copy(), d / norm(d)


def _watching(
    ctx: TaskContext, arm: str, motion: Iterator[None]
) -> Generator[None, None, list[float]]:
    """Play `motion`, returning (as a generator) `arm`'s tip force (N) at each of its ticks."""
    forces: list[float] = []
    for _ in motion:
        yield
        forces.append(float(norm(ctx.workcell.tip_force(arm))))
    return forces


def grasp_tail(holder: str, wound: str) -> Phase:
    """The holder lays the tail on the pad, the wound arm lines up beyond its end and opens, the
    holder pushes the tail between the open jaw ends and the wound arm closes on it. If the
    thread from the loops to the holder's grasp is taut once lined up (SLACK_FORCE), the holder
    first moves toward the wound jaws until it is not."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        held = ctx.targets[holder]
        down = held.position.copy()
        down[2] = BEAD_ON_PAD + GRASP_HEIGHT
        ctx.notes["tail_bead"] = min(_held(ctx, holder), default=ctx.layout.segments - 4)
        ctx.step("lay_tail")
        yield from turn_to(ctx, holder, down, _yaw_of(held.rotation) + TAIL_TURN, 0.8)
        pressed_z = float(ctx.targets[wound].position[2])
        ctx.notes["wound_turned"] = 0.0
        ctx.step("line_up")
        for k in range(AIMS):
            end, d = _tail_line(ctx)
            goal = np.r_[(end + BEYOND_END * d)[:2], pressed_z]
            yaw = _yaw_of(ctx.targets[wound].rotation)
            turn = _home_turn(ctx, wound, goal, _half_turn(_heading(d) - yaw))
            motion = turn_by(ctx, wound, goal, turn, 1.5 if k == 0 else 0.6)
            forces = yield from _watching(ctx, holder, motion)
        for _ in range(SLACK_STEPS):
            if min(forces[-SLACK_WINDOW:]) < SLACK_FORCE:
                break
            ctx.step("slacken")
            toward = winding_axis(ctx.workcell, wound)[0] - held.position
            toward[2] = 0.0
            toward /= max(float(norm(toward)), 1e-9)
            motion = move(ctx, holder, held.position + SLACK_STEP * toward, None, 0.3)
            forces = yield from _watching(ctx, holder, motion)
        for _ in range(TAIL_TRIES):
            ctx.step("grasp")  # open, aim the tail between the jaws, close (as any grasp)
            yield from hold(ctx, OPEN_TIME / ctx.time_scale, grip={wound: False})
            for _ in range(PUSH_STEPS):
                # keep the open jaws across the tail, which swings as it is pushed
                yaw = _yaw_of(ctx.targets[wound].rotation)
                turn = _half_turn(_heading(_tail_line(ctx)[1]) - yaw)
                here = ctx.targets[wound].position.copy()
                yield from turn_by(ctx, wound, here, _home_turn(ctx, wound, here, turn), 0.3)
                # servo the bead before the end onto the middle of the open jaws
                pivot, z = winding_axis(ctx.workcell, wound)
                miss = pivot - ctx.bead_position(ctx.layout.segments - 1)
                miss -= dot(miss, z) * z
                miss[2] = 0.0
                yield from move(ctx, holder, held.position + miss, None, 0.35)
            yield from move(ctx, holder, held.position + [0.0, 0.0, TAIL_LIFT], None, 0.3)
            yield from hold(ctx, 1.5 * CLOSE_TIME / ctx.time_scale, grip={wound: True})
            if _holds(ctx, wound):
                break
            ctx.step("slide_in")
            yield from move(ctx, holder, held.position - [0.0, 0.0, TAIL_LIFT], None, 0.3)
            yield from move(ctx, holder, held.position - SLIDE_IN * _tail_line(ctx)[1], None, 0.3)
        tail_beads = _held(ctx, wound)
        ctx.notes["tail_held"] = float(bool(tail_beads))
        pivot, z = winding_axis(ctx.workcell, wound)
        nodes = ctx.layout.nodes(ctx.workcell)
        # whether stripping the loops now would tie (0: the wound jaws hold no bead)
        ctx.notes["threaded_determinant"] = (
            float(threaded_determinant(nodes, max(tail_beads), pivot, z)) if tail_beads else 0.0
        )

    return phase


def _withdrawal(ctx: TaskContext, arm: str) -> np.ndarray:
    """Unit vector (3,) from `arm`'s tip target toward its trocar: back along the shaft."""
    back = ctx.workcell.geometry[arm].trocar - ctx.targets[arm].position
    return back / max(float(norm(back)), 1e-9)


def _fork_pose(
    ctx: TaskContext, holder: str, wound: str, crossing: np.ndarray, fork_at: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """The holder's tip position (3,) m and world-from-tip rotation (3, 3) that hold its open
    jaws across the wound jaws at `crossing` (a point of their axis, m), `fork_at` m from the
    holder's jaw pivot, the slot between them along the tail the wound jaws hold: level if the
    holder's wrist allows it, pointing along the tail's long side if it can, tilted down
    (FORK_TILTS) if it must. None if unreachable."""
    w = ctx.workcell
    across = quat_to_mat(w.tip_pose(wound)[1])[:, 0]  # the held thread lies along this axis
    across[2] = 0.0
    across /= norm(across)
    nodes = ctx.layout.nodes(w)
    grasp = max(_held(ctx, wound), default=ctx.layout.segments - 1)
    if dot(nodes[max(grasp - 2, 1)] - nodes[grasp], across) < 0:
        across = -across
    roll = float(w.joint_positions(holder)[3])
    for tilt in FORK_TILTS:
        for sign in (1.0, -1.0):
            # the open jaws are symmetric: turned half a turn about their axis they make the
            # same fork, and one of the two keeps the roll joint (wound up by the winding) off
            # its stop where the other does not
            for flip in (1.0, -1.0):
                side = flip * np.array([-across[1], across[0], 0.0])
                z = sign * cos(tilt) * across - np.array([0.0, 0.0, sin(tilt)])
                rotation = np.column_stack([np.cross(side, z), side, z])
                tip = crossing + (JAW_PIVOT - fork_at) * z
                if not inverse(w.geometry[holder], tip, rotation, previous_roll=roll).limited:
                    ctx.notes["fork_tilt"], ctx.notes["fork_sign"] = tilt, sign
                    ctx.notes["fork_flip"] = flip
                    return tip, rotation
    return None


def _standing_bead(ctx: TaskContext, wound: str) -> int:
    """The bead on the stitch side of the knot nearest to it that is at least STANDING_FAR m
    from it (horizontally) and lies on the pad."""
    nodes = ctx.layout.nodes(ctx.workcell)
    pivot = winding_axis(ctx.workcell, wound)[0]
    distance = norm((nodes - pivot)[:, :2], axis=1)
    tail = int(ctx.notes.get("tail_bead", ctx.layout.segments - 4))
    near = np.flatnonzero(distance[:tail] < STANDING_NEAR)
    knot = int(near[0]) if len(near) else tail // 2
    far = np.flatnonzero((distance[:knot] > STANDING_FAR) & (nodes[:knot, 2] < STANDING_LOW))
    return max(1, int(far[-1])) if len(far) else max(1, knot - 5)


def _fork_and_strip(ctx: TaskContext, holder: str, wound: str) -> Generator[None, None, bool]:
    """The holder's open jaws across the wound jaws just above the loops, the wound arm backs out
    through them and the holder moves away. Returns (as a generator) whether the fork was
    reachable; if not, the wound arm backs out anyway and the tie fails visibly."""
    pivot, z = winding_axis(ctx.workcell, wound)
    nodes = ctx.layout.nodes(ctx.workcell)
    tail = int(ctx.notes.get("tail_bead", ctx.layout.segments - 4))
    coil = [b for b in loop_beads(ctx, wound) if b < tail]
    top = float(nodes[coil, 2].max()) if coil else pivot[2]
    crossing = pivot + (top + FORK_CLEAR - pivot[2]) / z[2] * z
    coiled = ctx.notes.get("winding_turns", 0.0) >= COIL_TURNS
    fork = _fork_pose(ctx, holder, wound, crossing, FORK_AT_COIL if coiled else FORK_AT)
    ctx.notes["fork_reached"] = float(fork is not None)
    axis = ctx.targets[wound].rotation[:, 2]
    if fork is None:
        ctx.step("strip")
        yield from move(ctx, wound, ctx.targets[wound].position - STRIP * axis, None, 2.5)
        return False
    tip, rotation = fork
    out = tip - FORK_APPROACH * rotation[:, 2]
    ctx.step("fork")
    yield from move(ctx, holder, out + [0.0, 0.0, ABOVE_BEAD], rotation, 1.0)
    yield from move(ctx, holder, out, rotation, 0.4)
    yield from move(ctx, holder, tip, rotation, 0.6)
    ctx.step("strip")
    yield from move(ctx, wound, ctx.targets[wound].position - STRIP * axis, None, 2.5)
    for _ in range(STRIP_MORE):  # the loops may hold the jaws back: watch and go on
        if abs(jaw_winding(ctx.workcell, wound, ctx.layout)) < STRIPPED_TURNS:
            break
        back = ctx.targets[wound].position - STRIP_STEP * axis
        yield from move(ctx, wound, back, None, 0.5)
    ctx.step("unfork")
    yield from move(ctx, holder, out + [0.0, 0.0, ABOVE_BEAD], rotation, 0.8)
    return True


def pull_through(holder: str, wound: str) -> Phase:
    """The holder lets go of the tail and holds its open jaws level across the wound jaws just
    above the loops, the held tail in the slot between them; the wound arm backs out through
    the slot, so the loops are stripped off its jaw ends onto the tail. Then the holder takes
    the standing strand beside the knot."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        ctx.step("let_go_tail")
        yield from hold(ctx, OPEN_TIME / ctx.time_scale, grip={holder: False})
        back = RISE * _withdrawal(ctx, holder)
        yield from move(ctx, holder, ctx.targets[holder].position + back, None, 0.6)
        pressed = ctx.targets[wound].position.copy()
        coiled = ctx.notes.get("winding_turns", 0.0) >= COIL_TURNS
        for attempt in range(1 if coiled else STRIP_TRIES):
            if attempt:
                # the loop rode up with the jaws: down onto the pad with it, fork and strip again
                ctx.step("press_again")
                yield from move(ctx, wound, pressed, None, 1.5)
            forked = yield from _fork_and_strip(ctx, holder, wound)
            stripped = abs(jaw_winding(ctx.workcell, wound, ctx.layout)) < STRIPPED_TURNS
            if not forked or stripped:
                break
        ctx.notes["strip_attempts"] = attempt + 1
        for _ in range(STANDING_TRIES):
            ctx.step("take_standing")
            bead = _standing_bead(ctx, wound)
            nodes = ctx.layout.nodes(ctx.workcell)
            yaw = _heading(nodes[bead - 1] - nodes[bead + 1])
            p = ctx.bead_position(bead)
            # blended from the fork's pose, not a jump of the target to jaws down
            yield from turn_down(ctx, holder, p + [0.0, 0.0, ABOVE_BEAD], (yaw, yaw), 0.9)
            p = ctx.bead_position(bead)
            yield from move(ctx, holder, p + [0.0, 0.0, GRASP_HEIGHT], jaws_down(yaw), 0.35)
            yield from hold(ctx, CLOSE_TIME / ctx.time_scale, grip={holder: True})
            ctx.notes["standing_bead"] = bead
            if _holds(ctx, holder):
                break
            yield from hold(ctx, OPEN_TIME / ctx.time_scale, grip={holder: False})

    return phase


def tighten(holder: str, wound: str) -> Phase:
    """Both instruments pull apart, horizontally, each holding TIGHTEN_FORCE N on its tip with
    an integral loop on its target (the servos sag under load) for TIGHTEN_TIME s."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        w = ctx.workcell
        a, b = ctx.targets[holder].position, ctx.targets[wound].position
        apart = b - a
        apart[2] = 0.0
        apart /= max(float(norm(apart)), 1e-9)
        # the wound arm comes down to the knot's height first, so both pull along the pad
        low = b.copy()
        low[2] = a[2] + 0.004
        ctx.step("lower")
        yield from move(ctx, wound, low, None, 0.6)
        starts = {holder: ctx.targets[holder].position.copy(), wound: low}
        signs = {holder: -1.0, wound: 1.0}
        travel = {holder: 0.0, wound: 0.0}
        forces: list[float] = []
        ctx.step("pull")
        for k in range(round(ctx.duration(TIGHTEN_TIME) * 1000)):
            for arm in (holder, wound):
                force = float(norm(w.tip_force(arm)))
                travel[arm] += TIGHTEN_GAIN * (TIGHTEN_FORCE - force) * 1e-3 * 20
                travel[arm] = float(np.clip(travel[arm], 0.0, TIGHTEN_MAX_TRAVEL))
                ctx.targets[arm].position = starts[arm] + signs[arm] * travel[arm] * apart
                if arm == holder and k % 10 == 0:
                    forces.append(force)
            yield
        ctx.notes["tighten_force_n"] = float(np.mean(forces[len(forces) // 2 :]))

    return phase


def let_go(*arms: str) -> Phase:
    """Open the given arms' jaws and draw them back 1.5 RISE m along their shafts."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        yield from hold(ctx, OPEN_TIME / ctx.time_scale, grip={arm: False for arm in arms})
        n = max(1, round(ctx.duration(0.5) * 1000))
        starts = {arm: ctx.targets[arm].position.copy() for arm in arms}
        backs = {arm: _withdrawal(ctx, arm) for arm in arms}
        for k in range(n):
            s = (k + 1) / n
            s = s * s * (3 - 2 * s)
            for arm in arms:
                ctx.targets[arm].position = starts[arm] + 1.5 * RISE * s * backs[arm]
            yield

    return phase
