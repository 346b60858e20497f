"""The task primitives: each a phase (a generator function of the task context).

Shared by the tasks in `library.py`: grasp, lift, release, hand over, pull taut and wind. They
read the thread's position when they start, as an operator looking at the scene would.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from workcell.exact import arctan2, cos, norm, sin
from workcell.kinematics import inverse
from workcell.tasks.motions import (
    CLOSE_TIME,
    GRASP_HEIGHT,
    OPEN_TIME,
    hold,
    jaws_down,
    jitter,
    move,
    turn_down,
)
from workcell.tasks.operator import Phase, TaskContext
from workcell.thread_monitor import JAW_LENGTH, JAW_PIVOT, held_beads, jaw_frames, jaw_winding

ABOVE = 0.010  # m above a bead before descending on it
JAW_PRESS = -0.0002  # m: the wound instrument presses its jaw ends this far into the pad
WIND_HEIGHT = 0.005  # m, the winder's tip above the pad while it circles
WIND_HEIGHT_ONE_THROW = 0.010  # m, the same for a single throw (under 1.5 turns): its one loop
#   must lie up the jaws, above where they take the tail (2-4 mm up their faces), or the tail
#   is not threaded through it; wound at 5 mm it lies loose on the pad around the jaw ends
#   (knot1 tied on none of seeds 0-11), at 10 mm 0.4-9 mm up the jaws. A second turn stacks
#   above the first by itself (knot2 at 10 mm: no more knots)
ONE_THROW_TURNS = 1.5  # turns below which a winding is a single throw
WIND_ENOUGH_ONE_THROW = 0.78  # turns: a single throw wound less than this when its circle ends
#   goes on round (issue 3's bar, 0.75, and a margin for the 10 ms sampling): knot1 seeds 10
#   and 11 ended at 0.71 and wind 0.83 and 0.92 with 0.03 and 0.08 turns more. Not for two
#   throws: knot2 seed 10 (1.47) circled 0.3 turns more and lost its coil (1.46, 0.13 at the end)
WIND_MORE = 0.3  # turns circled on at most
WIND_TAKE_AZIMUTH = 0.35  # rad, at most, the circle's start moves by in a further take
WIND_TAKE_RADIUS = 0.15  # of the radius, at most, it widens or narrows by
WIND_TAKE_HEIGHT = 0.0015  # m, at most, it rises or sinks by
WIND_ROLL_MARGIN = 0.1  # rad the winder's roll joint keeps from its stops on the way to the
#   circle's start. A target past a stop is clamped, which swings the tip millimetres off its
#   path: knot1 seed 8's was clamped for 46 % of its winding's first second, the tips 3.6 mm
#   apart across the pad. 9 of knot1's 20 seeds were clamped in their winding's first second
#   (none of knot2's). So the circle starts where the wrist allows
WIND_START_SHIFT = 1.2  # rad the circle's start moves by at most for that


def thread_heading(ctx: TaskContext, bead: int) -> float:
    """Heading (rad about z) from bead `bead` toward the stitch side of the thread, now."""
    nodes = ctx.layout.nodes(ctx.workcell)
    d = nodes[bead - 1] - nodes[min(bead + 1, len(nodes) - 1)]
    return float(arctan2(d[1], d[0]))


def grasp(arm: str, bead: int, *, approach_turn: float = 0.0) -> Phase:
    """Pick bead `bead` off the pad: over it, down, close the jaws.

    `approach_turn` (rad) makes the jaws arrive turned and turn back over the bead, winding the
    roll joint for a later circle. Leaves the grasp heading in ctx.notes["grasp_yaw_<arm>"].
    """

    def phase(ctx: TaskContext) -> Iterator[None]:
        p = ctx.bead_position(bead)
        yaw = thread_heading(ctx, bead)
        above = p + [0.0, 0.0, ABOVE] + jitter(ctx, f"grasp-{arm}-{bead}", 0.002)
        yield from turn_down(ctx, arm, above, (yaw + approach_turn, yaw), 0.7)
        p = ctx.bead_position(bead)  # the thread may have moved meanwhile
        yield from move(ctx, arm, p + [0.0, 0.0, GRASP_HEIGHT], jaws_down(yaw), 0.35)
        yield from hold(ctx, CLOSE_TIME / ctx.time_scale, grip={arm: True})
        ctx.notes[f"grasp_yaw_{arm}"] = yaw

    return phase


def lift(arm: str, *, height: float = 0.006, slack: float = 0.004) -> Phase:
    """Raise the held thread `height` m, moving `slack` m toward the stitch so it does not tug."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        yaw = ctx.notes.get(f"grasp_yaw_{arm}", 0.0)
        toward = np.array([cos(yaw), sin(yaw), 0.0])
        goal = ctx.targets[arm].position + [0.0, 0.0, height] + slack * toward
        yield from move(ctx, arm, goal, None, 0.5)

    return phase


def place_jaws(
    arm: str,
    centre_xy: tuple[float, float] | None,
    *,
    press: bool,
    keep_clear: float = 0.010,
    max_from_stitch: float = 0.09,
) -> Phase:
    """Bring `arm`'s closed jaws, pointing down, over a point of the task frame (nominal m), at
    least `keep_clear` m from the thread (jaws on the thread would pin it to the pad) and at
    most `max_from_stitch` m from the stitch (the loops need the thread beyond it); with
    `press`, down onto the pad (ends JAW_PRESS into it) so loops cannot slide off them. With
    `centre_xy` None, the point chosen by the last call. The point goes to ctx.notes."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        if centre_xy is None:
            cx, cy = ctx.notes["jaw_x"], ctx.notes["jaw_y"]
        else:
            cx, cy = ctx.variation.to_world(centre_xy)
            beads = ctx.layout.nodes(ctx.workcell)[:, :2]
            reach = np.array([cx, cy]) - beads[0]
            if norm(reach) > max_from_stitch:
                cx, cy = beads[0] + reach * (max_from_stitch / norm(reach))
            gap = np.array([cx, cy]) - beads
            nearest = int(np.argmin(norm(gap, axis=1)))
            distance = float(norm(gap[nearest]))
            if distance < keep_clear:
                away = gap[nearest] / max(distance, 1e-9)
                cx, cy = beads[nearest] + keep_clear * away
            ctx.notes["jaw_x"], ctx.notes["jaw_y"] = float(cx), float(cy)
        z = JAW_PRESS + (JAW_LENGTH - JAW_PIVOT) if press else 0.015
        yield from turn_down(
            ctx, arm, [cx, cy, z], (0.0, 0.0), 0.5 if press else 0.6, grip_closed=True
        )

    return phase


def release(arm: str, *, rise: float = 0.012) -> Phase:
    """Open the jaws and move up out of the way."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        yield from hold(ctx, OPEN_TIME / ctx.time_scale, grip={arm: False})
        yield from move(ctx, arm, ctx.targets[arm].position + [0.0, 0.0, rise], None, 0.4)

    return phase


def carry(
    arm: str,
    nominal_xy: tuple[float, float],
    height: float,
    nominal_s: float = 0.8,
    *,
    slack: float = 0.008,
) -> Phase:
    """Move a held thread to a point of the task frame (nominal x, y m) at `height` m, or as
    near to it as the thread allows: at least `slack` m short of the held length from the
    stitch (a taut thread would pull out of the grasp)."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        xy = ctx.variation.to_world(nominal_xy) + jitter(ctx, f"carry-{arm}", 0.002)[:2]
        bead = held_bead(ctx, arm)
        if bead is not None:
            stitch = ctx.layout.nodes(ctx.workcell)[0]
            room = float(ctx.layout.rest_lengths[:bead].sum()) - slack
            horizontal = np.sqrt(max(room**2 - (height - stitch[2]) ** 2, 0.0))
            reach = xy - stitch[:2]
            if norm(reach) > horizontal:
                xy = stitch[:2] + reach * (horizontal / norm(reach))
        yield from move(ctx, arm, [xy[0], xy[1], height], None, nominal_s)

    return phase


def grasp_beside(arm: str, holder: str, *, beads_away: int = 3) -> Phase:
    """Grasp the thread `beads_away` beads from where `holder` holds it (toward the stitch when
    positive), from above, in mid-air."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        beads = ctx.layout.nodes(ctx.workcell)[1:]
        held = held_beads(beads, jaw_frames(ctx.workcell, holder)[0], ctx.layout.radius)
        centre = int(held.mean()) + 1 if len(held) else 40
        bead = int(np.clip(centre - beads_away, 1, ctx.layout.segments))
        p = ctx.bead_position(bead)
        yaw = thread_heading(ctx, bead)
        yield from turn_down(ctx, arm, p + [0.0, 0.0, ABOVE], (yaw, yaw), 0.7)
        yield from move(ctx, arm, ctx.bead_position(bead) + [0, 0, GRASP_HEIGHT], None, 0.35)
        yield from hold(ctx, CLOSE_TIME / ctx.time_scale, grip={arm: True})

    return phase


def held_bead(ctx: TaskContext, arm: str) -> int | None:
    """Index (1..N) of the bead `arm` holds now, or None."""
    beads = ctx.layout.nodes(ctx.workcell)[1:]
    held = held_beads(beads, jaw_frames(ctx.workcell, arm)[0], ctx.layout.radius)
    return int(round(held.mean())) + 1 if len(held) else None


def pull_taut(
    arm: str, *, swing: float = 0.0, extra: float = 0.003, height: float = 0.010
) -> Phase:
    """Draw the held thread straight from the stitch: to `extra` m beyond the held length from
    the stitch, in the direction of the tip turned by `swing` rad about the stitch; then hold
    0.5 s (nominal), a wait: the step's label ends with the move."""

    def phase(ctx: TaskContext) -> Iterator[None]:
        bead = held_bead(ctx, arm) or ctx.layout.segments // 2
        stitch = ctx.layout.nodes(ctx.workcell)[0]
        length = float(ctx.layout.rest_lengths[:bead].sum())
        tip = ctx.targets[arm].position
        h = float(arctan2(tip[1] - stitch[1], tip[0] - stitch[0])) + swing
        reach = np.sqrt(max((length + extra) ** 2 - height**2, 0.0))
        goal = stitch + reach * np.array([cos(h), sin(h), 0.0])
        goal[2] = height
        yield from move(ctx, arm, goal, None, 1.2)
        ctx.wait()  # the thread is taut: hold it so (no motion, so no step label)
        yield from hold(ctx, 0.5)

    return phase


def _past_stops(ctx: TaskContext, arm: str, way: list[tuple[np.ndarray, float]]) -> float:
    """How far (rad) the roll joint `arm`'s poses along `way` ((tip position m, jaws-down yaw
    rad) pairs) ask for passes its stops, less WIND_ROLL_MARGIN: positive past the upper one,
    negative past the lower, 0 within. Each pose's roll is taken nearest the one before (the
    inverse kinematics before clamping), from the roll now."""
    geometry = ctx.workcell.geometry[arm]
    lo, hi = geometry.joint_ranges[3]
    roll = float(ctx.workcell.joint_positions(arm)[3])
    rolls = []
    for position, yaw in way:
        roll = float(inverse(geometry, position, jaws_down(yaw), previous_roll=roll).requested[3])
        rolls.append(roll)
    above = max(0.0, max(rolls) - (hi - WIND_ROLL_MARGIN))
    return above - max(0.0, (lo + WIND_ROLL_MARGIN) - min(rolls))


def wind(
    winder: str,
    other: str,
    turns: float,
    *,
    radius: float = 0.008,
    height: float | None = None,
    period: float = 2.0,
    start_azimuth: float = 0.75 * np.pi,
    roll_budget: float = 9.0,
) -> Phase:
    """Wrap the thread held by `winder` `turns` times around `other`'s closed jaws, pressed on
    the pad where `place_jaws` put them, counter-clockwise from above.

    The winder's jaws turn with the circle so the thread leaves them toward the other
    instrument; the roll joint allows about 1.5 turns of that (`roll_budget` rad, wound up by a
    grasp with `approach_turn=pi`), so the rest is spread over the circle. The winder circles
    `height` m above the pad (default WIND_HEIGHT, or WIND_HEIGHT_ONE_THROW for a single
    throw). A single throw wound less than WIND_ENOUGH_ONE_THROW turns when the circle ends goes
    on round, WIND_MORE turns at most. A further take of the winding (`ctx.take`,
    `rehearsal.py`) starts the circle elsewhere and makes it wider or narrower, higher or lower
    (WIND_TAKE_*), as an operator trying again would. The circle starts where the winder's roll
    joint reaches it off its stops (WIND_ROLL_MARGIN), moved on round by up to WIND_START_SHIFT
    rad, in ctx.notes["winding_start_shift"]. Leaves the peak and final winding (turns) in
    ctx.notes["winding_turns"] and ["winding_turns_end"], the turns circled on in
    ["winding_more_turns"].
    """
    one_throw = turns < ONE_THROW_TURNS
    if height is None:
        height = WIND_HEIGHT_ONE_THROW if one_throw else WIND_HEIGHT

    def phase(ctx: TaskContext) -> Iterator[None]:
        cx, cy = ctx.notes["jaw_x"], ctx.notes["jaw_y"]
        az0 = ctx.variation.heading(start_azimuth)
        r, h0 = radius, height
        if ctx.take:  # performed again (rehearsal.py): where it starts, how wide, how high
            draw = ctx.rng("wind")
            az0 += draw.uniform(-WIND_TAKE_AZIMUTH, WIND_TAKE_AZIMUTH)
            r *= draw.uniform(1 - WIND_TAKE_RADIUS, 1 + WIND_TAKE_RADIUS)
            h0 += draw.uniform(-WIND_TAKE_HEIGHT, WIND_TAKE_HEIGHT)
        sweep = 2 * np.pi * turns
        grasp_yaw = ctx.notes.get(f"grasp_yaw_{winder}", 0.0)
        here = ctx.targets[winder].position.copy()

        kappa = min(1.0, roll_budget / sweep)  # the jaws' share of the circle's turn
        lead = (1 - kappa) * sweep / 2

        def pose(phi: float, h: float) -> tuple[np.ndarray, float]:
            pos = np.array([cx + r * cos(phi), cy + r * sin(phi), h])
            return pos, az0 + np.pi + lead + kappa * (phi - az0)

        # whole turns between the grasp's yaw and the circle's: read at the unshifted start and
        # kept, so that the shift below takes exactly the overshoot off the roll
        offset = 2 * np.pi * round((pose(az0, h0)[1] - grasp_yaw) / (2 * np.pi))
        # start where the wrist allows: if the roll would pass its stop on the way to the
        # circle's start, the circle starts later (or earlier) by as much
        start, yaw0 = pose(az0, h0 + 0.004)
        way = [
            (here + s * (start - here), grasp_yaw + s * (yaw0 - offset - grasp_yaw))
            for s in np.linspace(0.0, 1.0, 9)[1:]
        ]
        shift = float(np.clip(_past_stops(ctx, winder, way), -WIND_START_SHIFT, WIND_START_SHIFT))
        az0 += shift
        ctx.notes["winding_start_shift"] = shift

        def steer(phi: float, h: float) -> None:
            pos, yaw = pose(phi, h)
            ctx.targets[winder].position = pos
            ctx.targets[winder].rotation = jaws_down(yaw - offset)

        def wound() -> float:
            return abs(jaw_winding(ctx.workcell, other, ctx.layout))

        pos, yaw = pose(az0, h0 + 0.004)
        yield from turn_down(ctx, winder, pos, (grasp_yaw, yaw - offset), 0.8)
        n = round(turns * ctx.duration(period) * 1000)
        peak = 0.0
        for k in range(n):
            s = (k + 1) / n
            steer(az0 + sweep * s, h0 + 0.004 * (1 - min(1.0, 8 * s)))
            if k % 10 == 0:
                peak = max(peak, wound())
            yield
        enough = WIND_ENOUGH_ONE_THROW if one_throw else 0.0
        extra = 0  # ticks circled on: an operator watching goes round until it is wound enough
        while peak < enough and extra < WIND_MORE * ctx.duration(period) * 1000:
            extra += 1
            steer(az0 + sweep * (1 + extra / n), h0)
            if extra % 10 == 0:
                peak = max(peak, wound())
            yield
        ctx.notes["winding_more_turns"] = extra / (ctx.duration(period) * 1000)
        ctx.wait()  # the circle is done: watch the winding settle (not part of the motion)
        for k in range(round(0.3 / 0.001)):
            if k % 10 == 0:
                peak = max(peak, wound())
            yield
        ctx.notes["winding_turns"] = peak
        ctx.notes["winding_turns_end"] = wound()

    return phase
