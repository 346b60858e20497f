"""Takes of checked phases: a failed check is performed again from its snapshot, and the
recording keeps one continuous, replayable take (workcell/tasks/rehearsal.py)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from workcell.demo import perform_demo
from workcell.recording import load_recording
from workcell.replay import replay_recording
from workcell.tasks import primitives as p
from workcell.tasks.library import TaskSpec
from workcell.tasks.operator import TaskContext
from workcell.tasks.rehearsal import PhaseCheck

SEED = 3


def _spec(*checks: PhaseCheck) -> TaskSpec:
    return TaskSpec(
        "grasp_lift",
        "left grasps the thread and lifts it",
        lambda: [("grasp", p.grasp("left", 44)), ("lift", p.lift("left", height=0.010))],
        lambda ctx: {"success": p.held_bead(ctx, "left") is not None},
        checks,
    )


def _fails_first(calls: list[float]) -> Callable[[TaskContext], bool]:
    def passes(ctx: TaskContext) -> bool:
        calls.append(ctx.workcell.time)
        return len(calls) > 1

    return passes


def _phase(labels: dict, name: str) -> dict:
    return next(ph for ph in labels["phases"] if ph["name"] == name)


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict:
    calls: list[float] = []
    once = perform_demo(_spec(), SEED, tmp_path_factory.mktemp("once"))
    twice = perform_demo(
        _spec(PhaseCheck("lift", "lift", _fails_first(calls))),
        SEED,
        tmp_path_factory.mktemp("twice"),
    )
    return {"once": once, "twice": twice, "calls": calls}


def test_a_failed_check_performs_the_phase_again_from_where_it_started(runs: dict) -> None:
    once, twice = load_recording(runs["once"].path), load_recording(runs["twice"].path)
    lift_once = _phase(once.metadata.labels, "lift")
    lift_twice = _phase(twice.metadata.labels, "lift")
    # checked twice, each time where the task's success is read (the lift ends the task): at
    # the end of the first take, which the recording without checks shows, and at the end of
    # the second, which started where the first did (the clock went back)
    first_end, second_end = runs["calls"]
    assert first_end == pytest.approx(once.samples.t[-1], abs=3e-3)
    assert second_end == pytest.approx(twice.samples.t[-1], abs=3e-3)
    assert lift_twice["start_s"] == lift_once["start_s"]
    # the second take is another performance: its duration was drawn again
    d_once = lift_once["end_s"] - lift_once["start_s"]
    d_twice = lift_twice["end_s"] - lift_twice["start_s"]
    assert abs(d_twice - d_once) > 0.01
    assert [ph["name"] for ph in twice.metadata.labels["phases"]] == ["grasp", "lift"]
    assert twice.metadata.labels["takes"] == [
        {"first": "lift", "last": "lift", "index": 1, "takes": 2, "passed": True}
    ]
    assert runs["twice"].metrics["retakes"] == 1
    assert runs["twice"].failed_check is None  # its second take passed
    # up to the lift the two recordings are the same demonstration, bit for bit
    start = lift_once["start_s"]
    a, b = once.samples, twice.samples
    before = a.t < start
    assert np.array_equal(a.rows[before], b.rows[b.t < start])
    assert not np.array_equal(a.rows[a.t > start + 0.2][:50], b.rows[b.t > start + 0.2][:50])


def test_the_recording_holds_one_continuous_replayable_take(runs: dict) -> None:
    rec = load_recording(runs["twice"].path)
    steps = np.diff(rec.samples.t)
    assert np.allclose(steps, 0.002, atol=1e-9)  # no rows of the failed take, none missing
    assert np.allclose(np.diff(rec.inputs.t), 0.001, atol=1e-9)
    assert replay_recording(rec).identical


def test_a_stretch_failing_every_take_ends_the_checks(tmp_path: Path) -> None:
    later: list[float] = []
    spec = _spec(
        PhaseCheck("grasp", "grasp", lambda ctx: False),
        PhaseCheck("lift", "lift", _fails_first(later)),
    )
    result = perform_demo(spec, SEED, tmp_path, max_takes=2)
    labels = load_recording(result.path).metadata.labels
    assert labels["takes"] == [
        {"first": "grasp", "last": "grasp", "index": 0, "takes": 2, "passed": False}
    ]
    assert later == []  # the task had failed: the lift was not checked, nor performed again
    assert result.metrics["retakes"] == 1
    assert result.failed_check == "grasp..grasp"  # the check failed, the task's measure not
    failed = dataclasses.replace(result, success=False)
    assert "FAILED at grasp..grasp, 1 retake" in failed.summary()  # the line `workcell demo` prints
    assert " at " not in result.summary()
    assert [ph["name"] for ph in labels["phases"]] == ["grasp", "lift"]


def test_cli_refuses_fewer_than_one_take(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "workcell.cli", "demo", "handover", "--takes", "0"],
        check=False,
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert done.returncode == 2
    assert "--takes must be at least 1, got 0" in done.stderr
    assert not (tmp_path / "recordings").exists()  # nothing was started


def test_a_stretch_out_of_takes_sends_the_operator_back_to_the_one_before(
    tmp_path: Path,
) -> None:
    grasp_calls: list[float] = []
    lift_calls: list[float] = []

    def lift_passes(ctx: TaskContext) -> bool:  # fails both takes after the first grasp
        lift_calls.append(ctx.workcell.time)
        return len(lift_calls) > 2

    def grasp_passes(ctx: TaskContext) -> bool:
        grasp_calls.append(ctx.workcell.time)
        return True

    spec = _spec(
        PhaseCheck("grasp", "grasp", grasp_passes), PhaseCheck("lift", "lift", lift_passes)
    )
    result = perform_demo(spec, SEED, tmp_path, max_takes=2)
    rec = load_recording(result.path)
    assert rec.metadata.labels["takes"] == [
        {"first": "grasp", "last": "grasp", "index": 0, "takes": 2, "passed": True},
        {"first": "lift", "last": "lift", "index": 1, "takes": 3, "passed": True},
    ]
    assert len(grasp_calls) == 2 and len(lift_calls) == 3
    assert result.metrics["retakes"] == 2  # the lift once, then the grasp (and the lift anew)
    assert [ph["name"] for ph in rec.metadata.labels["phases"]] == ["grasp", "lift"]
    assert np.allclose(np.diff(rec.samples.t), 0.002, atol=1e-9)
    assert replay_recording(rec).identical
