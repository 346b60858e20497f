"""Crash-safe writer of one demonstration file (docs/recording-format.md, "Crash behaviour").

Rows are buffered per channel and written as one MCAP message per channel per batch, each batch
in its own zstd-compressed, CRC-checked MCAP chunk. A batch is handed to the OS whenever the
buffered rows of a channel span ``flush_interval_s`` of recording time or ``flush_wall_s`` of wall
time has passed, so a process killed with SIGKILL loses at most the rows of the batch in progress.
The file is written in place at ``path``; a killed writer leaves it without a footer, which
``load_recording(path, recover=True)`` reads up to the last complete batch.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np
import numpy.typing as npt
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from workcell.recording.channels import ChannelSpec
from workcell.recording.exceptions import RecordingWriteError
from workcell.recording.format import (
    FORMAT_VERSION,
    MESSAGE_ENCODING,
    METADATA_JSON_KEY,
    METADATA_NAME,
    PROFILE,
    ROW_DTYPE,
    SCHEMA_ENCODING,
    RecordingMetadata,
    schema_json,
)
from workcell.recording.rows import checked_rows

FLUSH_WALL_S = 0.5  # s of wall clock after which buffered rows are written even if few
FSYNC_INTERVAL_S = 1.0  # s of wall clock between fsyncs; SIGKILL needs none, power loss does
CHUNK_SIZE = 8 * 2**20  # bytes; chunks normally end at each flush, long before this


def time_ns(t: float) -> int:
    """Returns MCAP's unsigned nanosecond timestamp for a row time ``t`` in seconds."""
    return min(max(round(t * 1e9), 0), 2**64 - 1)


@dataclass
class _ChannelState:
    spec: ChannelSpec
    channel_id: int
    blocks: list[np.ndarray] = field(default_factory=list)
    buffered_first_t: float = float("nan")
    last_t: float = -float("inf")
    rows_written: int = 0
    batches: int = 0


class RecordingWriter:
    """Writes one recording file: rows of several channels plus metadata.

    Use as a context manager, or call :meth:`close`; an unclosed file is still recoverable.

    Args:
        path: the ``.mcap`` file to create.
        metadata: what the recording is; ``present_fields`` defaults to every field.
        channels: the channel layouts, e.g. ``[sample_channel(), input_channel()]``.
        flush_interval_s: s of recording time after which a channel's rows are written.
        flush_wall_s: s of wall clock after which buffered rows are written anyway.
        fsync_interval_s: minimum s of wall clock between ``os.fsync`` calls.
        overwrite: replace an existing file instead of refusing.
        clock: wall clock in seconds (monotonic), replaceable in tests.

    Raises:
        RecordingWriteError: bad metadata or channels, or the file cannot be created.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        metadata: RecordingMetadata,
        channels: Sequence[ChannelSpec],
        *,
        flush_interval_s: float = 0.25,
        flush_wall_s: float = FLUSH_WALL_S,
        fsync_interval_s: float = FSYNC_INTERVAL_S,
        overwrite: bool = False,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._path = Path(path)
        names = [spec.name for spec in channels]
        if not names or len(set(names)) != len(names):
            raise RecordingWriteError(f"{self._path}: channel names {names} must be unique, >= 1")
        self._specs = {spec.name: spec for spec in channels}
        if not metadata.present_fields:
            metadata = metadata.replace(
                present_fields={spec.name: spec.field_names for spec in channels}
            )
        self._metadata = self._checked(metadata.replace(format_version=FORMAT_VERSION))
        self._flush_interval_s = flush_interval_s
        self._flush_wall_s = flush_wall_s
        self._fsync_interval_s = fsync_interval_s
        self._clock = clock
        self._closed = False
        try:
            self._file: IO[bytes] = open(self._path, "wb" if overwrite else "xb")
        except OSError as exc:
            raise RecordingWriteError(f"{self._path}: cannot create recording: {exc}") from exc
        self._mcap = Writer(
            self._file,
            chunk_size=CHUNK_SIZE,
            compression=CompressionType.ZSTD,
            use_chunking=True,
        )
        with self._guard():
            self._mcap.start(PROFILE, f"workcell.recording; {LIBRARY_IDENTIFIER}")
        self._channels: dict[str, _ChannelState] = {}
        for spec in channels:
            schema_id = self._mcap.register_schema(spec.name, SCHEMA_ENCODING, schema_json(spec))
            channel_id = self._mcap.register_channel(
                spec.name, MESSAGE_ENCODING, schema_id, {"dtype": ROW_DTYPE}
            )
            self._channels[spec.name] = _ChannelState(spec, channel_id)
        self._metadata_dirty = True
        self._last_flush_wall = self._last_fsync_wall = clock()
        self._flush(final=False, sync=True)

    @property
    def path(self) -> Path:
        """The file being written."""
        return self._path

    @property
    def metadata(self) -> RecordingMetadata:
        """The metadata that will be written at the next flush and at close."""
        return self._metadata

    @property
    def channels(self) -> tuple[ChannelSpec, ...]:
        """The channel layouts, in registration order."""
        return tuple(self._specs.values())

    @property
    def row_counts(self) -> dict[str, int]:
        """Rows accepted so far per channel (written or buffered)."""
        return {
            name: state.rows_written + sum(len(block) for block in state.blocks)
            for name, state in self._channels.items()
        }

    @property
    def closed(self) -> bool:
        """True after :meth:`close`."""
        return self._closed

    def append(self, channel_name: str, row: npt.ArrayLike) -> None:
        """Appends one row to a channel.

        Args:
            channel_name: e.g. "samples".
            row: (width,) float64 row, ``t`` first (seconds, finite, non-decreasing).

        Raises:
            RecordingWriteError: unknown channel, wrong width, bad ``t``, or writer closed. The
                row is dropped and the file stays valid; later appends still work.
        """
        state = self._state(channel_name)
        block = checked_rows(row, state.spec, ndim=1, last_t=state.last_t, origin=str(self._path))
        self._buffer(state, block)

    def append_rows(self, channel_name: str, rows: npt.ArrayLike) -> None:
        """Appends a block of rows to a channel: (k, width) float64, ``t`` in column 0.

        Raises:
            RecordingWriteError: as :meth:`append`; a bad block is dropped whole.
        """
        state = self._state(channel_name)
        block = checked_rows(rows, state.spec, ndim=2, last_t=state.last_t, origin=str(self._path))
        if len(block):
            self._buffer(state, block)

    def set_labels(self, labels: Mapping[str, Any]) -> None:
        """Replaces the free-form labels (JSON-able); written at the next flush and at close."""
        self.update_metadata(labels=dict(labels))

    def update_metadata(self, **changes: Any) -> None:
        """Changes metadata fields, e.g. ``update_metadata(labels=..., settings=...)``.

        The new metadata is written at the next flush (so a crash keeps it) and at close.

        Raises:
            RecordingWriteError: ``format_version`` changed, an unknown field, a value that is not
                JSON-able, or present_fields naming an unknown channel or field.
        """
        self._check_open()
        if "format_version" in changes:
            raise RecordingWriteError(f"{self._path}: format_version cannot be changed")
        try:
            updated = self._metadata.replace(**changes)
        except TypeError as exc:
            raise RecordingWriteError(f"{self._path}: bad metadata change: {exc}") from exc
        self._metadata = self._checked(updated)
        self._metadata_dirty = True

    def flush(self) -> None:
        """Writes every buffered row now and hands the file to the OS (with ``os.fsync``)."""
        self._check_open()
        self._flush(final=False, sync=True)

    def close(self) -> None:
        """Writes the remaining rows, the final metadata and the MCAP summary and footer."""
        if self._closed:
            return
        self._metadata_dirty = True
        try:
            self._flush(final=True, sync=False)
            with self._guard():
                self._mcap.finish()
                self._file.flush()
                os.fsync(self._file.fileno())
        finally:
            self._closed = True
            self._file.close()

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def _state(self, channel_name: str) -> _ChannelState:
        self._check_open()
        state = self._channels.get(channel_name)
        if state is None:
            raise RecordingWriteError(
                f"{self._path}: unknown channel {channel_name!r}; channels: "
                f"{', '.join(self._channels)}"
            )
        return state

    def _buffer(self, state: _ChannelState, block: np.ndarray) -> None:
        if not state.blocks:
            state.buffered_first_t = float(block[0, 0])
        state.blocks.append(block)
        state.last_t = float(block[-1, 0])
        now = self._clock()
        if (
            state.last_t - state.buffered_first_t >= self._flush_interval_s
            or now - self._last_flush_wall >= self._flush_wall_s
        ):
            self._flush(final=False, sync=now - self._last_fsync_wall >= self._fsync_interval_s)

    def _flush(self, *, final: bool, sync: bool) -> None:
        with self._guard():
            for state in self._channels.values():
                if not state.blocks:
                    continue
                block = np.concatenate(state.blocks) if len(state.blocks) > 1 else state.blocks[0]
                t0, t1 = float(block[0, 0]), float(block[-1, 0])
                data = block.astype(ROW_DTYPE, copy=False).tobytes()
                self._mcap.add_message(
                    state.channel_id, time_ns(t0), data, time_ns(t1), state.batches
                )
                state.rows_written += len(block)
                state.batches += 1
                state.blocks.clear()
            if self._metadata_dirty:
                record = {METADATA_JSON_KEY: self._metadata.to_json(), "final": str(final).lower()}
                self._mcap.add_metadata(METADATA_NAME, record)
                self._metadata_dirty = False
            self._mcap.flush()  # ends the chunk: the batch is complete on disk
            now = self._clock()
            self._last_flush_wall = now
            if sync:
                os.fsync(self._file.fileno())
                self._last_fsync_wall = now

    @contextmanager
    def _guard(self) -> Iterator[None]:
        try:
            yield
        except OSError as exc:
            raise RecordingWriteError(f"{self._path}: write failed: {exc}") from exc

    def _check_open(self) -> None:
        if self._closed:
            raise RecordingWriteError(f"{self._path}: recording is closed")

    def _checked(self, metadata: RecordingMetadata) -> RecordingMetadata:
        for channel, names in metadata.present_fields.items():
            spec = self._specs.get(channel)
            if spec is None:
                raise RecordingWriteError(
                    f"{self._path}: present_fields names unknown channel {channel!r}"
                )
            unknown = sorted(set(names) - set(spec.field_names))
            if unknown:
                raise RecordingWriteError(
                    f"{self._path}: present_fields[{channel!r}] names unknown fields {unknown}"
                )
        try:
            metadata.to_json()
        except (TypeError, ValueError) as exc:
            raise RecordingWriteError(f"{self._path}: metadata is not JSON-able: {exc}") from exc
        return metadata


__all__ = ["RecordingWriter"]
