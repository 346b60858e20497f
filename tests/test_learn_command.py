"""`workcell learn` and `workcell library` on the sample recordings."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from workcell.cli import main

SAMPLES = Path(__file__).resolve().parents[1] / "recordings" / "samples"


def test_learn_two_handovers_then_show(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lib = tmp_path / "lib.json"
    first, second = SAMPLES / "handover_seed0000.mcap", SAMPLES / "handover_seed0001.mcap"
    assert main(["learn", str(first), "--library", str(lib), "--json", "--library-only"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["learned"] == [first.name] and out["skipped"] == [] and out["model"] is None
    assert not (tmp_path / "lib.hmm.npz").exists()
    motions = [c for c in out["changes"] if " hold " not in c["reason"]]
    assert len(motions) == 6 and all(c["kind"] == "create" for c in motions)
    assert (
        main(["learn", str(first), str(second), "--library", str(lib), "--json", "--library-only"])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["skipped"] == [first.name] and out["learned"] == [second.name]
    kinds = [c["kind"] for c in out["changes"] if " hold " not in c["reason"]]
    # the second handover reuses the first one's primitives for 4 of its 6 moving segments
    assert kinds.count("instance") >= 4 and len(kinds) == 6
    assert main(["library", str(lib), "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["demos"] == [first.name, second.name]
    assert len(shown["primitives"]) == out["primitives"]
    assert all(set(p["skills"]) == {"handover"} for p in shown["primitives"])
    kinds = {p["kind"] for p in shown["primitives"]}
    assert {"segment", "hold"} <= kinds <= {"segment", "hold", "loaded hold"}
    assert main(["library", str(lib)]) == 0
    listing = capsys.readouterr().out
    assert "primitives from 2 demos" in listing and " hold " in listing and " segment " in listing


def test_learn_a_directory_prints_the_changes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lib = tmp_path / "lib.json"
    assert main(["learn", str(SAMPLES), "--library", str(lib)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1].startswith("learned 5 demos:") and str(lib) in lines[-1]
    assert any(": instance [" in line for line in lines)
    assert any(": create [" in line for line in lines)


def test_learn_keeps_the_hmm_in_step_with_the_library(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lib = tmp_path / "lib.json"
    hand, knot = SAMPLES / "handover_seed0001.mcap", SAMPLES / "knot1_seed0012.mcap"
    assert main(["learn", str(hand), "--library", str(lib), "--library-only"]) == 0
    capsys.readouterr()
    # the model lacks the handover: learning the knot says so, and passing the handover again
    # adds it to the model only (the library has it)
    assert main(["learn", str(knot), "--library", str(lib), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["learned"] == [knot.name] and out["model"]["skills"] == ["knot1"]
    assert out["model"]["missing"] == [hand.name]
    assert {c["kind"] for c in out["model"]["changes"]} >= {"fit", "new_skill"}
    assert main(["learn", str(hand), str(knot), "--library", str(lib), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["learned"] == [hand.name] and out["skipped"] == [knot.name]
    assert out["changes"] == [] and out["model"]["missing"] == []
    assert out["model"]["skills"] == ["handover", "knot1"]
    # `recognize` uses the model `learn` wrote
    assert main(["recognize", str(knot), "--library", str(lib), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["skills"][0]["name"] == "knot1"


def test_errors_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lib = tmp_path / "lib.json"
    assert main(["learn", str(tmp_path / "missing.mcap"), "--library", str(lib)]) == 2
    assert "no such file" in capsys.readouterr().err
    lib.write_text(json.dumps({"format": "skill-workcell-primitive-library", "version": 99}))
    assert main(["learn", str(SAMPLES / "handover_seed0000.mcap"), "--library", str(lib)]) == 2
    assert "newer" in capsys.readouterr().err
    assert main(["library", str(tmp_path / "none.json")]) == 2
