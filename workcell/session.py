"""A teleoperation session: two Phantom devices drive the workcell at 1 kHz, and every tick is
recorded as on the real system (input at 1000 Hz, samples at 500 Hz, state snapshots at 10 Hz).

One tick at time t: snapshot the state (every 100th tick), read both devices, map them to tip
targets, record the input row, step physics by 1 ms, record the readings of the state at t
(every 2nd tick). A replay that restores a snapshot and feeds the recorded input from there
reproduces every later reading bit for bit.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from workcell.exact import dot
from workcell.kinematics import IkResult
from workcell.model import ARMS
from workcell.phantom import DeviceSnapshot, PhantomDevice
from workcell.teleop import TELEOP_STATE_WIDTH, ArmTeleop, TeleopSettings
from workcell.workcell import WORKCELL_CONTROLLER_WIDTH, Workcell, quat_to_mat

INPUT_EVERY = 1  # ticks per input row (1000 Hz)
SAMPLE_EVERY = 2  # ticks per sample row (500 Hz)
STATE_EVERY = 100  # ticks per state snapshot (10 Hz)
CONTROLLER_WIDTH = WORKCELL_CONTROLLER_WIDTH + 2 * TELEOP_STATE_WIDTH
NAN_INPUT_ROW = np.full(9, np.nan)


class RowSink(Protocol):
    """Where rows go: a `RecordingWriter`, or a `RowCollector` in memory."""

    def append(self, channel_name: str, row: np.ndarray) -> None: ...


class RowCollector:
    """Keeps rows in memory per channel (replays and tests)."""

    def __init__(self) -> None:
        self.rows: dict[str, list[np.ndarray]] = {}

    def append(self, channel_name: str, row: np.ndarray) -> None:
        self.rows.setdefault(channel_name, []).append(np.array(row, dtype=float))

    def table(self, channel_name: str) -> np.ndarray:
        return np.array(self.rows.get(channel_name, []))


@dataclass(frozen=True)
class SessionSnapshot:
    """A `TeleopSession` between two ticks (`TeleopSession.snapshot`)."""

    state: np.ndarray
    controller: np.ndarray
    tick_index: int
    limit_counts: Counter[str]
    last_ik: dict[str, IkResult]
    limited: dict[str, bool]
    last_quat: dict[str, np.ndarray]
    devices: dict[str, DeviceSnapshot]


class TeleopSession:
    """Phantom devices -> teleoperation mapping -> workcell, one 1 ms tick at a time."""

    def __init__(
        self,
        workcell: Workcell,
        devices: dict[str, PhantomDevice],
        *,
        settings: TeleopSettings | None = None,
        sink: RowSink | None = None,
    ) -> None:
        missing = set(ARMS) - set(devices)
        if missing:
            raise ValueError(f"no Phantom device for arm(s) {sorted(missing)}")
        self.workcell = workcell
        self.devices = devices
        self.settings = settings or TeleopSettings()
        self.sink = sink
        self.teleops: dict[str, ArmTeleop] = {}
        for arm in ARMS:
            pos, quat = workcell.tip_pose(arm)
            self.teleops[arm] = ArmTeleop(self.settings, pos, quat_to_mat(quat))
        self.tick_index = int(round(workcell.time * 1000.0))
        self.limit_counts: Counter[str] = Counter()
        self.last_ik: dict[str, IkResult] = {}
        self._limited = dict.fromkeys(ARMS, False)
        self._last_quat = {a: workcell.tip_pose(a)[1] for a in ARMS}

    # -- snapshots ---------------------------------------------------------------------------
    def controller_vector(self) -> np.ndarray:
        """(CONTROLLER_WIDTH,) workcell controller state then each arm's teleop state."""
        return np.concatenate(
            [self.workcell.controller_state()] + [self.teleops[a].state_vector() for a in ARMS]
        )

    def restore(self, state: np.ndarray, controller: np.ndarray) -> None:
        """Restore a recorded snapshot (state channel row parts)."""
        base = WORKCELL_CONTROLLER_WIDTH
        self.workcell.set_state(state, controller[:base])
        for k, arm in enumerate(ARMS):
            lo = base + k * TELEOP_STATE_WIDTH
            self.teleops[arm].set_state_vector(controller[lo : lo + TELEOP_STATE_WIDTH])
        self.tick_index = int(round(self.workcell.time * 1000.0))
        self._last_quat = {a: self.workcell.tip_pose(a)[1] for a in ARMS}

    def snapshot(self) -> SessionSnapshot:
        """The whole session now, between ticks: physics, controllers, teleop, devices."""
        return SessionSnapshot(
            self.workcell.get_state(),
            self.controller_vector(),
            self.tick_index,
            Counter(self.limit_counts),
            dict(self.last_ik),
            dict(self._limited),
            {a: q.copy() for a, q in self._last_quat.items()},
            {a: d.snapshot() for a, d in self.devices.items()},
        )

    def restore_snapshot(self, snapshot: SessionSnapshot) -> None:
        """Go back to a `snapshot` of this session: the ticks since are undone (not their rows,
        which went to the sink)."""
        self.restore(snapshot.state, snapshot.controller)
        self.tick_index = snapshot.tick_index
        self.limit_counts = Counter(snapshot.limit_counts)
        self.last_ik = dict(snapshot.last_ik)
        self._limited = dict(snapshot.limited)
        self._last_quat = {a: q.copy() for a, q in snapshot.last_quat.items()}
        for arm, device in self.devices.items():
            device.restore(snapshot.devices[arm])

    # -- running -----------------------------------------------------------------------------
    def tick(self) -> None:
        """One 1 ms tick (see the module docstring for the order)."""
        wc = self.workcell
        t = wc.time
        if self.sink is not None and self.tick_index % STATE_EVERY == 0:
            self.sink.append(
                "state", np.concatenate([[t], wc.get_state(), self.controller_vector()])
            )
        input_parts: list[np.ndarray] = [np.array([t])]
        for arm in ARMS:
            sample = self.devices[arm].read(t)
            input_parts.append(NAN_INPUT_ROW if sample is None else sample.as_row())
            command = self.teleops[arm].update(sample)
            ik = wc.set_target(arm, command.position, command.quat, grip_closed=command.grip_closed)
            self.last_ik[arm] = ik
            self._limited[arm] = command.workspace_clamped or ik.limited
            if command.workspace_clamped:
                self.limit_counts[f"{arm}/workspace"] += 1
            if ik.limited:
                self.limit_counts[f"{arm}/joint_limit"] += 1
        if self.sink is not None and self.tick_index % INPUT_EVERY == 0:
            self.sink.append("input", np.concatenate(input_parts))
        wc.step()
        if self.sink is not None and self.tick_index % SAMPLE_EVERY == 0:
            self.sink.append("samples", self.sample_row(t))
        self.tick_index += 1

    def run(self, duration_s: float) -> None:
        """Tick for `duration_s` seconds of simulated time."""
        for _ in range(int(round(duration_s * 1000.0))):
            self.tick()

    def sample_row(self, t: float) -> np.ndarray:
        """The `samples` row of the current readings, stamped `t` (seconds)."""
        wc = self.workcell
        parts: list[np.ndarray | list[float]] = [[t]]
        for arm in ARMS:
            pos, quat = wc.tip_pose(arm)
            if dot(quat, self._last_quat[arm]) < 0:  # keep the sign continuous in time
                quat = -quat
            self._last_quat[arm] = quat
            parts += [
                pos,
                quat,
                wc.tip_force(arm),
                [wc.grip_opening(arm), wc.tissue_distance(arm), float(self._limited[arm])],
            ]
        return np.concatenate(parts)

    def events_summary(self) -> dict[str, int]:
        """Counts of everything refused or clamped so far, for metadata and the operator."""
        counts: Counter[str] = Counter(self.limit_counts)
        for arm, device in self.devices.items():
            for event in device.events:
                counts[f"{arm}/{event.kind}"] += 1
        return dict(sorted(counts.items()))
