"""Recording demonstrations from the page: one crash-safe MCAP file per Record/Stop, in the
workcell's recording format (workcell/recording/), opened on a state-snapshot tick so that the
file starts with a snapshot and replays from its first row. Used from the physics thread only.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from ui.app.exceptions import CommandRefused
from ui.app.frame import RecordingStatus
from workcell.recording import RecordingWriter
from workcell.session import STATE_EVERY, TeleopSession
from workcell.session_recording import open_session_recording

NAME_CHARS = re.compile(r"[^A-Za-z0-9_-]+")
MAX_NAME = 40  # characters of a task or operator name kept in the file name


def clean_name(text: str, *, default: str) -> str:
    """A name safe in a file name: letters, digits, '_' and '-', at most MAX_NAME characters."""
    cleaned = NAME_CHARS.sub("_", str(text).strip()).strip("_")[:MAX_NAME]
    return cleaned or default


@dataclass(frozen=True)
class SavedRecording:
    """A finished recording of this server session."""

    path: Path
    task: str
    operator: str
    duration_s: float


class Recorder:
    """Starts, runs and closes the recording of a `TeleopSession`."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.saved: list[SavedRecording] = []
        self._writer: RecordingWriter | None = None
        self._pending: tuple[str, str] | None = None
        self._status: RecordingStatus | None = None
        self._start_t = 0.0

    @property
    def active(self) -> bool:
        """True while recording or waiting for the snapshot tick to start."""
        return self._writer is not None or self._pending is not None

    def request_start(self, task: str, operator: str) -> None:
        """Start at the next state-snapshot tick (within 0.1 s of simulated time).

        Raises:
            CommandRefused: already recording.
        """
        if self.active:
            raise CommandRefused("already recording; press Stop first")
        self._pending = (clean_name(task, default="demo"), clean_name(operator, default=""))

    def before_tick(self, session: TeleopSession) -> None:
        """Open the pending file when the coming tick writes a state snapshot."""
        if self._pending is None or session.tick_index % STATE_EVERY != 0:
            return
        task, operator = self._pending
        self._pending = None
        self.folder.mkdir(parents=True, exist_ok=True)
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
        who = f"_{operator}" if operator else ""
        path = self.folder / f"{task}{who}_{stamp}.mcap"
        n = 1
        while path.exists():
            n += 1
            path = self.folder / f"{task}{who}_{stamp}_{n}.mcap"
        self._writer = open_session_recording(
            path,
            session,
            task=task,
            operator=operator,
            settings={"source": "workcell serve", "started_wall": time.time()},
        )
        self._start_t = session.workcell.time
        self._status = RecordingStatus(str(path), task, operator, 0.0)

    def status(self, session: TeleopSession) -> RecordingStatus | None:
        if self._status is None:
            return None
        s = self._status
        return RecordingStatus(s.path, s.task, s.operator, session.workcell.time - self._start_t)

    def stop(self, session: TeleopSession) -> SavedRecording | None:
        """Close the file (footer, index, metadata with the session's events); None if idle."""
        self._pending = None
        writer, status = self._writer, self._status
        if writer is None or status is None:
            return None
        writer.update_metadata(labels={"events": session.events_summary()})
        writer.close()
        session.sink = None
        self._writer = self._status = None
        saved = SavedRecording(
            Path(status.path), status.task, status.operator, session.workcell.time - self._start_t
        )
        self.saved.append(saved)
        return saved
