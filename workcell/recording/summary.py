"""A recording at a glance: what `workcell info` prints (duration, channels, per-arm figures)."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from workcell.exact import arithmetic_version_of
from workcell.recording.channels import ARMS
from workcell.recording.reader import ChannelData, Recording


@dataclass(frozen=True)
class ChannelSummary:
    """One channel: name, number of rows, nominal rate (Hz) and time span (s)."""

    name: str
    rows: int
    rate_hz: float
    duration_s: float
    present_fields: tuple[str, ...]


@dataclass(frozen=True)
class ArmSummary:
    """Per-arm figures from ``samples``; None when the field holds no data.

    Attributes:
        arm: "left" or "right".
        path_length_m: length of the tip path, metres (sum of the steps between finite samples).
        max_force_n: largest tip force magnitude, newtons.
    """

    arm: str
    path_length_m: float | None
    max_force_n: float | None


@dataclass(frozen=True)
class RecordingSummary:
    """The figures `workcell info` shows for one file."""

    path: str
    file_bytes: int
    task: str
    operator: str
    seed: int | None
    created_utc: str
    source: str
    format_version: int
    model_sha256: str | None
    mujoco_version: str | None  # the engine a session ran on (None: not recorded)
    arithmetic_version: int  # the simulation's arithmetic (workcell/exact.py; 0: older)
    duration_s: float
    recovered: bool
    recovery_problem: str
    channels: tuple[ChannelSummary, ...]
    label_count: int
    label_keys: tuple[str, ...]
    arms: tuple[ArmSummary, ...]

    def to_json(self) -> dict[str, Any]:
        """Returns the summary as a JSON-able dict."""
        return asdict(self)


def summarize(recording: Recording) -> RecordingSummary:
    """Computes the summary of a loaded recording (its file must still exist for the size)."""
    meta = recording.metadata
    channels = tuple(
        ChannelSummary(
            name=name,
            rows=len(data),
            rate_hz=data.spec.rate_hz,
            duration_s=data.duration_s,
            present_fields=tuple(meta.present_fields.get(name, data.spec.field_names)),
        )
        for name, data in recording.channels.items()
    )
    samples = recording.samples
    arms = tuple(_arm_summary(samples, arm) for arm in ARMS) if samples is not None else ()
    return RecordingSummary(
        path=str(recording.path),
        file_bytes=os.path.getsize(recording.path) if recording.path.exists() else 0,
        task=meta.task,
        operator=meta.operator,
        seed=meta.seed,
        created_utc=meta.created_utc,
        source=meta.source,
        format_version=meta.format_version,
        model_sha256=meta.model_sha256,
        mujoco_version=(
            None if (v := meta.settings.get("mujoco_version")) is None else str(v)
        ),
        arithmetic_version=arithmetic_version_of(meta.settings),
        duration_s=recording.duration_s,
        recovered=meta.recovered,
        recovery_problem=str(meta.extra.get("recovery_problem", "")),
        channels=channels,
        label_count=sum(len(v) if isinstance(v, list | dict) else 1 for v in meta.labels.values()),
        label_keys=tuple(meta.labels),
        arms=arms,
    )


def _arm_summary(samples: ChannelData, arm: str) -> ArmSummary:
    steps = np.linalg.norm(np.diff(samples.field(f"{arm}/tip_pos"), axis=0), axis=1)
    forces = np.linalg.norm(samples.field(f"{arm}/force"), axis=1)
    finite_steps = steps[np.isfinite(steps)]
    finite_forces = forces[np.isfinite(forces)]
    return ArmSummary(
        arm=arm,
        path_length_m=float(finite_steps.sum()) if finite_steps.size else None,
        max_force_n=float(finite_forces.max()) if finite_forces.size else None,
    )
