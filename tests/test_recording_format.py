"""Channel specs, metadata JSON and version handling of the recording format."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.writer import Writer

from workcell.recording import (
    FORMAT_VERSION,
    ChannelSpec,
    ChannelSpecError,
    FieldSpec,
    RecordingFormatError,
    RecordingMetadata,
    UnknownFieldError,
    UnsupportedVersionError,
    hash_model,
    input_channel,
    load_recording,
    sample_channel,
    state_channel,
)
from workcell.recording.format import MESSAGE_ENCODING, SCHEMA_ENCODING, schema_json


def test_standard_channels_have_the_documented_layout() -> None:
    samples, inputs, states = sample_channel(), input_channel(), state_channel(40, 6)
    assert (samples.name, samples.rate_hz, samples.width) == ("samples", 500.0, 1 + 2 * 13)
    assert (inputs.name, inputs.rate_hz, inputs.width) == ("input", 1000.0, 1 + 2 * 9)
    assert (states.name, states.rate_hz, states.width) == ("state", 10.0, 1 + 40 + 6)
    assert samples.field_names[:7] == (
        "t",
        "left/tip_pos",
        "left/tip_quat",
        "left/force",
        "left/grip",
        "left/tissue_distance",
        "left/limited",
    )
    assert samples.slice("left/tip_pos") == slice(1, 4)
    assert samples.slice("right/tip_quat") == slice(17, 21)
    assert inputs.slice("right/clutch") == slice(18, 19)
    assert states.slice("controller") == slice(41, 47)
    assert samples.field("left/tip_quat").unit == "wxyz"


def test_unknown_field_lists_the_fields() -> None:
    with pytest.raises(UnknownFieldError, match="'samples' has no field 'left/pos'.*left/tip_pos"):
        sample_channel().slice("left/pos")


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ((FieldSpec("x", 1, "m"),), "first field must be 't'"),
        ((FieldSpec("t", 2, "s"),), "first field must be 't'"),
        ((FieldSpec("t", 1, "s"), FieldSpec("a", 1, "m"), FieldSpec("a", 2, "m")), "'a' repeated"),
        ((FieldSpec("t", 1, "s"), FieldSpec("a", -1, "m")), "'a' width -1"),
    ],
)
def test_malformed_channel_specs_are_refused(fields: tuple[FieldSpec, ...], message: str) -> None:
    with pytest.raises(ChannelSpecError, match=message):
        ChannelSpec("custom", 100.0, fields)


def test_nonpositive_rate_is_refused() -> None:
    with pytest.raises(ChannelSpecError, match="rate_hz 0.0"):
        sample_channel(rate_hz=0.0)


def test_channel_spec_json_round_trips() -> None:
    spec = state_channel(31, 4, rate_hz=25.0)
    assert ChannelSpec.from_json(json.loads(json.dumps(spec.to_json()))) == spec
    schema = json.loads(schema_json(spec))
    assert (schema["dtype"], schema["layout"], schema["width"]) == ("<f8", "row-major", 36)


def test_metadata_json_round_trip_keeps_labels_settings_and_unknown_keys() -> None:
    metadata = RecordingMetadata(
        task="suture_throw",
        operator="alice",
        seed=12,
        model_sha256=hash_model("<mujoco/>"),
        labels={"phases": [{"name": "reach", "t0": 0.0, "t1": 1.25}], "success": True},
        settings={"teleop_scale": 0.4, "clutch": "button"},
        present_fields={"samples": ["t", "left/tip_pos"]},
    )
    data = json.loads(metadata.to_json())
    data["future_key"] = {"nested": [1, 2, 3]}
    loaded = RecordingMetadata.from_json_dict(data)
    assert loaded.extra == {"future_key": {"nested": [1, 2, 3]}}
    assert loaded.replace(extra={}) == metadata
    assert json.loads(loaded.to_json())["future_key"] == {"nested": [1, 2, 3]}
    assert loaded.rates == {
        "pose_hz": 1000.0,
        "force_hz": 750.0,
        "record_hz": 500.0,
        "state_hz": 10.0,
    }
    assert loaded.format_version == FORMAT_VERSION == 1


def test_metadata_with_a_wrong_type_names_the_key() -> None:
    data = json.loads(RecordingMetadata(task="x").to_json())
    data["seed"] = "seven"
    with pytest.raises(RecordingFormatError, match="in.json: metadata key 'seed'.*'seven'"):
        RecordingMetadata.from_json_dict(data, origin="in.json")


def test_hash_model_is_sha256_of_the_text() -> None:
    expected = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    assert hash_model("abc") == expected


def _write_foreign_file(path: Path, metadata: dict[str, object] | None) -> None:
    """Writes an MCAP file with the plain mcap writer, as another tool would."""
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start("workcell", "test")
        spec = sample_channel()
        schema_id = writer.register_schema(spec.name, SCHEMA_ENCODING, schema_json(spec))
        channel_id = writer.register_channel(spec.name, MESSAGE_ENCODING, schema_id)
        writer.add_message(channel_id, 0, bytes(8 * spec.width), 0)
        if metadata is not None:
            writer.add_metadata("workcell", {"json": json.dumps(metadata)})
        writer.finish()


def test_newer_format_version_is_refused_naming_both_versions(tmp_path: Path) -> None:
    path = tmp_path / "future.mcap"
    _write_foreign_file(path, {"format_version": FORMAT_VERSION + 1, "task": "x"})
    with pytest.raises(UnsupportedVersionError) as info:
        load_recording(path)
    assert str(path) in str(info.value)
    assert f"format_version {FORMAT_VERSION + 1}" in str(info.value)
    assert f"supported format_version {FORMAT_VERSION}" in str(info.value)


def test_file_written_by_another_mcap_writer_loads(tmp_path: Path) -> None:
    path = tmp_path / "foreign.mcap"
    _write_foreign_file(path, {"format_version": 1, "task": "x", "brand_new": 3})
    recording = load_recording(path)
    assert recording.samples is not None and recording.samples.rows.shape == (1, 27)
    assert recording.metadata.extra == {"brand_new": 3}
    assert recording.metadata.task == "x"


def test_mcap_without_workcell_metadata_is_not_a_recording(tmp_path: Path) -> None:
    path = tmp_path / "other.mcap"
    _write_foreign_file(path, None)
    with pytest.raises(RecordingFormatError, match="no 'workcell' metadata record"):
        load_recording(path)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", "file is empty"),
        (b"t,x,y,z\n0,1,2,3\n", "not an MCAP file"),
        (bytes(range(256)) * 40, "not an MCAP file"),
        (b"\x89MCAP0\r\n" + bytes(range(256)) * 4, "not a workcell recording"),
    ],
)
def test_garbage_files_give_a_format_error_naming_the_file(
    tmp_path: Path, content: bytes, message: str
) -> None:
    path = tmp_path / "bad.mcap"
    path.write_bytes(content)
    with pytest.raises(RecordingFormatError, match=message) as info:
        load_recording(path)
    assert str(path) in str(info.value)


def test_mcap_magic_constant_matches_the_mcap_package() -> None:
    from mcap.writer import MCAP0_MAGIC

    from workcell.recording.scan import MAGIC

    assert MAGIC == MCAP0_MAGIC
