"""Demonstration recordings: a documented, versioned, crash-safe MCAP format.

One file per demonstration holds channels of float64 rows (``samples``, ``input``, ``state``) and
JSON metadata; see docs/recording-format.md. The CLI hooks live in
``workcell.recording.commands`` (not imported here, so that module can run with ``python -m``).
"""

from __future__ import annotations

from workcell.recording.channels import (
    ARMS,
    INPUT,
    SAMPLES,
    STATE,
    ChannelSpec,
    FieldSpec,
    input_channel,
    sample_channel,
    state_channel,
)
from workcell.recording.csv_io import (
    CSV_HEADER,
    export_csv,
    import_csv,
    import_csv_to_recording,
)
from workcell.recording.exceptions import (
    ChannelSpecError,
    CsvFormatError,
    RecordingError,
    RecordingFormatError,
    RecordingWriteError,
    TruncatedRecordingError,
    UnknownFieldError,
    UnsupportedVersionError,
)
from workcell.recording.format import FORMAT_VERSION, RecordingMetadata, hash_model
from workcell.recording.reader import ChannelData, Recording, load_recording, recover_recording
from workcell.recording.summary import RecordingSummary, summarize
from workcell.recording.writer import RecordingWriter

__all__ = [
    "ARMS",
    "CSV_HEADER",
    "FORMAT_VERSION",
    "INPUT",
    "SAMPLES",
    "STATE",
    "ChannelData",
    "ChannelSpec",
    "ChannelSpecError",
    "CsvFormatError",
    "FieldSpec",
    "Recording",
    "RecordingError",
    "RecordingFormatError",
    "RecordingMetadata",
    "RecordingSummary",
    "RecordingWriteError",
    "RecordingWriter",
    "TruncatedRecordingError",
    "UnknownFieldError",
    "UnsupportedVersionError",
    "export_csv",
    "hash_model",
    "import_csv",
    "import_csv_to_recording",
    "input_channel",
    "load_recording",
    "recover_recording",
    "sample_channel",
    "state_channel",
    "summarize",
]
