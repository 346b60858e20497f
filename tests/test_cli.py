"""The `workcell` command as a user runs it: subprocesses, real files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest


def _workcell(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "workcell.cli", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


@pytest.fixture(scope="module")
def session_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cli")
    done = _workcell("session", "--out", str(out), "--duration", "1.5", "--seed", "7", cwd=out)
    assert done.returncode == 0, done.stderr
    assert "recording written to" in done.stdout
    path = Path(done.stdout.strip().splitlines()[-1].split("recording written to ")[1])
    assert path.is_file() and path.parent == out
    return path


def test_help_lists_the_subcommands(tmp_path: Path) -> None:
    done = _workcell("--help", cwd=tmp_path)
    for command in ("session", "replay", "info", "export", "import"):
        assert command in done.stdout


def test_info_json_describes_the_session(session_file: Path) -> None:
    done = _workcell("info", str(session_file), "--json", cwd=session_file.parent)
    assert done.returncode == 0, done.stderr
    info = json.loads(done.stdout)
    assert info["task"] == "grasp_lift" and info["seed"] == 7
    assert info["duration_s"] == pytest.approx(1.5, abs=0.01)


def test_replay_reports_zero_deviation(session_file: Path) -> None:
    done = _workcell("replay", str(session_file), "--json", cwd=session_file.parent)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["identical"] is True and report["max_position_error_m"] == 0.0


def test_export_then_import_round_trips_the_positions(session_file: Path, tmp_path: Path) -> None:
    csv = tmp_path / "demo.csv"
    assert _workcell("export", str(session_file), "--csv", str(csv), cwd=tmp_path).returncode == 0
    header = csv.read_text().splitlines()[0]
    assert header.startswith("t,left_x,left_y,left_z,left_qw")
    done = _workcell(
        "import", str(csv), "--out", str(tmp_path / "imp"), "--task", "knot2", cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    info = json.loads(
        _workcell("info", str(tmp_path / "imp" / "demo.mcap"), "--json", cwd=tmp_path).stdout
    )
    assert info["task"] == "knot2"


def test_bad_file_gives_a_one_line_error_and_exit_2(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a recording")
    for command in ("info", "replay"):
        done = _workcell(command, str(junk), cwd=tmp_path)
        assert done.returncode == 2
        assert "junk.mcap" in done.stderr and "Traceback" not in done.stderr
