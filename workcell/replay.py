"""Replaying a recorded session: restore its first snapshot, feed the recorded Phantom input,
and compare the re-simulated readings with the recorded ones."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from workcell.exact import ARITHMETIC_VERSION, arithmetic_version_of
from workcell.exceptions import ReplayError
from workcell.model import ARMS, model_sha256
from workcell.phantom import PhantomDevice, ReplaySource
from workcell.recording import ChannelSpec, Recording
from workcell.session import CONTROLLER_WIDTH, RowCollector, TeleopSession
from workcell.teleop import TeleopSettings
from workcell.thread_layout import ThreadPose
from workcell.workcell import WORKCELL_CONTROLLER_WIDTH, Workcell


@dataclass(frozen=True)
class ReplayReport:
    """Largest differences between the replayed and the recorded `samples` rows."""

    samples_compared: int
    duration_s: float
    max_position_error_m: float
    max_quat_error: float  # largest absolute component difference, unitless
    max_force_error_n: float
    max_grip_error: float
    model_matches: bool
    recorded_mujoco: str | None  # the engine the recording was made with (None: not stored)
    replayed_mujoco: str
    recorded_arithmetic: int  # `exact.ARITHMETIC_VERSION` when recorded (0: not stored, older)
    replayed_arithmetic: int

    @property
    def engine_matches(self) -> bool:
        """False when the recording names another MuJoCo version than this replay's."""
        return self.recorded_mujoco in (None, self.replayed_mujoco)

    @property
    def arithmetic_matches(self) -> bool:
        """False when the recording was made with other arithmetic (`workcell/exact.py`)."""
        return self.recorded_arithmetic == self.replayed_arithmetic

    @property
    def identical(self) -> bool:
        return (
            self.max_position_error_m == 0.0
            and self.max_quat_error == 0.0
            and self.max_force_error_n == 0.0
            and self.max_grip_error == 0.0
        )


def recorded_workcell(recording: Recording, scene_path: str | Path | None = None) -> Workcell:
    """A workcell on `scene_path` (default: the embedded scene) with the thread laid as the
    recording's `settings.thread_pose` says, ready for its `state` rows (`Workcell.set_state`)."""
    workcell = Workcell(scene_path)
    pose = recording.metadata.settings.get("thread_pose")
    if pose is not None:
        workcell.lay_thread(ThreadPose(*(float(v) for v in pose)))
    return workcell


def restore_state_row(workcell: Workcell, recording: Recording, time_s: float) -> float:
    """Set `workcell` (from `recorded_workcell`) to the recording's `state` row nearest
    `time_s` (s); returns that row's time, s.

    Raises:
        ReplayError: the recording has no `state` rows.
    """
    states = recording.states
    if states is None or len(states.t) == 0:
        raise ReplayError(f"{recording.path}: no `state` rows to restore the simulation from")
    i = int(np.argmin(np.abs(states.t - time_s)))
    controller = states.field("controller")[i][:WORKCELL_CONTROLLER_WIDTH]
    workcell.set_state(states.field("state")[i], controller)
    return float(states.t[i])


def replay_recording(
    recording: Recording,
    *,
    scene_path: str | Path | None = None,
    allow_other_model: bool = False,
) -> ReplayReport:
    """Re-run a recording's input from its first state snapshot and compare the trajectories.

    Raises:
        ReplayError: no `input` or `state` channel, a state of another size, or (unless
            `allow_other_model`) a model that differs from the recorded one.
    """
    name = recording.path
    inputs, states, samples = recording.inputs, recording.states, recording.samples
    if inputs is None or states is None or samples is None or len(states) == 0:
        raise ReplayError(
            f"{name}: a replay needs the input, state and samples channels; this recording has "
            f"{sorted(recording.channels)} (imported CSV recordings cannot be replayed)"
        )
    workcell = recorded_workcell(recording, scene_path)
    matches = recording.metadata.model_sha256 == model_sha256(workcell.scene_path)
    if not matches and not allow_other_model:
        raise ReplayError(
            f"{name}: recorded with model {recording.metadata.model_sha256}, but "
            f"{workcell.scene_path} hashes to {model_sha256(workcell.scene_path)}; "
            "pass --allow-other-model to replay anyway"
        )
    state, controller = states.field("state"), states.field("controller")
    if state.shape[1] != workcell.state_size or controller.shape[1] != CONTROLLER_WIDTH:
        raise ReplayError(
            f"{name}: state snapshots are {state.shape[1]}+{controller.shape[1]} wide, this "
            f"model needs {workcell.state_size}+{CONTROLLER_WIDTH}"
        )
    teleop = recording.metadata.settings.get("teleop", {})
    settings = TeleopSettings.from_dict(dict(teleop))
    t_in = inputs.t
    devices = {}
    for arm in ARMS:
        rows = np.concatenate(
            [
                inputs.field(f"{arm}/phantom_pos"),
                inputs.field(f"{arm}/phantom_quat"),
                inputs.field(f"{arm}/button")[:, None],
                inputs.field(f"{arm}/clutch")[:, None],
            ],
            axis=1,
        )
        devices[arm] = PhantomDevice(ReplaySource(t_in, rows))
    collector = RowCollector()
    session = TeleopSession(workcell, devices, settings=settings, sink=collector)
    session.restore(state[0], controller[0])
    start = workcell.time
    n_ticks = int(round((float(t_in[-1]) - start) * 1000.0)) + 1
    for _ in range(max(n_ticks, 0)):
        session.tick()
    recorded_mujoco = recording.metadata.settings.get("mujoco_version")
    recorded_arithmetic = arithmetic_version_of(recording.metadata.settings)
    return _compare(
        samples.rows,
        samples.spec,
        collector.table("samples"),
        start,
        matches,
        recorded_mujoco=None if recorded_mujoco is None else str(recorded_mujoco),
        recorded_arithmetic=recorded_arithmetic,
    )


def _compare(
    recorded: np.ndarray,
    spec: ChannelSpec,
    replayed: np.ndarray,
    start: float,
    matches: bool,
    *,
    recorded_mujoco: str | None,
    recorded_arithmetic: int,
) -> ReplayReport:
    rec = recorded[recorded[:, 0] >= start - 1e-9]
    n = min(len(rec), len(replayed))
    rec, rep = rec[:n], replayed[:n]
    if n and np.max(np.abs(rec[:, 0] - rep[:, 0])) > 1e-9:
        raise ReplayError("replayed sample times do not line up with the recorded ones")

    def err(field: str) -> float:
        cols = spec.slice(field)
        return float(np.max(np.abs(rec[:, cols] - rep[:, cols]))) if n else 0.0

    def quat_err(field: str) -> float:  # q and -q are the same rotation
        cols = spec.slice(field)
        a, b = rec[:, cols], rep[:, cols]
        per_row = np.minimum(np.abs(a - b).max(axis=1), np.abs(a + b).max(axis=1))
        return float(per_row.max()) if n else 0.0

    return ReplayReport(
        samples_compared=n,
        duration_s=float(rep[-1, 0] - rep[0, 0]) if n else 0.0,
        max_position_error_m=max(err(f"{a}/tip_pos") for a in ARMS),
        max_quat_error=max(quat_err(f"{a}/tip_quat") for a in ARMS),
        max_force_error_n=max(err(f"{a}/force") for a in ARMS),
        max_grip_error=max(err(f"{a}/grip") for a in ARMS),
        model_matches=matches,
        recorded_mujoco=recorded_mujoco,
        replayed_mujoco=mujoco.__version__,
        recorded_arithmetic=recorded_arithmetic,
        replayed_arithmetic=ARITHMETIC_VERSION,
    )
