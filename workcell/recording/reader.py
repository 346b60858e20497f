"""Loading recordings: every channel as one float64 array, metadata, and crash recovery."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from workcell.recording.channels import INPUT, SAMPLES, STATE, ChannelSpec
from workcell.recording.exceptions import (
    RecordingFormatError,
    TruncatedRecordingError,
    UnknownFieldError,
    UnsupportedVersionError,
)
from workcell.recording.format import (
    FORMAT_VERSION,
    MESSAGE_ENCODING,
    METADATA_JSON_KEY,
    METADATA_NAME,
    ROW_DTYPE,
    SCHEMA_ENCODING,
    RecordingMetadata,
    spec_from_schema,
)
from workcell.recording.scan import ScannedFile, scan_file
from workcell.recording.writer import RecordingWriter


@dataclass(frozen=True)
class ChannelData:
    """The rows of one channel.

    Attributes:
        spec: the channel layout.
        rows: (N, spec.width) float64 array, one row per sample, ``t`` in column 0.
    """

    spec: ChannelSpec
    rows: np.ndarray

    @property
    def t(self) -> np.ndarray:
        """(N,) row times, seconds."""
        return self.rows[:, 0]

    def field(self, name: str) -> np.ndarray:
        """Returns a field's columns: (N, width), or (N,) for a width-1 field (a view)."""
        columns = self.rows[:, self.spec.slice(name)]
        return columns[:, 0] if columns.shape[1] == 1 else columns

    @property
    def duration_s(self) -> float:
        """Time from the first to the last row, seconds (0 for fewer than two rows)."""
        return float(self.t[-1] - self.t[0]) if len(self.rows) > 1 else 0.0

    def __len__(self) -> int:
        return len(self.rows)


@dataclass(frozen=True)
class Recording:
    """A loaded recording file.

    Attributes:
        path: the file it was loaded from.
        metadata: its metadata; ``metadata.extra["recovered"]`` is True for a recovered file.
        channels: channel name -> rows, in the order the writer registered them.
    """

    path: Path
    metadata: RecordingMetadata
    channels: Mapping[str, ChannelData]

    def without_labels(self) -> Recording:
        """The same recording with its ground-truth labels removed: what learners get."""
        return Recording(self.path, self.metadata.replace(labels={}), self.channels)

    def channel(self, name: str) -> ChannelData:
        """Returns a channel's rows; raises UnknownFieldError listing the channels present."""
        if name not in self.channels:
            raise UnknownFieldError(
                f"{self.path}: no channel {name!r}; channels: {', '.join(self.channels) or 'none'}"
            )
        return self.channels[name]

    @property
    def samples(self) -> ChannelData | None:
        """The ``samples`` channel (tip poses, forces, grips), or None."""
        return self.channels.get(SAMPLES)

    @property
    def inputs(self) -> ChannelData | None:
        """The ``input`` channel (Phantom readings), or None."""
        return self.channels.get(INPUT)

    @property
    def states(self) -> ChannelData | None:
        """The ``state`` channel (MuJoCo and controller state snapshots), or None."""
        return self.channels.get(STATE)

    @property
    def duration_s(self) -> float:
        """From the earliest to the latest row time over all channels, seconds."""
        return _span_s(self.channels)

    @property
    def recovered(self) -> bool:
        """True when the file was incomplete and only its readable part was loaded."""
        return self.metadata.recovered


def load_recording(path: str | os.PathLike[str], *, recover: bool = False) -> Recording:
    """Loads a recording file.

    Args:
        path: a ``.mcap`` file written by :class:`RecordingWriter`.
        recover: load the readable part of a file without footer or with a corrupt tail, marking
            ``metadata.extra["recovered"] = True`` and ``extra["recovery_problem"]``.

    Raises:
        RecordingFormatError: empty, not MCAP, or not a workcell recording.
        UnsupportedVersionError: written by a newer format version.
        TruncatedRecordingError: incomplete and ``recover`` is False; says how much is readable.
    """
    path = Path(path)
    scanned = scan_file(path)
    _last_metadata(path, scanned, scanned.file_bytes)  # version check before decoding schemas
    specs = _specs(path, scanned)
    cut, problem = _first_bad_message(scanned, specs)
    metadata_json = _last_metadata(path, scanned, cut)
    channels = _assemble(scanned, specs, cut)
    if problem:
        if not recover:
            raise TruncatedRecordingError(path, _span_s(channels), problem)
        metadata_json = {**metadata_json, "recovered": True, "recovery_problem": problem}
    metadata = RecordingMetadata.from_json_dict(metadata_json, origin=str(path))
    return Recording(path, metadata, channels)


def recover_recording(
    path: str | os.PathLike[str], out_path: str | os.PathLike[str], *, overwrite: bool = False
) -> Recording:
    """Rewrites the readable part of a (killed or damaged) recording into a complete file.

    Args:
        path: the incomplete file; it is not modified.
        out_path: the new, complete file.
        overwrite: replace ``out_path`` if it exists.

    Returns:
        The rewritten recording, loaded from ``out_path``.

    Raises:
        RecordingFormatError: ``out_path`` is ``path``, or no complete batch of rows is readable.
    """
    path, out_path = Path(path), Path(out_path)
    if out_path.resolve() == path.resolve():
        raise RecordingFormatError(f"{path}: recover into a new file, not over the original")
    recording = load_recording(path, recover=True)
    if not recording.channels:
        raise RecordingFormatError(f"{path}: no complete batch of rows to recover")
    present = {
        name: fields
        for name, fields in recording.metadata.present_fields.items()
        if name in recording.channels
    }
    metadata = recording.metadata.replace(present_fields=present)
    specs = [data.spec for data in recording.channels.values()]
    with RecordingWriter(out_path, metadata, specs, overwrite=overwrite) as writer:
        for name, data in recording.channels.items():
            writer.append_rows(name, data.rows)
    return load_recording(out_path)


def _span_s(channels: Mapping[str, ChannelData]) -> float:
    """From the earliest to the latest row time over the channels, seconds (0 without rows)."""
    filled = [data.t for data in channels.values() if len(data)]
    if not filled:
        return 0.0
    return float(max(t[-1] for t in filled) - min(t[0] for t in filled))


def _specs(path: Path, scanned: ScannedFile) -> dict[int, ChannelSpec]:
    """Returns channel id -> layout for the workcell channels (others are skipped)."""
    specs: dict[int, ChannelSpec] = {}
    for channel_id, channel in sorted(scanned.channels.items()):
        schema = scanned.schemas.get(channel.schema_id)
        if (
            channel.message_encoding == MESSAGE_ENCODING
            and schema is not None
            and schema.encoding == SCHEMA_ENCODING
        ):
            specs[channel_id] = spec_from_schema(schema.data, origin=str(path))
    return specs


def _first_bad_message(scanned: ScannedFile, specs: Mapping[int, ChannelSpec]) -> tuple[int, str]:
    """Returns the byte offset where readable data ends and why ("" when the file is complete)."""
    for offset, message in scanned.messages:
        if message.channel_id not in scanned.channels:
            return offset, f"message at byte {offset} has unknown channel {message.channel_id}"
        spec = specs.get(message.channel_id)
        if spec is not None and len(message.data) % (8 * spec.width):
            return offset, (
                f"message at byte {offset} of channel {spec.name!r} has {len(message.data)} "
                f"bytes, not whole rows of {spec.width} float64"
            )
    return scanned.file_bytes, scanned.problem


def _last_metadata(path: Path, scanned: ScannedFile, cut: int) -> dict[str, Any]:
    """Returns the JSON of the last readable ``workcell`` metadata record, version-checked."""
    found: dict[str, Any] | None = None
    for offset, record in scanned.metadata:
        if offset >= cut or record.name != METADATA_NAME:
            continue
        try:
            decoded = json.loads(record.metadata[METADATA_JSON_KEY])
        except (KeyError, json.JSONDecodeError) as exc:
            raise RecordingFormatError(
                f"{path}: metadata record at byte {offset} is not workcell JSON: {exc}"
            ) from exc
        if isinstance(decoded, dict):
            found = decoded
    if found is None:
        damage = f" (damaged: {scanned.problem})" if scanned.problem else ""
        raise RecordingFormatError(
            f"{path}: no '{METADATA_NAME}' metadata record; not a workcell recording{damage}"
        )
    version = found.get("format_version")
    if isinstance(version, int) and not isinstance(version, bool) and version > FORMAT_VERSION:
        raise UnsupportedVersionError(path, version, FORMAT_VERSION)
    return found


def _assemble(
    scanned: ScannedFile, specs: Mapping[int, ChannelSpec], cut: int
) -> dict[str, ChannelData]:
    """Concatenates each workcell channel's message payloads before ``cut`` into one array."""
    parts: dict[int, list[np.ndarray]] = {channel_id: [] for channel_id in specs}
    for offset, message in scanned.messages:
        if offset < cut and message.channel_id in parts:
            parts[message.channel_id].append(np.frombuffer(message.data, dtype=ROW_DTYPE))
    channels: dict[str, ChannelData] = {}
    for channel_id, spec in specs.items():
        chunks = parts[channel_id]
        flat = np.concatenate(chunks) if chunks else np.empty(0, dtype=ROW_DTYPE)
        rows = flat.astype(np.float64, copy=False).reshape(-1, spec.width)
        channels[spec.name] = ChannelData(spec, rows)
    return channels
