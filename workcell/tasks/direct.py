"""Playing task phases straight onto a workcell's targets, without Phantom devices or
teleoperation: for scenario tests and benchmarks that look at the physics alone."""

from __future__ import annotations

from collections.abc import Sequence

from workcell.tasks.operator import Phase, ScriptedOperator
from workcell.tasks.variation import Variation
from workcell.teleop import TeleopSettings
from workcell.thread_monitor import ThreadMonitor
from workcell.workcell import mat_to_quat


def run_direct(
    monitor: ThreadMonitor,
    phases: Sequence[tuple[str, Phase]],
    *,
    variation: Variation | None = None,
) -> ScriptedOperator:
    """Run `phases` to their end, setting both arms' targets every 1 ms tick and stepping through
    `monitor`; returns the operator (its labels and `ctx.notes` hold what the phases left)."""
    w = monitor.workcell
    operator = ScriptedOperator(w, phases, variation or Variation.none(), TeleopSettings())
    while not operator.done:
        for arm, target in operator.targets_at(w.time).items():
            w.set_target(
                arm, target.position, mat_to_quat(target.rotation), grip_closed=target.grip_closed
            )
        monitor.step()
    return operator
