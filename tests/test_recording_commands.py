"""The info, export and import commands, in process and as `python -m`."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from workcell.recording import (
    RecordingMetadata,
    RecordingWriter,
    input_channel,
    load_recording,
    sample_channel,
)
from workcell.recording.commands import add_recording_commands, main

ROOT = Path(__file__).resolve().parents[1]


def _square_path_recording(path: Path) -> None:
    """Left tip goes round a 0.1 m square (0.4 m of path) pushing 3-4-0 N at most; right idles."""
    spec = sample_channel()
    corners = np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0, 0.1, 0], [0, 0, 0]])
    rows = np.full((5, spec.width), np.nan)
    rows[:, 0] = np.arange(5) * 0.5
    rows[:, spec.slice("left/tip_pos")] = corners
    rows[:, spec.slice("left/force")] = [[0, 0, 0], [1, 0, 0], [3, 4, 0], [0, 0, 2], [0, 0, 0]]
    metadata = RecordingMetadata(
        task="square",
        operator="dana",
        seed=11,
        model_sha256="cd" * 32,
        labels={"phases": [{"name": "a"}, {"name": "b"}], "success": True},
        settings={"mujoco_version": "4.0.1", "arithmetic_version": 1},
    )
    with RecordingWriter(path, metadata, [spec, input_channel()]) as writer:
        writer.append_rows("samples", rows)


def test_info_json_reports_the_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "square.mcap"
    _square_path_recording(path)
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (info["task"], info["operator"], info["seed"]) == ("square", "dana", 11)
    assert info["model_sha256"] == "cd" * 32 and info["file_bytes"] == path.stat().st_size
    assert info["duration_s"] == 2.0 and info["recovered"] is False
    assert info["mujoco_version"] == "4.0.1" and info["arithmetic_version"] == 1
    assert [(c["name"], c["rows"], c["rate_hz"]) for c in info["channels"]] == [
        ("samples", 5, 500.0),
        ("input", 0, 1000.0),
    ]
    assert info["label_count"] == 3 and info["label_keys"] == ["phases", "success"]
    left, right = info["arms"]
    assert left["path_length_m"] == pytest.approx(0.4, abs=1e-12)
    assert left["max_force_n"] == pytest.approx(5.0, abs=1e-12)
    assert right == {"arm": "right", "path_length_m": None, "max_force_n": None}


def test_info_text_names_the_figures(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "square.mcap"
    _square_path_recording(path)
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "task:       square" in out and "duration:   2.000 s" in out
    assert "engine:     MuJoCo 4.0.1, arithmetic 1" in out
    assert "left:       path 0.4000 m, max |force| 5.0000 N" in out
    assert "right:      path n/a, max |force| n/a" in out
    assert "labels:     3 (phases, success)" in out


def test_bad_and_truncated_files_exit_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "square.mcap"
    _square_path_recording(path)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[:-40])  # footer gone, data intact
    assert main(["info", str(cut)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {cut}: recording is incomplete") and err.count("\n") == 1
    assert "--recover" in err
    assert main(["info", str(cut), "--recover", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["recovered"] is True
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"hello")
    assert main(["info", str(garbage)]) == 2
    assert (
        capsys.readouterr().err
        == f"error: {garbage}: not an MCAP file (no MCAP magic at the start)\n"
    )


def test_export_and_import_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "square.mcap"
    _square_path_recording(path)
    csv_path = tmp_path / "square.csv"
    assert main(["export", str(path), "--csv", str(csv_path)]) == 0
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,z,w\n0,1,2,3,4\n")
    out_dir = tmp_path / "imported"
    code = main(["import", str(csv_path), str(bad), "--out", str(out_dir), "--task", "sq"])
    assert code == 2
    captured = capsys.readouterr()
    assert captured.out.splitlines() == [str(csv_path), str(out_dir / "square.mcap")]
    assert "unknown column 'w'" in captured.err
    imported = load_recording(out_dir / "square.mcap")
    original = load_recording(path)
    assert imported.metadata.task == "sq"
    np.testing.assert_array_equal(
        imported.channel("samples").field("left/tip_pos"),
        original.channel("samples").field("left/tip_pos"),
    )
    assert main(["import", str(csv_path), "--out", str(out_dir)]) == 2  # exists: refused
    assert "cannot create recording" in capsys.readouterr().err
    assert main(["import", str(csv_path), "--out", str(out_dir), "--force"]) == 0


def test_commands_register_on_the_main_cli_parser() -> None:
    parser = argparse.ArgumentParser(prog="workcell")
    add_recording_commands(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["import", "a.csv", "b.csv", "--out", "d", "--arm", "right"])
    assert args.csv == ["a.csv", "b.csv"] and args.arm == "right" and callable(args.func)
    assert parser.parse_args(["info", "f.mcap", "--json"]).func.__name__ == "run_info"


def test_module_runs_as_a_command(tmp_path: Path) -> None:
    path = tmp_path / "square.mcap"
    _square_path_recording(path)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    command = [sys.executable, "-m", "workcell.recording.commands", "info", "--json", str(path)]
    done = subprocess.run(command, capture_output=True, text=True, env=env, check=False)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["task"] == "square"
    path.write_bytes(path.read_bytes()[:100])
    done = subprocess.run(command, capture_output=True, text=True, env=env, check=False)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.startswith("error: ")
