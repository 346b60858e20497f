"""Crash safety: truncated, corrupted and SIGKILLed recordings are refused or recovered."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from recording_helpers.rows import rows, specs

from workcell.recording import (
    RecordingFormatError,
    RecordingMetadata,
    RecordingWriter,
    TruncatedRecordingError,
    load_recording,
    recover_recording,
)
from workcell.recording.scan import scan_file

ROOT = Path(__file__).resolve().parents[1]
HELPER = Path(__file__).resolve().parent / "recording_helpers" / "realtime_writer.py"


def _write_tracking_flushes(path: Path, seconds: float) -> list[tuple[int, int]]:
    """Writes ``seconds`` of all three channels tick by tick; returns (file size, samples rows)
    each time the file grew, i.e. at every flushed batch, ending with the closed file."""
    samples, inputs, states = specs()
    with RecordingWriter(path, RecordingMetadata(task="t"), specs(), clock=lambda: 0.0) as writer:
        flushes = [(path.stat().st_size, 0)]  # header and metadata, no rows

        def append(name: str, row: np.ndarray) -> None:
            writer.append(name, row)
            size = path.stat().st_size
            if size > flushes[-1][0]:
                flushes.append((size, writer.row_counts["samples"]))

        for tick in range(round(seconds * 1000)):
            append("input", rows(inputs, tick, tick + 1)[0])
            if tick % 2 == 0:
                append("samples", rows(samples, tick // 2, tick // 2 + 1)[0])
            if tick % 100 == 0:
                append("state", rows(states, tick // 100, tick // 100 + 1)[0])
        total = writer.row_counts["samples"]
    flushes.append((path.stat().st_size, total))
    return flushes


def test_truncation_at_random_offsets_recovers_every_flushed_batch(tmp_path: Path) -> None:
    path = tmp_path / "full.mcap"
    flushes = _write_tracking_flushes(path, seconds=3.0)
    data = path.read_bytes()
    samples, inputs, _ = specs()
    expected = rows(samples, 0, flushes[-1][1])
    rng = np.random.default_rng(2024)
    offsets = sorted(rng.integers(flushes[0][0], len(data) - 1, size=40))
    for offset in offsets:
        cut = tmp_path / f"cut_{offset}.mcap"
        cut.write_bytes(data[:offset])
        with pytest.raises(TruncatedRecordingError, match=r"s are readable.*recover=True") as info:
            load_recording(cut)
        recording = load_recording(cut, recover=True)
        assert recording.recovered and recording.metadata.extra["recovered"] is True
        flushed = max(n for size, n in flushes if size <= offset)
        next_flush = min(n for size, n in flushes if size > offset)
        got = recording.channels["samples"].rows if recording.channels else expected[:0]
        assert flushed <= len(got) <= next_flush, f"cut at byte {offset}"
        assert got.tobytes() == expected[: len(got)].tobytes()
        written_s = (flushed - 1) / samples.rate_hz if flushed else 0.0
        assert abs(recording.duration_s - written_s) < 1.0
        assert info.value.readable_s == pytest.approx(recording.duration_s)
        if recording.inputs is not None:
            assert (
                recording.inputs.rows.tobytes() == rows(inputs, 0, len(recording.inputs)).tobytes()
            )


def test_corrupted_last_batch_is_dropped_and_the_rest_recovered(tmp_path: Path) -> None:
    path = tmp_path / "corrupt.mcap"
    _write_tracking_flushes(path, seconds=1.0)
    scanned = scan_file(path)
    last_chunk = scanned.messages[-1][0]
    data = bytearray(path.read_bytes())
    data[last_chunk + 60] ^= 0xFF  # inside the compressed batch: the CRC or zstd catches it
    path.write_bytes(bytes(data))
    with pytest.raises(TruncatedRecordingError, match=f"record at byte {last_chunk} is corrupt"):
        load_recording(path)
    recording = load_recording(path, recover=True)
    samples = recording.channels["samples"]
    complete = len(rows(specs()[0], 0, 500))
    assert 0 < len(samples) < complete
    assert samples.rows.tobytes() == rows(specs()[0], 0, len(samples)).tobytes()


def test_recover_recording_rewrites_a_complete_file(tmp_path: Path) -> None:
    path = tmp_path / "full.mcap"
    _write_tracking_flushes(path, seconds=2.0)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    fixed = recover_recording(cut, tmp_path / "fixed.mcap")
    again = load_recording(tmp_path / "fixed.mcap")  # complete: no recover needed
    assert fixed.recovered and again.recovered  # the rewrite keeps the provenance
    assert "recovery_problem" in again.metadata.extra
    partial = load_recording(cut, recover=True)
    for name, channel in partial.channels.items():
        assert again.channels[name].rows.tobytes() == channel.rows.tobytes()
    with pytest.raises(RecordingFormatError, match="not over the original"):
        recover_recording(cut, cut)


def test_file_killed_before_its_first_batch_keeps_its_metadata(tmp_path: Path) -> None:
    path = tmp_path / "early.mcap"
    writer = RecordingWriter(path, RecordingMetadata(task="early", seed=5), specs())
    writer.append("samples", rows(specs()[0], 0, 1)[0])  # buffered, never flushed
    with pytest.raises(TruncatedRecordingError, match="0.000 s are readable"):
        load_recording(path)
    recording = load_recording(path, recover=True)
    assert (recording.metadata.task, recording.metadata.seed) == ("early", 5)
    assert recording.channels == {} and recording.duration_s == 0.0
    with pytest.raises(RecordingFormatError, match="no complete batch"):
        recover_recording(path, tmp_path / "out.mcap")
    writer.close()


@pytest.mark.slow
def test_sigkill_loses_at_most_the_last_second(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")])}
    proc = subprocess.Popen(
        [sys.executable, str(HELPER), str(path), "10.0"],
        stdout=subprocess.PIPE,
        env=env,
        text=True,
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
        started = time.monotonic()
        time.sleep(2.0)
        proc.send_signal(signal.SIGKILL)
        elapsed = time.monotonic() - started
    finally:
        proc.kill()
        proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    with pytest.raises(TruncatedRecordingError, match="no footer"):
        load_recording(path)
    recording = load_recording(path, recover=True)
    samples, inputs, states = specs()
    for spec in (samples, inputs, states):
        got = recording.channel(spec.name).rows
        assert got.tobytes() == rows(spec, 0, len(got)).tobytes(), spec.name
    recovered_s = recording.channel("samples").t[-1]
    assert recovered_s >= elapsed - 1.0, f"recovered {recovered_s:.3f} s of {elapsed:.3f} s"
    assert recording.metadata.task == "realtime" and recording.metadata.seed == 7
