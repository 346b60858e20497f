"""Simulated Phantom input devices: a 6-DOF stylus pose and two buttons, polled at 1000 Hz.

A device reads from one of three kinds of source: scripted (a function of time), replayed from
a recording's `input` channel, or interactive (a UI pushes poses from another thread). A
physiological tremor model can be added on top; what the device reports, tremor included, is
what the recording's `input` channel holds, so a replay needs no tremor of its own.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from workcell.exact import sin
from workcell.exceptions import InputError

PHANTOM_HZ = 1000.0  # device polling rate, as on the real system
TREMOR_BAND_HZ = (8.0, 12.0)  # physiological tremor band


@dataclass(frozen=True)
class PhantomSample:
    """One device reading.

    position: (3,) stylus tip, metres, device frame (x right, y up, z toward the operator).
    quat: (4,) wxyz, device-from-stylus rotation.
    button: gripper command, True = close the jaws.
    clutch: True while the operator holds the clutch (the instrument stays put).
    """

    position: np.ndarray
    quat: np.ndarray
    button: bool = False
    clutch: bool = False

    def as_row(self) -> np.ndarray:
        """(9,) position, quat, button, clutch: the per-arm layout of the `input` channel."""
        return np.concatenate([self.position, self.quat, [float(self.button), float(self.clutch)]])

    @classmethod
    def from_row(cls, row: npt.ArrayLike) -> PhantomSample:
        r = np.asarray(row, dtype=float)
        return cls(r[0:3].copy(), r[3:7].copy(), bool(r[7] > 0.5), bool(r[8] > 0.5))


IDLE_SAMPLE = PhantomSample(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))


class ScriptedSource:
    """A source computing each reading from the time, seconds: `fn(t) -> PhantomSample`."""

    def __init__(self, fn: Callable[[float], PhantomSample]) -> None:
        self._fn = fn

    def read(self, t: float) -> PhantomSample:
        return self._fn(t)


class ReplaySource:
    """Readings replayed from a recorded `input` table.

    Args:
        t: (N,) sample times, seconds, at the device rate.
        rows: (N, 9) per-arm input rows (position, quat, button, clutch).
    """

    def __init__(self, t: npt.ArrayLike, rows: npt.ArrayLike) -> None:
        self._t = np.asarray(t, dtype=float)
        self._rows = np.asarray(rows, dtype=float)
        if self._rows.ndim != 2 or self._rows.shape != (len(self._t), 9):
            raise InputError(
                f"replay input has shape {self._rows.shape}, expected ({len(self._t)}, 9)"
            )

    def read(self, t: float) -> PhantomSample:
        """The last recorded reading at or before `t` (held after the end)."""
        index = int(np.searchsorted(self._t, t + 1e-7, side="right")) - 1
        return PhantomSample.from_row(self._rows[max(index, 0)])


class InteractiveSource:
    """The latest pose pushed by a UI thread; reads never block the 1 kHz loop for long."""

    def __init__(self, initial: PhantomSample = IDLE_SAMPLE) -> None:
        self._lock = threading.Lock()
        self._latest = initial

    def push(
        self,
        position: npt.ArrayLike,
        quat: npt.ArrayLike,
        *,
        button: bool = False,
        clutch: bool = False,
    ) -> None:
        """Set the pose the device reports from now on (unchecked here: the device checks)."""
        sample = PhantomSample(
            np.array(position, dtype=float), np.array(quat, dtype=float), button, clutch
        )
        with self._lock:
            self._latest = sample

    def read(self, t: float) -> PhantomSample:
        with self._lock:
            return self._latest


class PhantomSourceLike(Protocol):
    """What a device reads from: the three sources above, or anything with this method."""

    def read(self, t: float) -> PhantomSample: ...


@dataclass
class Tremor:
    """Physiological hand tremor: three sinusoids in the 8-12 Hz band on each axis.

    amplitude_m is the RMS displacement per axis, metres (0.1-0.5 mm is typical of surgeons).
    """

    amplitude_m: float = 0.0003
    seed: int = 0
    _freqs: np.ndarray = field(init=False, repr=False)
    _phases: np.ndarray = field(init=False, repr=False)
    _weights: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not np.isfinite(self.amplitude_m) or self.amplitude_m < 0:
            raise InputError(f"tremor amplitude {self.amplitude_m} m must be finite and >= 0")
        rng = np.random.default_rng(self.seed)
        # one sinusoid in each third of the band, so they beat fast and the RMS holds over ~1 s
        lo, hi = TREMOR_BAND_HZ
        edges = np.linspace(lo, hi, 4)
        self._freqs = rng.uniform(edges[:-1], edges[1:], size=(3, 3))
        self._phases = rng.uniform(0.0, 2 * np.pi, size=(3, 3))
        weights = rng.uniform(0.5, 1.0, size=(3, 3))
        # RMS of a sum of sinusoids: sqrt(sum(w^2) / 2)
        self._weights = weights / np.sqrt((weights**2).sum(axis=1, keepdims=True) / 2)

    def offset(self, t: float) -> np.ndarray:
        """(3,) tremor displacement at time t, metres."""
        waves = sin(2 * np.pi * self._freqs * t + self._phases)
        return self.amplitude_m * (self._weights * waves).sum(axis=1)


@dataclass(frozen=True)
class DeviceEvent:
    """Something the device refused or changed, reported to the operator."""

    t: float
    kind: str  # "non_finite_input"
    detail: str


@dataclass(frozen=True)
class DeviceSnapshot:
    """A `PhantomDevice`'s own state: its last good reading and how many events it reported."""

    last_good: PhantomSample
    have_good: bool
    events: int


class PhantomDevice:
    """One Phantom: polls its source, adds tremor, refuses non-finite readings.

    A reading with NaN or infinity is replaced by the last good one and reported as an event,
    so the simulation and any open recording carry on.
    """

    def __init__(self, source: PhantomSourceLike, *, tremor: Tremor | None = None) -> None:
        self.source = source
        self.tremor = tremor
        self.events: list[DeviceEvent] = []
        self._last_good = IDLE_SAMPLE
        self._have_good = False

    def read(self, t: float) -> PhantomSample | None:
        """The device's reading at time t, seconds; None until a first good reading arrives."""
        try:
            sample = self.source.read(t)
            position = np.asarray(sample.position, dtype=float).reshape(3)
            quat = np.asarray(sample.quat, dtype=float).reshape(4)
        except (ValueError, TypeError) as err:
            return self._refuse(t, f"unreadable input: {err}")
        values = position.tolist() + quat.tolist()
        if not all(map(math.isfinite, values)):
            return self._refuse(t, f"non-finite pose position={position} quat={quat}")
        norm = math.sqrt(sum(v * v for v in values[3:]))
        if norm < 1e-6:
            return self._refuse(t, f"zero quaternion {quat}")
        if self.tremor is not None:
            position = position + self.tremor.offset(t)
        if abs(norm - 1.0) > 1e-9:  # leave unit quaternions bit-identical (replays rely on it)
            quat = quat / norm
        good = PhantomSample(position, quat, bool(sample.button), bool(sample.clutch))
        self._last_good, self._have_good = good, True
        return good

    def snapshot(self) -> DeviceSnapshot:
        return DeviceSnapshot(self._last_good, self._have_good, len(self.events))

    def restore(self, snapshot: DeviceSnapshot) -> None:
        """Back to a `snapshot`: the events reported since are dropped with the ticks undone."""
        self._last_good, self._have_good = snapshot.last_good, snapshot.have_good
        del self.events[snapshot.events :]

    def _refuse(self, t: float, detail: str) -> PhantomSample | None:
        self.events.append(DeviceEvent(t, "non_finite_input", detail))
        return self._last_good if self._have_good else None
