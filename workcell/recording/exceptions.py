"""Errors raised by the recording format: every message names the file, channel, field or value."""

from __future__ import annotations

from pathlib import Path


class RecordingError(Exception):
    """Base class of every error raised by ``workcell.recording``."""


class ChannelSpecError(RecordingError):
    """A channel or field description is malformed (bad name, width, rate or first field)."""


class UnknownFieldError(RecordingError, LookupError):
    """A field or channel name that the recording does not contain was asked for."""


class RecordingFormatError(RecordingError):
    """The file is not a workcell recording: empty, not MCAP, or missing the workcell records."""


class TruncatedRecordingError(RecordingError):
    """The file has no footer or a corrupted tail; its readable part can be recovered.

    Attributes:
        path: the file.
        readable_s: seconds of recording that can be recovered.
        reason: what was wrong with the tail, e.g. "no footer (the writer did not close)".
    """

    def __init__(self, path: Path, readable_s: float, reason: str) -> None:
        self.path = path
        self.readable_s = readable_s
        self.reason = reason
        super().__init__(
            f"{path}: recording is incomplete ({reason}); {readable_s:.3f} s are readable: "
            "load it with load_recording(..., recover=True) or `workcell info --recover`, "
            "or rewrite it with recover_recording()"
        )


class UnsupportedVersionError(RecordingError):
    """The file was written by a newer format version than this reader understands."""

    def __init__(self, path: Path, file_version: object, supported: int) -> None:
        self.path = path
        self.file_version = file_version
        self.supported = supported
        super().__init__(
            f"{path}: format_version {file_version!r} is newer than the supported "
            f"format_version {supported}; upgrade skill-workcell to read it"
        )


class CsvFormatError(RecordingError):
    """A CSV file cannot be imported: unknown or missing column, bad cell, or bad time column."""


class RecordingWriteError(RecordingError):
    """A row or metadata change was refused, or the file could not be written."""
