"""The physics thread of the browser app without a browser: real time at 1 kHz, checked stylus
input (NaN refused, out of range clamped, simulation running on), recordings that load and
follow the stylus, and refusals that keep a recording consistent."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from ui.app.exceptions import CommandRefused
from ui.app.physics_loop import PhysicsLoop
from ui.app.stylus import STYLUS_HALF_RANGE_M, StylusProblem, check_pose
from workcell.recording import load_recording


class Poses:
    """Stylus poses as a page would send them, settable from the test."""

    def __init__(self) -> None:
        self.poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def __call__(self, arm: str) -> tuple[np.ndarray, np.ndarray] | None:
        return self.poses.get(arm)


def wait_sim(loop: PhysicsLoop, seconds: float, timeout_s: float = 20.0) -> None:
    t_end = loop.workcell.time + seconds
    deadline = time.monotonic() + timeout_s
    while loop.workcell.time < t_end:
        assert time.monotonic() < deadline, "physics stalled"
        time.sleep(0.01)


def test_check_pose_refuses_nan_and_clamps_far_positions() -> None:
    home = np.array([0.0, 0.0, 0.02])
    good = (home.copy(), np.array([1.0, 0.0, 0.0, 0.0]))
    nan = check_pose("left", [np.nan, 0, 0], [1, 0, 0, 0], home_m=home, last_good=good)
    assert nan.problem is not None and nan.problem.kind == "refused"
    assert np.array_equal(nan.position, good[0])
    zero = check_pose("left", [0, 0, 0], [0, 0, 0, 0], home_m=home, last_good=good)
    assert zero.problem is not None and zero.problem.kind == "refused"
    far = check_pose("left", [5.0, -5.0, 0.03], [2, 0, 0, 0], home_m=home, last_good=good)
    assert far.problem is not None and far.problem.kind == "clamped"
    half_x, half_y, _ = STYLUS_HALF_RANGE_M
    np.testing.assert_allclose(far.position, [half_x, -half_y, 0.03])
    np.testing.assert_allclose(far.wxyz, [1, 0, 0, 0])
    ok = check_pose("left", [0.01, 0, 0.02], [1, 0, 0, 0], home_m=home, last_good=good)
    assert ok.problem is None


def test_loop_keeps_real_time_refuses_nan_and_records_the_stylus_path(tmp_path: Path) -> None:
    poses = Poses()
    problems: list[StylusProblem] = []
    loop = PhysicsLoop(tmp_path, read_pose=poses, on_problem=problems.append)
    home, wxyz = loop.sources["left"].pose
    loop.start()
    try:
        wait_sim(loop, 0.3)
        loop.submit(lambda: loop.start_recording("probe task!", "tester")).result(5)
        wait_sim(loop, 0.3)
        poses.poses["left"] = (home + [0.03, 0.0, 0.0], wxyz)  # 3 cm of stylus: 12 mm of tip
        wait_sim(loop, 0.8)
        poses.poses["left"] = (np.array([np.nan, 0.0, 0.0]), wxyz)  # refused: the tip stays
        sim_before = loop.workcell.time
        wait_sim(loop, 0.4)
        assert loop.workcell.time > sim_before + 0.3  # the simulation ran on
        assert loop.rtf > 0.5, f"real-time factor {loop.rtf:.2f}"
        saved = loop.submit(loop.stop_recording).result(5)
    finally:
        loop.close()
    assert saved is not None and saved.path.name.startswith("probe_task_tester_")
    assert any(p.kind == "refused" and p.arm == "left" for p in problems)
    rec = load_recording(saved.path)  # no recover: closed and complete
    assert rec.metadata.task == "probe_task" and rec.metadata.operator == "tester"
    states = rec.states
    assert states is not None and len(states) >= 10
    assert rec.samples is not None
    t = np.asarray(rec.samples.t)
    assert abs(float(states.t[0]) - t[0]) < 1e-9  # starts with a snapshot
    tip = np.asarray(rec.samples.field("left/tip_pos"))
    moved = tip[-1] - tip[0]
    np.testing.assert_allclose(moved, [0.4 * 0.03, 0.0, 0.0], atol=1.5e-3)
    right = np.asarray(rec.samples.field("right/tip_pos"))
    assert np.abs(right - right[0]).max() < 1e-3  # the untouched arm stayed put


def test_scale_and_reset_are_refused_while_recording(tmp_path: Path) -> None:
    loop = PhysicsLoop(tmp_path, read_pose=Poses())  # not started: actions run inline
    assert loop.submit(lambda: loop.set_scale(7.0)).result() == 1.0  # clamped to range
    assert loop.submit(lambda: loop.set_scale(0.25)).result() == 0.25
    loop.start_recording("t", "")
    with pytest.raises(CommandRefused, match="scale"):
        loop.submit(lambda: loop.set_scale(0.5)).result()
    with pytest.raises(CommandRefused, match="reset"):
        loop.submit(loop.reset).result()
    with pytest.raises(CommandRefused, match="already recording"):
        loop.start_recording("t", "")
    with pytest.raises(CommandRefused, match="not a number"):
        loop.stop_recording()
        loop.set_scale(float("nan"))
    assert loop.session.settings.scale == 0.25


def test_clutch_holds_the_tip_and_scale_changes_do_not_jump(tmp_path: Path) -> None:
    poses = Poses()
    loop = PhysicsLoop(tmp_path, read_pose=poses)
    home, wxyz = loop.sources["left"].pose
    tip0 = loop.workcell.tip_pose("left")[0]
    loop.start()
    try:
        loop.set_buttons("left", grip_closed=False, clutch=True)
        poses.poses["left"] = (home + [0.04, 0.0, 0.0], wxyz)  # moved with the clutch held
        wait_sim(loop, 0.5)
        np.testing.assert_allclose(loop.workcell.tip_pose("left")[0], tip0, atol=3e-4)
        loop.set_buttons("left", grip_closed=False, clutch=False)  # re-anchors here
        loop.submit(lambda: loop.set_scale(0.2)).result(5)
        wait_sim(loop, 0.3)
        np.testing.assert_allclose(loop.workcell.tip_pose("left")[0], tip0, atol=3e-4)
        poses.poses["left"] = (home + [0.04, 0.0, 0.05], wxyz)  # 5 cm up at scale 0.2: 1 cm
        wait_sim(loop, 0.8)
        np.testing.assert_allclose(
            loop.workcell.tip_pose("left")[0], tip0 + [0, 0, 0.01], atol=1e-3
        )
        homes = loop.submit(loop.reset).result(5)
        assert loop.workcell.time < 0.2
        np.testing.assert_allclose(homes["left"][0], tip0, atol=1e-9)
    finally:
        loop.close()


def test_closing_the_loop_saves_the_recording_in_progress(tmp_path: Path) -> None:
    loop = PhysicsLoop(tmp_path, read_pose=Poses())
    loop.start()
    loop.submit(lambda: loop.start_recording("shutdown", "")).result(5)
    wait_sim(loop, 0.5)
    saved = loop.close()
    assert saved is not None
    rec = load_recording(saved.path)
    assert not rec.recovered and rec.samples is not None and rec.duration_s > 0.3
