"""A forgiving MCAP record scanner: every complete, valid record up to the first bad byte.

The ``mcap`` package's readers expect a well-formed file. A recording whose writer was killed ends
mid-record and has no summary or footer, so this scanner walks the record framing itself
(opcode: 1 byte, length: uint64 little-endian, body), parses each body with ``mcap.records``,
checks chunk CRCs, and stops at the first record that is cut off or does not parse.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

from workcell.recording.exceptions import RecordingFormatError

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEADER = 9  # bytes: opcode (1) + body length (8)
_MESSAGE_HEADER = 22  # bytes: channel id (2) + sequence (4) + log time (8) + publish time (8)


@dataclass
class ScannedFile:
    """The records of a file's data section, in file order, up to the first bad record.

    Attributes:
        schemas: schema id -> Schema record.
        channels: channel id -> Channel record.
        messages: (byte offset of the record holding it, Message) in file order.
        metadata: (byte offset, Metadata record) in file order.
        complete: True when a footer and the closing magic were found and nothing was bad.
        problem: why the file is not complete, "" when it is.
        file_bytes: size of the file.
    """

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[tuple[int, Message]] = field(default_factory=list)
    metadata: list[tuple[int, Metadata]] = field(default_factory=list)
    complete: bool = False
    problem: str = ""
    file_bytes: int = 0


def scan_file(path: Path) -> ScannedFile:
    """Reads ``path`` and collects its records up to the first truncated or corrupt one.

    Raises:
        RecordingFormatError: the file cannot be read, is empty, or does not start with MCAP magic.
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise RecordingFormatError(f"{path}: cannot read: {exc}") from exc
    if not data:
        raise RecordingFormatError(f"{path}: file is empty, not a recording")
    if data[: len(MAGIC)] != MAGIC:
        raise RecordingFormatError(f"{path}: not an MCAP file (no MCAP magic at the start)")
    result = ScannedFile(file_bytes=len(data))
    view = memoryview(data)
    pos = len(MAGIC)
    in_data_section = True
    while True:
        if pos == len(data):
            result.problem = f"no footer: the file ends at byte {pos} (the writer did not close)"
            return result
        if len(data) - pos < _RECORD_HEADER:
            result.problem = f"record header cut off at byte {pos}"
            return result
        opcode = data[pos]
        end = pos + _RECORD_HEADER + int.from_bytes(data[pos + 1 : pos + _RECORD_HEADER], "little")
        if end > len(data):
            result.problem = f"record at byte {pos} is cut off ({end - len(data)} bytes missing)"
            return result
        body = view[pos + _RECORD_HEADER : end]
        try:
            records = _parse(opcode, body) if in_data_section or opcode == Opcode.FOOTER else []
        except Exception as exc:  # the mcap parsers raise many types on bad bytes
            result.problem = f"record at byte {pos} is corrupt ({type(exc).__name__}: {exc})"
            return result
        for record in records:
            if isinstance(record, Schema):
                result.schemas[record.id] = record
            elif isinstance(record, Channel):
                result.channels[record.id] = record
            elif isinstance(record, Message):
                result.messages.append((pos, record))
            elif isinstance(record, Metadata):
                result.metadata.append((pos, record))
            elif isinstance(record, DataEnd):
                in_data_section = False  # the summary repeats schemas and channels; skip it
            elif isinstance(record, Footer):
                if data[end : end + len(MAGIC)] != MAGIC:
                    result.problem = f"footer at byte {pos} is not followed by the closing magic"
                    return result
                result.complete = True
                return result
        pos = end


def _parse(opcode: int, body: memoryview) -> list[object]:
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.MESSAGE:
        if len(body) < _MESSAGE_HEADER:
            raise ValueError(f"message body of {len(body)} bytes")
        return [Message.read(stream, len(body))]
    if opcode == Opcode.CHUNK:
        # The chunk CRC covers every message, so a corrupt batch is never loaded.
        return list(breakup_chunk(Chunk.read(stream), validate_crc=True))
    readers: dict[int, Callable[[ReadDataStream], object]] = {
        Opcode.SCHEMA: Schema.read,
        Opcode.CHANNEL: Channel.read,
        Opcode.METADATA: Metadata.read,
        Opcode.DATA_END: DataEnd.read,
        Opcode.FOOTER: Footer.read,
    }
    reader = readers.get(opcode)
    if reader is None:
        return []  # header, indexes, attachments, statistics: not needed to load
    return [reader(stream)]
