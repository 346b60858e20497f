"""The task library: suture-handling skills built from shared primitives, and their success.

| task | primitives |
| --- | --- |
| knot2 | grasp, lift, place jaws, press jaws, wind x2, grasp tail, pull through, tighten, release |
| knot1 | the same with one throw |
| handover | grasp, lift, carry, grasp beside, release, pull taut |
| handover_back | handover, then grasp beside, release, pull taut with the arms swapped |

Coordinates are those of the nominal task (world frame, metres); `Variation` turns and moves
them. The thread's free end is bead 80; the stitch is node 0.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from workcell.exact import norm
from workcell.knot_check import close_through_pad, knot_determinant, thread_is_knotted
from workcell.tasks import knot_phases as k
from workcell.tasks import primitives as p
from workcell.tasks.operator import Phase, TaskContext
from workcell.tasks.rehearsal import PhaseCheck
from workcell.thread_monitor import held_beads, jaw_frames

KNOT_CENTRE = (-0.01, 0.0)  # m, nominal point of the pad where the knot is tied
KNOT_GRASP_BEAD = 76  # the bead the left winds with; beads beyond it are the tail
HANDOVER_POINT = (0.0, -0.012)  # m, nominal point where the thread changes hands
TAUT_STRAIGHTNESS = 0.97  # chord / arc length from the stitch to the grasp of a taut thread


@dataclass(frozen=True)
class TaskSpec:
    """A task: its phases, how its success is measured at the end, and the checks after which
    the operator performs phases again when they fail (`workcell/tasks/rehearsal.py`)."""

    name: str
    description: str
    phases: Callable[[], list[tuple[str, Phase]]]
    evaluate: Callable[[TaskContext], dict[str, Any]]
    checks: tuple[PhaseCheck, ...] = ()


def _taut_in(arm: str, other: str) -> Callable[[TaskContext], dict[str, Any]]:
    def evaluate(ctx: TaskContext) -> dict[str, Any]:
        bead = p.held_bead(ctx, arm)
        nodes = ctx.layout.nodes(ctx.workcell)
        other_holds = bool(
            len(held_beads(nodes[1:], jaw_frames(ctx.workcell, other)[0], ctx.layout.radius))
        )
        straightness = 0.0
        if bead is not None:
            chord = float(norm(nodes[bead] - nodes[0]))
            straightness = chord / float(ctx.layout.rest_lengths[:bead].sum())
        force = float(norm(ctx.workcell.tip_force(arm)))
        success = bead is not None and not other_holds and straightness >= TAUT_STRAIGHTNESS
        return {
            "success": bool(success),
            "held_bead": bead,
            "other_holds": other_holds,
            "straightness": straightness,
            "tip_force_n": force,
        }

    return evaluate


def _handover() -> list[tuple[str, Phase]]:
    return [
        ("grasp", p.grasp("left", 44)),
        ("lift", p.lift("left", height=0.010)),
        ("carry", p.carry("left", HANDOVER_POINT, 0.015)),
        ("grasp_beside", p.grasp_beside("right", "left", beads_away=3)),
        ("release", p.release("left")),
        ("pull_taut", p.pull_taut("right", swing=-0.3)),
    ]


def _handover_back() -> list[tuple[str, Phase]]:
    return [
        *_handover(),
        ("grasp_beside", p.grasp_beside("left", "right", beads_away=-3)),
        ("release", p.release("right")),
        ("pull_taut", p.pull_taut("left", swing=0.3)),
    ]


def _knot(turns: float) -> Callable[[], list[tuple[str, Phase]]]:
    def phases() -> list[tuple[str, Phase]]:
        return [
            ("place_jaws", p.place_jaws("right", KNOT_CENTRE, press=False)),
            ("grasp", p.grasp("left", KNOT_GRASP_BEAD, approach_turn=np.pi)),
            ("lift", p.lift("left")),
            ("press_jaws", p.place_jaws("right", None, press=True)),
            ("wind", p.wind("left", "right", turns)),
            ("grasp_tail", k.grasp_tail("left", "right")),
            ("pull_through", k.pull_through("left", "right")),
            ("tighten", k.tighten("left", "right")),
            ("release", k.let_go("left", "right")),
        ]

    return phases


def _knot_evaluate(bar_turns: float) -> Callable[[TaskContext], dict[str, Any]]:
    def evaluate(ctx: TaskContext) -> dict[str, Any]:
        turns = float(ctx.notes.get("winding_turns", 0.0))
        nodes = ctx.layout.nodes(ctx.workcell)
        knotted = thread_is_knotted(nodes)
        return {
            "success": bool(turns >= bar_turns and knotted),
            "knotted": bool(knotted),
            "knot_determinant": knot_determinant(close_through_pad(nodes)),
            "tighten_force_n": float(ctx.notes.get("tighten_force_n", 0.0)),
            "winding_turns": turns,
            "winding_turns_end": float(ctx.notes.get("winding_turns_end", 0.0)),
            "winding_bar_turns": bar_turns,
            # the knot determinant stripping the loops would have given when the tail was
            # taken (knot_check.threaded_determinant; 0: no tail held): 1 means not threaded
            "threaded_determinant_at_tail_grasp": int(ctx.notes.get("threaded_determinant", 0)),
        }

    return evaluate


def _knot_checks(bar_turns: float) -> tuple[PhaseCheck, ...]:
    """What a surgeon watching the monitor checks during the tie, here read from the
    simulation. Each holds in every seed that ties (docs/demonstrations.md), so a first take
    that would tie is kept."""

    def wound(ctx: TaskContext) -> bool:  # wound enough, and the winder still holds the thread
        turns = float(ctx.notes.get("winding_turns", 0.0))
        return turns >= bar_turns and p.held_bead(ctx, "left") is not None

    def tail_taken(ctx: TaskContext) -> bool:  # both hold the thread, the tail through the loops
        held = all(p.held_bead(ctx, arm) is not None for arm in ("left", "right"))
        return held and ctx.notes.get("threaded_determinant", 0.0) > 1

    def knotted(ctx: TaskContext) -> bool:
        return thread_is_knotted(ctx.layout.nodes(ctx.workcell))

    return (
        # where the loops lie on the jaws after the winding decides the rest: a later check
        # that fails sends the operator back to here. Not further back: a same-seed knot1 and
        # knot2 stay identical until their windings start
        PhaseCheck("wind", "wind", wound),
        PhaseCheck("grasp_tail", "grasp_tail", tail_taken, takes=1),
        # a coil may still be half on the jaws after the strip and slide onto the tail while
        # tightening (knot2 seed 0): only the knot at the end tells
        PhaseCheck("pull_through", "release", knotted, takes=1),
    )


TASKS: dict[str, TaskSpec] = {
    spec.name: spec
    for spec in (
        TaskSpec(
            "knot2",
            "instrument tie, two throws (surgeon's knot)",
            _knot(2.1),
            _knot_evaluate(1.5),
            _knot_checks(1.5),
        ),
        TaskSpec(
            "knot1",
            "instrument tie, one throw",
            _knot(1.4),
            _knot_evaluate(0.75),
            _knot_checks(0.75),
        ),
        TaskSpec(
            "handover",
            "left picks the thread up, right takes it and pulls it taut",
            _handover,
            _taut_in("right", "left"),
        ),
        TaskSpec(
            "handover_back",
            "a handover to the right and back to the left",
            _handover_back,
            _taut_in("left", "right"),
        ),
    )
}
