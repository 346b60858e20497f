"""CSV export and import of the samples channel: exact round trips and named errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from recording_helpers.rows import random_rows

from workcell.recording import (
    CSV_HEADER,
    CsvFormatError,
    RecordingMetadata,
    RecordingWriter,
    export_csv,
    import_csv,
    import_csv_to_recording,
    load_recording,
    sample_channel,
)

EXPORTED_FIELDS = ("tip_pos", "tip_quat", "force", "grip")


def _recording(path: Path, seed: int = 0) -> np.ndarray:
    spec = sample_channel()
    block = random_rows(spec, 250, seed=seed)
    block[:5, spec.slice("left/tip_quat")] = np.nan  # orientation missing for a while
    with RecordingWriter(path, RecordingMetadata(task="t"), [spec]) as writer:
        writer.append_rows("samples", block)
    return block


def test_export_then_import_round_trips_the_exported_fields_exactly(tmp_path: Path) -> None:
    block = _recording(tmp_path / "demo.mcap", seed=1)
    csv_path = export_csv(load_recording(tmp_path / "demo.mcap"), tmp_path / "demo.csv")
    lines = csv_path.read_text().splitlines()
    assert lines[0] == (
        "t,left_x,left_y,left_z,left_qw,left_qx,left_qy,left_qz,left_fx,left_fy,left_fz,"
        "left_grip,right_x,right_y,right_z,right_qw,right_qx,right_qy,right_qz,right_fx,"
        "right_fy,right_fz,right_grip"
    )
    assert ",".join(CSV_HEADER) == lines[0]
    assert lines[1].split(",")[4:8] == ["", "", "", ""]  # NaN is an empty cell
    metadata, spec, rows = import_csv(csv_path, task="knot", operator="carol")
    assert rows.shape == (250, spec.width)
    np.testing.assert_array_equal(rows[:, 0], block[:, 0])
    for arm in ("left", "right"):
        for field in EXPORTED_FIELDS:
            columns = spec.slice(f"{arm}/{field}")
            # Bit-exact including NaN positions: repr round-trips every float64.
            assert rows[:, columns].tobytes() == block[:, columns].tobytes(), (arm, field)
        assert np.isnan(rows[:, spec.slice(f"{arm}/tissue_distance")]).all()
    assert metadata.present_fields["samples"] == (
        "t",
        *(f"{arm}/{field}" for arm in ("left", "right") for field in EXPORTED_FIELDS),
    )
    assert (metadata.task, metadata.operator, metadata.source) == ("knot", "carol", "csv:demo.csv")
    assert spec.rate_hz == metadata.rates["record_hz"] == 500.0


def test_single_arm_csv_maps_to_the_chosen_arm(tmp_path: Path) -> None:
    csv_path = tmp_path / "single.csv"
    csv_path.write_text("t,x,y,z,grip\n0,0.1,0.2,0.3,1\n0.01,0.11,0.21,0.31,nan\n0.02,1e-3,2,3,\n")
    _, spec, rows = import_csv(csv_path, task="t", arm="right")
    np.testing.assert_array_equal(
        rows[:, spec.slice("right/tip_pos")], [[0.1, 0.2, 0.3], [0.11, 0.21, 0.31], [1e-3, 2, 3]]
    )
    np.testing.assert_array_equal(rows[:, spec.slice("right/grip")][:, 0], [1.0, np.nan, np.nan])
    assert np.isnan(rows[:, spec.slice("left/tip_pos")]).all()
    assert np.isnan(rows[:, spec.slice("right/tip_quat")]).all()
    assert spec.rate_hz == pytest.approx(100.0, rel=1e-9)


def test_columns_in_any_order_and_rate_from_the_median_dt(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    t = np.cumsum(np.r_[0.0, rng.choice([0.002, 0.002, 0.002, 0.0021], 99)])
    pos = rng.standard_normal((100, 3))
    lines = ["right_z,t,right_y,right_x"] + [
        ",".join(repr(float(v)) for v in (p[2], ti, p[1], p[0]))
        for ti, p in zip(t, pos, strict=True)
    ]
    csv_path = tmp_path / "shuffled.csv"
    csv_path.write_text("\n".join(lines) + "\n\n")  # a trailing blank line is ignored
    metadata, spec, rows = import_csv(csv_path, task="t")
    assert rows[:, spec.slice("right/tip_pos")].tobytes() == pos.tobytes()
    assert rows[:, 0].tobytes() == t.tobytes()
    assert metadata.present_fields["samples"] == ("t", "right/tip_pos")
    assert spec.rate_hz == pytest.approx(500.0, rel=1e-6)


def test_import_to_recording_writes_the_stem_and_leaves_absent_fields_out(tmp_path: Path) -> None:
    csv_path = tmp_path / "trial_03.csv"
    csv_path.write_text("t,x,y,z\n0,1,2,3\n0.5,4,5,6\n")
    out = import_csv_to_recording(csv_path, tmp_path / "out", task="suture")
    assert out == tmp_path / "out" / "trial_03.mcap"
    recording = load_recording(out)
    assert list(recording.channels) == ["samples"]
    assert recording.metadata.present_fields == {"samples": ("t", "left/tip_pos")}
    assert recording.metadata.source == "csv:trial_03.csv"
    samples = recording.channel("samples")
    np.testing.assert_array_equal(samples.field("left/tip_pos"), [[1, 2, 3], [4, 5, 6]])
    assert np.isnan(samples.field("left/tip_quat")).all()
    assert samples.spec.rate_hz == 2.0


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        (
            "t,x,y,z,speed\n0,1,2,3,4\n",
            r"unknown column 'speed' \(column 5\); accepted columns: .*"
            r"left_x.*single-arm: t, x, y, z",
        ),
        ("t,x,y,z\n0,1,2,3\n0.1,1,abc,3\n", r"line 3, column 'y': 'abc' is not a number"),
        (
            "t,x,y,z\n0,1,2,3\n0.1,1,2,3\n0.1,1,2,3\n",
            r"line 4: t=0.1 s is not greater than "
            r"t=0.1 s on line 3",
        ),
        ("t,x,y,z\n0.2,1,2,3\n0.1,1,2,3\n", r"line 3: t=0.1 s is not greater"),
        ("x,y,z\n1,2,3\n", r"missing required column 't'"),
        ("t,x,y\n0,1,2\n", r"tip_pos given partially: has x, y but not z"),
        (
            "t,left_x,left_y,left_z,left_qw\n0,1,2,3,1\n",
            r"tip_quat given partially: has left_qw "
            r"but not left_qx, left_qy, left_qz",
        ),
        ("t,left_grip\n0,1\n", r"missing required position columns left_x, left_y, left_z or"),
        ("t,grip\n0,1\n", r"missing required position columns x, y, z"),
        ("t,x,y,z,left_grip\n0,1,2,3,1\n", r"mixes single-arm columns \(x, y, z\) with two-arm"),
        ("t,x,y,z\n0,1,2\n", r"line 2 has 3 cells, the header has 4"),
        ("t,x,y,z\n,1,2,3\n", r"line 2, column 't': nan is not a finite time"),
        ("t,x,x,z\n0,1,2,3\n", r"column 'x' appears twice"),
        ("t,x,y,z\n0,1,2,3\n", r"1 data rows; at least 2"),
        ("", r"empty file"),
    ],
)
def test_bad_csv_errors_name_the_file_and_the_problem(
    tmp_path: Path, text: str, pattern: str
) -> None:
    csv_path = tmp_path / "bad.csv"
    csv_path.write_text(text)
    with pytest.raises(CsvFormatError, match=pattern) as info:
        import_csv(csv_path, task="t")
    assert str(info.value).startswith(f"{csv_path}: ")


def test_unknown_arm_is_refused(tmp_path: Path) -> None:
    csv_path = tmp_path / "a.csv"
    csv_path.write_text("t,x,y,z\n0,1,2,3\n1,1,2,3\n")
    with pytest.raises(CsvFormatError, match="arm 'middle' must be one of left, right"):
        import_csv(csv_path, task="t", arm="middle")
