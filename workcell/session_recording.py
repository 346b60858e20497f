"""Opening a recording for a session: channels, metadata and the crash-safe writer."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco

from workcell.exact import ARITHMETIC_VERSION
from workcell.model import model_sha256
from workcell.phantom import PHANTOM_HZ
from workcell.recording import (
    RecordingMetadata,
    RecordingWriter,
    input_channel,
    sample_channel,
    state_channel,
)
from workcell.session import CONTROLLER_WIDTH, SAMPLE_EVERY, STATE_EVERY, TeleopSession
from workcell.workcell import FORCE_HZ, PHYSICS_HZ


def open_session_recording(
    path: str | Path,
    session: TeleopSession,
    *,
    task: str,
    operator: str = "",
    seed: int | None = None,
    labels: dict[str, Any] | None = None,
    settings: dict[str, Any] | None = None,
    overwrite: bool = False,
) -> RecordingWriter:
    """A writer for `session`'s rows, with the metadata a replay needs; also sets the sink.

    The caller closes the writer (or uses it as a context manager); rows are flushed to disk
    at least every half second, so a crash loses at most the last second.
    """
    wc = session.workcell
    record_hz = PHYSICS_HZ / SAMPLE_EVERY
    state_hz = PHYSICS_HZ / STATE_EVERY
    all_settings: dict[str, Any] = {
        "teleop": session.settings.to_dict(),
        "scene": wc.scene_path.name,
        "physics_hz": PHYSICS_HZ,
        # The same input reproduces a recording only on the same engine (docs/workcell.md).
        "mujoco_version": mujoco.__version__,
        "arithmetic_version": ARITHMETIC_VERSION,  # and on the same arithmetic (exact.py)
    }
    if wc.thread_pose is not None:
        all_settings["thread_pose"] = wc.thread_pose.to_list()
    all_settings.update(settings or {})
    metadata = RecordingMetadata(
        task=task,
        operator=operator,
        seed=seed,
        model_sha256=model_sha256(wc.scene_path),
        rates={
            "pose_hz": PHANTOM_HZ,
            "force_hz": FORCE_HZ,
            "record_hz": record_hz,
            "state_hz": state_hz,
        },
        labels=labels or {},
        settings=all_settings,
    )
    channels = [
        sample_channel(record_hz),
        input_channel(PHANTOM_HZ),
        state_channel(wc.state_size, CONTROLLER_WIDTH, state_hz),
    ]
    writer = RecordingWriter(path, metadata, channels, overwrite=overwrite)
    session.sink = writer
    return writer
