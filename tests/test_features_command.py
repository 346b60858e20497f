"""`workcell features` on a real recording from a short headless session."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from workcell.cli import main
from workcell.headless import run_headless_session
from workcell.recording import ChannelSpec, FieldSpec, RecordingMetadata, RecordingWriter


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return Path(
        run_headless_session(tmp_path_factory.mktemp("features"), seed=0, duration_s=2.0).path
    )


def test_json_output_is_the_documented_object(
    recording: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["features", str(recording), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["file"] == str(recording)
    assert abs(out["rate_hz"] - 500.0) < 1e-6
    assert set(out["arms"]) == {"left", "right"}
    left = out["arms"]["left"]
    assert abs(left["duration_s"] - 2.0) < 0.01
    assert left["path_length_m"] > 0.001
    assert 0 <= left["median_curvature_per_m"] <= left["max_curvature_per_m"]
    assert left["chain_code_length"] >= 10
    assert all(0 <= c <= 25 for c in left["freeman_prefix"])
    assert all(0 <= c <= 4 for c in left["bribiesca_prefix"])
    assert left["fourier_magnitudes"][0] == pytest.approx(1.0, abs=1e-6)
    assert left["feature_matrix_shape"] == [(1001 - 128) // 64 + 1, len(left["feature_names"])]


def test_one_arm_and_a_plot(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    png = tmp_path / "features.png"
    assert main(["features", str(recording), "--arm", "right", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("right:") and "left:" not in out
    image = mpimg.imread(png)
    assert image.shape[0] > 200 and image.shape[1] > 800
    assert float(np.var(image[..., :3])) > 1e-3  # not a blank canvas


def test_missing_file_and_file_without_positions_fail_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["features", str(tmp_path / "nope.mcap")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and err.count("\n") == 1
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a recording")
    assert main(["features", str(junk)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and err.count("\n") == 1


def test_recording_without_positions_fails_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = ChannelSpec("samples", 500.0, (FieldSpec("t", 1, "s"), FieldSpec("left/grip", 1, "1")))
    path = tmp_path / "grip_only.mcap"
    with RecordingWriter(path, RecordingMetadata(task="t"), [spec]) as writer:
        for k in range(50):
            writer.append("samples", np.array([k / 500.0, 0.5]))
    assert main(["features", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "tip_pos" in err and err.count("\n") == 1
