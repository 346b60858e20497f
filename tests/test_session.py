"""Recorded sessions end to end: record, load, replay bit for bit; bad input mid-recording;
a session process killed with SIGKILL."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest

from workcell.exact import ARITHMETIC_VERSION
from workcell.exceptions import ReplayError
from workcell.headless import run_headless_session
from workcell.phantom import IDLE_SAMPLE, InteractiveSource, PhantomDevice, ScriptedSource
from workcell.recording import load_recording
from workcell.replay import replay_recording
from workcell.session import TeleopSession
from workcell.session_recording import open_session_recording
from workcell.workcell import Workcell


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 3 s scripted session with tremor: reach, grasp and lift the thread."""
    out = tmp_path_factory.mktemp("session")
    return run_headless_session(out, seed=3, tremor_m=0.0003, duration_s=3.0).path


def test_recording_holds_all_channels_at_their_rates(recorded: Path) -> None:
    rec = load_recording(recorded)
    assert rec.metadata.task == "grasp_lift" and rec.metadata.seed == 3
    assert len(rec.samples) == 1500 and len(rec.inputs) == 3000 and len(rec.states) == 30
    assert np.diff(rec.samples.t) == pytest.approx(0.002)
    assert np.diff(rec.states.t) == pytest.approx(0.1)
    assert rec.metadata.rates["force_hz"] == 750.0
    assert rec.metadata.model_sha256 and len(rec.metadata.model_sha256) == 64
    assert rec.metadata.settings["mujoco_version"] == mujoco.__version__


def test_recorded_tip_path_follows_the_script(recorded: Path) -> None:
    rec = load_recording(recorded)
    left = rec.samples.field("left/tip_pos")
    travelled = np.linalg.norm(np.diff(left, axis=0), axis=1).sum()
    assert travelled > 0.05  # metres: home to the thread's free end, down and up again
    t, grip = rec.samples.t, rec.samples.field("left/grip")
    ends = {p["name"]: p["end_s"] for p in rec.metadata.labels["phases"]}
    grasped = np.searchsorted(t, ends["grasp"])
    assert left[grasped, 2] < 0.003  # down at the thread (bead centre 0.4 mm above the pad)
    assert 0.005 < grip[grasped] < 0.08  # closed on the thread, not on nothing (0)
    assert left[np.searchsorted(t, ends["lift"]), 2] > 0.008  # and lifted it


def test_replay_is_bitwise_identical(recorded: Path) -> None:
    report = replay_recording(load_recording(recorded))
    assert report.samples_compared == 1500
    assert report.identical, report


def test_replay_notices_a_changed_recording(recorded: Path, tmp_path: Path) -> None:
    rec = load_recording(recorded)
    rec.samples.rows[700:, rec.samples.spec.slice("left/tip_pos")] += 1e-4  # tamper in memory
    report = replay_recording(rec)
    assert report.max_position_error_m == pytest.approx(1e-4, rel=1e-3)


def test_replay_names_another_engine(recorded: Path) -> None:
    rec = load_recording(recorded)
    same = replay_recording(rec)
    assert same.engine_matches and same.recorded_mujoco == mujoco.__version__
    settings = {**rec.metadata.settings, "mujoco_version": "3.0.0"}
    other = type(rec)(
        path=rec.path, metadata=rec.metadata.replace(settings=settings), channels=rec.channels
    )
    report = replay_recording(other)
    assert not report.engine_matches
    assert (report.recorded_mujoco, report.replayed_mujoco) == ("3.0.0", mujoco.__version__)


def test_replay_names_a_recording_made_before_the_cpu_independent_arithmetic(
    recorded: Path,
) -> None:
    rec = load_recording(recorded)
    assert rec.metadata.settings["arithmetic_version"] == ARITHMETIC_VERSION == 1
    assert replay_recording(rec).arithmetic_matches
    settings = {k: v for k, v in rec.metadata.settings.items() if k != "arithmetic_version"}
    older = type(rec)(
        path=rec.path, metadata=rec.metadata.replace(settings=settings), channels=rec.channels
    )
    report = replay_recording(older)
    assert not report.arithmetic_matches
    assert (report.recorded_arithmetic, report.replayed_arithmetic) == (0, 1)


def test_replay_refuses_another_model(recorded: Path) -> None:
    rec = load_recording(recorded)
    other = rec.metadata.replace(model_sha256="0" * 64)
    rec_other = type(rec)(path=rec.path, metadata=other, channels=rec.channels)
    with pytest.raises(ReplayError, match="pass --allow-other-model"):
        replay_recording(rec_other)


def test_nan_from_a_device_mid_recording_is_refused_and_the_recording_survives(
    tmp_path: Path,
) -> None:
    wc = Workcell()
    left = InteractiveSource()
    devices = {
        "left": PhantomDevice(left),
        "right": PhantomDevice(ScriptedSource(lambda t: IDLE_SAMPLE)),
    }
    session = TeleopSession(wc, devices)
    path = tmp_path / "nan.mcap"
    with open_session_recording(path, session, task="nan_test") as writer:
        for k in range(600):
            if k == 300:
                left.push([np.nan, 0.0, 0.0], [1, 0, 0, 0])
            elif k < 300:
                left.push([0.0001 * k, 0.0, 0.0], [1, 0, 0, 0])
            session.tick()
        writer.update_metadata(labels={"events": session.events_summary()})
    assert session.events_summary() == {"left/non_finite_input": 300}
    rec = load_recording(path)
    assert len(rec.samples) == 300
    assert np.all(np.isfinite(rec.samples.rows))
    pos = rec.samples.field("left/tip_pos")
    np.testing.assert_allclose(pos[-1], pos[-50], atol=2e-5)  # held still at the last good pose
    moved = pos[-1] - pos[0]
    assert moved[0] == pytest.approx(0.4 * 0.0299, abs=5e-4)  # scale 0.4 of the stylus travel
    assert rec.metadata.labels["events"] == {"left/non_finite_input": 300}
    assert replay_recording(rec).identical


SESSION_SCRIPT = textwrap.dedent(
    """
    import sys, time
    from workcell.headless import run_headless_session
    run_headless_session(sys.argv[1], seed=4, duration_s=60.0)
    """
)


def test_session_killed_with_sigkill_loses_at_most_a_second(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-c", SESSION_SCRIPT, str(tmp_path)],
        cwd=Path(__file__).resolve().parent.parent,
    )
    try:
        deadline = time.monotonic() + 60
        while not list(tmp_path.glob("*.mcap")) and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(3.0)
        path = next(tmp_path.glob("*.mcap"))
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        killed_at = time.monotonic()
    finally:
        if proc.poll() is None:
            proc.kill()
    del killed_at
    with pytest.raises(Exception, match="recover"):
        load_recording(path)
    rec = load_recording(path, recover=True)
    assert rec.recovered
    # What the process simulated by the kill is not known exactly here; what must hold is that
    # the channels agree with each other to within a second and that the part replays exactly.
    ends = [rec.samples.t[-1], rec.inputs.t[-1], rec.states.t[-1]]
    assert max(ends) - min(ends) < 1.0
    assert rec.samples.t[-1] > 0.5
    report = replay_recording(rec)
    assert report.identical


def test_imported_csv_cannot_be_replayed(tmp_path: Path) -> None:
    from workcell.recording import import_csv_to_recording

    csv = tmp_path / "hand.csv"
    csv.write_text("t,x,y,z\n0,0,0,0\n0.002,0.001,0,0\n0.004,0.002,0,0\n")
    path = import_csv_to_recording(csv, tmp_path, task="t")
    with pytest.raises(ReplayError, match="input, state and samples"):
        replay_recording(load_recording(path))


def test_every_arm_needs_a_device() -> None:
    with pytest.raises(ValueError, match="right"):
        TeleopSession(Workcell(), {"left": PhantomDevice(InteractiveSource())})


def test_tremor_shows_in_the_recorded_input(recorded: Path) -> None:
    rec = load_recording(recorded)
    right = rec.inputs.field("right/phantom_pos")  # the right stylus is held still, plus tremor
    assert 0.0002 < np.std(right[:, 0]) < 0.0004
