"""Scripted demonstrations: seeded variation, phase labels, success, replay."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from workcell.demo import DemoResult, run_demo
from workcell.recording import load_recording
from workcell.replay import replay_recording
from workcell.tasks.library import TASKS
from workcell.tasks.variation import (
    FRAME_OFFSET_MAX,
    FRAME_ROTATION_MAX,
    SPEED_RANGE,
    TASK_ORIGIN,
    Variation,
)

HANDOVER_PHASES = ["grasp", "lift", "carry", "grasp_beside", "release", "pull_taut"]


@pytest.fixture(scope="module")
def handovers(tmp_path_factory: pytest.TempPathFactory) -> list[DemoResult]:
    out = tmp_path_factory.mktemp("demos")
    return [run_demo("handover", seed, out) for seed in (3, 4)]


def test_variation_is_reproducible_and_within_its_bounds() -> None:
    assert Variation.from_seed(7) == Variation.from_seed(7)
    draws = [Variation.from_seed(s) for s in range(300)]
    rotations = np.array([d.frame_rotation for d in draws])
    offsets = np.array([np.hypot(*d.frame_offset) for d in draws])
    speeds = np.array([d.speed for d in draws])
    assert np.abs(rotations).max() <= FRAME_ROTATION_MAX
    assert np.abs(rotations).max() > 0.9 * FRAME_ROTATION_MAX  # the range is really used
    assert offsets.max() <= FRAME_OFFSET_MAX and offsets.max() > 0.9 * FRAME_OFFSET_MAX
    assert SPEED_RANGE[0] <= speeds.min() and speeds.max() <= SPEED_RANGE[1]


def test_task_frame_turns_about_the_work_point() -> None:
    v = Variation(0, np.pi / 2, (0.01, 0.0), 1.0, 0.0)
    np.testing.assert_allclose(v.to_world(TASK_ORIGIN), np.array(TASK_ORIGIN) + [0.01, 0.0])
    east = (TASK_ORIGIN[0] + 0.02, TASK_ORIGIN[1])
    np.testing.assert_allclose(v.to_world(east), np.array(TASK_ORIGIN) + [0.01, 0.02], atol=1e-12)


def test_handover_succeeds_and_hands_the_thread_over(handovers: list[DemoResult]) -> None:
    for result in handovers:
        assert result.success, result.metrics
        assert result.metrics["straightness"] >= 0.97
        assert not result.metrics["other_holds"]


def test_recording_carries_labels_in_phase_order(handovers: list[DemoResult]) -> None:
    rec = load_recording(handovers[0].path)
    labels = rec.metadata.labels
    assert labels["skill"] == "handover" and rec.metadata.task == "handover"
    phases = labels["phases"]
    assert [p["name"] for p in phases] == HANDOVER_PHASES
    starts = [p["start_s"] for p in phases]
    ends = [p["end_s"] for p in phases]
    assert all(s < e for s, e in zip(starts, ends, strict=True))
    assert all(e <= s for e, s in zip(ends, starts[1:], strict=False))  # pauses between
    assert ends[-1] <= rec.duration_s
    assert labels["success"]["success"] is True
    assert rec.metadata.settings["variation"]["seed"] == 3


def test_pull_taut_step_ends_with_its_move_and_the_hold_is_unlabelled(
    handovers: list[DemoResult],
) -> None:
    rec = load_recording(handovers[0].path)
    labels = rec.metadata.labels
    phase = next(p for p in labels["phases"] if p["name"] == "pull_taut")
    (step,) = (s for s in labels["steps"] if s["name"] == "pull_taut")
    assert step["start_s"] == phase["start_s"]
    hold_s = phase["end_s"] - step["end_s"]
    move_s = step["end_s"] - step["start_s"]
    assert hold_s / move_s == pytest.approx(0.5 / 1.2, abs=0.01)  # nominal 0.5 s after 1.2 s
    t = rec.samples.t
    tip = rec.samples.field("right/tip_pos")
    held = (t >= step["end_s"]) & (t <= phase["end_s"])
    moved = (t >= step["start_s"]) & (t <= step["end_s"])
    assert np.ptp(tip[held], axis=0).max() < 0.001  # metres: the hold does not move
    assert np.linalg.norm(tip[moved][-1] - tip[moved][0]) > 0.005  # the step does


def test_two_seeds_differ_visibly_in_time_and_space(handovers: list[DemoResult]) -> None:
    a, b = (load_recording(r.path) for r in handovers)
    assert abs(a.duration_s - b.duration_s) > 0.2  # seconds
    carry_end = [
        next(p["end_s"] for p in rec.metadata.labels["phases"] if p["name"] == "carry")
        for rec in (a, b)
    ]
    where = [
        rec.samples.field("left/tip_pos")[np.searchsorted(rec.samples.t, t)]
        for rec, t in zip((a, b), carry_end, strict=True)
    ]
    assert np.linalg.norm(where[0] - where[1]) > 0.005  # metres


def test_scripted_styluses_engage_at_rest(handovers: list[DemoResult]) -> None:
    rec = load_recording(handovers[0].path)
    first = rec.inputs.rows[0]
    for arm in ("left", "right"):
        pos = first[rec.inputs.spec.slice(f"{arm}/phantom_pos")]
        assert np.linalg.norm(pos) < 0.002  # tremor only: the stylus starts at its origin


def test_demo_replays_bit_identical(handovers: list[DemoResult]) -> None:
    assert replay_recording(load_recording(handovers[1].path)).identical


def test_unknown_task_is_named(tmp_path: Path) -> None:
    with pytest.raises(Exception, match="knot3"):
        run_demo("knot3", 0, tmp_path)


def test_cli_lists_the_tasks(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "workcell.cli", "demo", "--list"],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,
    )
    for name in TASKS:
        assert name in done.stdout
    assert len(TASKS) >= 4
