"""Step labels: a phase names its motions with ctx.step; the steps tile the phase."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from workcell.tasks.operator import ScriptedOperator, TaskContext
from workcell.tasks.variation import Variation
from workcell.teleop import TeleopSettings
from workcell.workcell import Workcell


def two_steps(ctx: TaskContext) -> Iterator[None]:
    ctx.step("reach")
    for _ in range(100):
        yield
    ctx.step("close")
    for _ in range(50):
        yield


def step_then_wait(ctx: TaskContext) -> Iterator[None]:
    for _ in range(80):
        yield
    ctx.wait()
    for _ in range(40):
        yield


def no_steps(ctx: TaskContext) -> Iterator[None]:
    for _ in range(30):
        yield


def test_steps_tile_their_phase_and_a_phase_without_steps_is_one() -> None:
    op = ScriptedOperator(
        Workcell(), [("grasp", two_steps), ("lift", no_steps)], Variation.none(3), TeleopSettings()
    )
    k = 0
    while not op.done:
        k += 1
        op.targets_at(k * 0.001)
    grasp, lift = op.labels
    names = [s.name for s in op.step_labels]
    assert names == ["grasp.reach", "grasp.close", "lift"]
    reach, close, lift_step = op.step_labels
    assert reach.start_s == grasp.start_s and close.end_s == grasp.end_s
    assert reach.end_s == close.start_s
    assert reach.end_s - reach.start_s == pytest.approx(0.100, abs=1.5e-3)
    assert close.end_s - close.start_s == pytest.approx(0.050, abs=1.5e-3)
    assert (lift_step.start_s, lift_step.end_s) == (lift.start_s, lift.end_s)


def test_a_wait_ends_the_step_and_is_not_labelled() -> None:
    op = ScriptedOperator(
        Workcell(), [("wind", step_then_wait)], Variation.none(3), TeleopSettings()
    )
    k = 0
    while not op.done:
        k += 1
        op.targets_at(k * 0.001)
    (wind,) = op.labels
    (circle,) = op.step_labels
    assert circle.name == "wind" and circle.start_s == wind.start_s
    assert circle.end_s - circle.start_s == pytest.approx(0.080, abs=1.5e-3)
    assert wind.end_s - circle.end_s == pytest.approx(0.040, abs=1.5e-3)  # the wait, unlabelled
