"""Writing and loading recordings: bit-exact round trips, metadata, refused rows, speed."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from recording_helpers.rows import CONTROLLER_WIDTH, STATE_WIDTH, random_rows, specs

from workcell.recording import (
    RecordingMetadata,
    RecordingWriteError,
    RecordingWriter,
    UnknownFieldError,
    load_recording,
    sample_channel,
)


def _write(path: Path, blocks: dict[str, np.ndarray], **options: object) -> RecordingMetadata:
    metadata = RecordingMetadata(task="suture_throw", operator="bob", seed=3)
    with RecordingWriter(path, metadata, specs(), **options) as writer:  # type: ignore[arg-type]
        for name, block in blocks.items():
            for start in range(0, len(block), 37):  # uneven batches on purpose
                writer.append_rows(name, block[start : start + 37])
    return metadata


def test_all_three_channels_round_trip_bit_exact(tmp_path: Path) -> None:
    samples, inputs, states = specs()
    blocks = {
        "samples": random_rows(samples, 1500, seed=1),
        "input": random_rows(inputs, 3000, seed=2),
        "state": random_rows(states, 31, seed=3),
    }
    path = tmp_path / "demo.mcap"
    _write(path, blocks)
    recording = load_recording(path)
    assert list(recording.channels) == ["samples", "input", "state"]
    for name, block in blocks.items():
        rows = recording.channel(name).rows
        assert rows.dtype == np.float64 and rows.shape == block.shape
        assert rows.tobytes() == block.tobytes()  # bit-exact, NaN payloads included
    assert recording.channel("state").spec.field("state").width == STATE_WIDTH
    assert recording.channel("state").spec.field("controller").width == CONTROLLER_WIDTH
    assert not recording.recovered


def test_single_rows_and_field_access(tmp_path: Path) -> None:
    spec = sample_channel()
    block = random_rows(spec, 400, seed=4)
    path = tmp_path / "rows.mcap"
    with RecordingWriter(path, RecordingMetadata(task="t"), [spec]) as writer:
        for row in block:
            writer.append("samples", row)
        assert writer.row_counts == {"samples": 400}
    recording = load_recording(path)
    samples = recording.samples
    assert samples is not None and recording.inputs is None and recording.states is None
    assert samples.field("left/tip_pos").shape == (400, 3)
    assert samples.field("right/grip").shape == (400,)
    np.testing.assert_array_equal(samples.field("left/tip_quat"), block[:, 4:8])
    np.testing.assert_array_equal(samples.t, np.arange(400) / 500.0)
    assert recording.duration_s == pytest.approx(399 / 500.0, abs=1e-12)
    with pytest.raises(UnknownFieldError, match="no channel 'input'; channels: samples"):
        recording.channel("input")


def test_metadata_and_labels_set_during_the_run_are_saved(tmp_path: Path) -> None:
    path = tmp_path / "labels.mcap"
    metadata = RecordingMetadata(
        task="knot",
        settings={"teleop_scale": 0.5},
        extra={"from_the_future": [1, "a"]},
    )
    spec = sample_channel()
    with RecordingWriter(path, metadata, [spec]) as writer:
        writer.append_rows("samples", random_rows(spec, 300, seed=5))
        writer.set_labels({"phases": [{"name": "reach", "t0": 0.0, "t1": 0.3}]})
        writer.update_metadata(operator="scripted:v2", model_sha256="ab" * 32)
    loaded = load_recording(path).metadata
    assert loaded.labels == {"phases": [{"name": "reach", "t0": 0.0, "t1": 0.3}]}
    assert (loaded.operator, loaded.model_sha256) == ("scripted:v2", "ab" * 32)
    assert loaded.settings == {"teleop_scale": 0.5}
    assert loaded.extra == {"from_the_future": [1, "a"]}
    assert loaded.present_fields == {"samples": spec.field_names}
    assert loaded == metadata.replace(
        labels=loaded.labels,
        operator="scripted:v2",
        model_sha256="ab" * 32,
        present_fields=loaded.present_fields,
    )


@pytest.mark.parametrize(
    ("row_change", "message"),
    [
        (lambda row: row[:-1], r"channel 'samples': got shape \(26,\), expected \(27,\)"),
        (lambda row: np.r_[np.nan, row[1:]], "channel 'samples' field 't': row 0 has t=nan"),
        (lambda row: np.r_[np.inf, row[1:]], "channel 'samples' field 't': row 0 has t=inf"),
        (lambda row: np.r_[0.001, row[1:]], "t=0.001 s, before the previous row's t=0.1 s"),
        (lambda row: np.stack([row, row]), r"got shape \(2, 27\)"),
    ],
)
def test_bad_rows_are_refused_and_later_rows_still_work(
    tmp_path: Path, row_change: object, message: str
) -> None:
    spec = sample_channel()
    path = tmp_path / "bad_rows.mcap"
    good = random_rows(spec, 100, seed=6)
    with RecordingWriter(path, RecordingMetadata(task="t"), [spec]) as writer:
        writer.append_rows("samples", good[:51])  # t up to 0.1 s
        with pytest.raises(RecordingWriteError, match=message):
            writer.append("samples", row_change(good[60]))  # type: ignore[operator]
        writer.append_rows("samples", good[51:])
    assert load_recording(path).channel("samples").rows.tobytes() == good.tobytes()


def test_a_block_with_one_bad_time_is_dropped_whole(tmp_path: Path) -> None:
    spec = sample_channel()
    block = random_rows(spec, 50, seed=7)
    broken = block.copy()
    broken[30, 0] = broken[10, 0]
    path = tmp_path / "block.mcap"
    with RecordingWriter(path, RecordingMetadata(task="t"), [spec]) as writer:
        with pytest.raises(RecordingWriteError, match="row 30 has t=0.02 s, before"):
            writer.append_rows("samples", broken)
        with pytest.raises(RecordingWriteError, match="unknown channel 'input'; channels: samples"):
            writer.append("input", block[0])
        writer.append_rows("samples", block)
    assert load_recording(path).channel("samples").rows.tobytes() == block.tobytes()


def test_writer_refuses_existing_files_and_bad_metadata(tmp_path: Path) -> None:
    path = tmp_path / "exists.mcap"
    path.write_bytes(b"precious")
    spec = sample_channel()
    with pytest.raises(RecordingWriteError, match="exists.mcap: cannot create"):
        RecordingWriter(path, RecordingMetadata(task="t"), [spec])
    assert path.read_bytes() == b"precious"
    with RecordingWriter(path, RecordingMetadata(task="t"), [spec], overwrite=True) as writer:
        with pytest.raises(RecordingWriteError, match="not JSON-able"):
            writer.set_labels({"bad": object()})
        with pytest.raises(RecordingWriteError, match="unknown fields \\['left/nope'\\]"):
            writer.update_metadata(present_fields={"samples": ["t", "left/nope"]})
        with pytest.raises(RecordingWriteError, match="format_version cannot be changed"):
            writer.update_metadata(format_version=2)
    with pytest.raises(RecordingWriteError, match="recording is closed"):
        writer.append("samples", np.zeros(spec.width))


def test_rows_reach_the_file_after_the_flush_interval(tmp_path: Path) -> None:
    spec = sample_channel()
    block = random_rows(spec, 200, seed=8)
    path = tmp_path / "open.mcap"
    wall = [0.0]
    writer = RecordingWriter(
        path, RecordingMetadata(task="t"), [spec], flush_interval_s=0.25, clock=lambda: wall[0]
    )
    writer.append_rows("samples", block[:100])  # spans 0.198 s: buffered
    assert load_recording(path, recover=True).channels == {}  # channels come with the 1st batch
    writer.append_rows("samples", block[100:126])  # spans 0.25 s: written
    assert len(load_recording(path, recover=True).channel("samples")) == 126
    writer.append("samples", block[126])
    wall[0] = 0.6  # wall clock passes the 0.5 s limit with one buffered row
    writer.append("samples", block[127])
    assert len(load_recording(path, recover=True).channel("samples")) == 128
    writer.close()


def test_plain_mcap_reader_gets_the_same_rows(tmp_path: Path) -> None:
    samples = specs()[0]
    block = random_rows(samples, 700, seed=9)
    path = tmp_path / "plain.mcap"
    _write(path, {"samples": block})
    # The docs/recording-format.md example, without this package.
    with open(path, "rb") as f:
        reader = make_reader(f)
        records = [m for m in reader.iter_metadata() if m.name == "workcell"]
        metadata = json.loads(records[-1].metadata["json"])
        parts: dict[str, list[np.ndarray]] = {}
        widths: dict[str, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert schema is not None
            widths[channel.topic] = json.loads(schema.data)["width"]
            parts.setdefault(channel.topic, []).append(np.frombuffer(message.data, dtype="<f8"))
    rows = np.concatenate(parts["samples"]).reshape(-1, widths["samples"])
    assert metadata["task"] == "suture_throw" and metadata["format_version"] == 1
    assert rows.tobytes() == block.tobytes()


def test_a_minute_of_recording_loads_in_well_under_a_second(tmp_path: Path) -> None:
    samples, inputs, states = specs()
    blocks = {
        "samples": random_rows(samples, 60 * 500, seed=10),
        "input": random_rows(inputs, 60 * 1000, seed=11),
        "state": random_rows(states, 60 * 10, seed=12),
    }
    path = tmp_path / "minute.mcap"
    metadata = RecordingMetadata(task="long")
    with RecordingWriter(path, metadata, specs()) as writer:
        for second in range(60):  # 0.25 s batches, as in a live run
            for name, block in blocks.items():
                n = len(block) // 240
                for quarter in range(4):
                    start = (4 * second + quarter) * n
                    writer.append_rows(name, block[start : start + n])
    began = time.perf_counter()
    recording = load_recording(path)
    elapsed = time.perf_counter() - began
    assert recording.duration_s == pytest.approx(59.999, abs=1e-9)
    assert elapsed < 0.5, f"loading 60 s took {elapsed:.3f} s"
