"""`workcell recognize --learn` and `workcell recognize FILE --json` on the sample recordings."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from workcell.cli import main

SAMPLES = Path(__file__).resolve().parents[1] / "recordings" / "samples"


def test_learn_then_recognize_prints_the_contract(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lib = tmp_path / "lib.json"
    hand, knot = SAMPLES / "handover_seed0001.mcap", SAMPLES / "knot1_seed0012.mcap"
    assert (
        main(["recognize", "--learn", str(hand), str(knot), "--library", str(lib), "--json"]) == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["learned"] == [hand.name, knot.name] and out["skills"] == ["handover", "knot1"]
    assert {c["kind"] for c in out["changes"]} >= {"fit", "new_skill"}
    assert lib.exists() and (tmp_path / "lib.hmm.npz").exists()
    assert main(["recognize", "--learn", str(hand), "--library", str(lib), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["skipped"] == [hand.name]

    assert main(["recognize", str(knot), "--library", str(lib), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert set(got) == {"primitives", "skills", "unambiguous_at_s"}
    assert all(set(p) == {"name", "start_s", "end_s"} for p in got["primitives"])
    assert [p["start_s"] for p in got["primitives"]] == sorted(
        p["start_s"] for p in got["primitives"]
    )
    assert [s["name"] for s in got["skills"]][0] == "knot1"
    probs = [s["probability"] for s in got["skills"]]
    assert probs == sorted(probs, reverse=True) and abs(sum(probs) - 1.0) < 1e-9
    assert isinstance(got["unambiguous_at_s"], float) and 0.0 <= got["unambiguous_at_s"] < 20.1

    assert main(["recognize", str(knot), "--library", str(lib)]) == 0
    text = capsys.readouterr().out
    assert "skills:" in text and "knot1" in text and "unambiguous" in text


def test_errors_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lib = tmp_path / "lib.json"
    hand = SAMPLES / "handover_seed0001.mcap"
    assert main(["recognize", str(hand), "--library", str(lib)]) == 2
    assert "recognize --learn" in capsys.readouterr().err
    assert main(["recognize", "--learn", str(tmp_path / "none.mcap"), "--library", str(lib)]) == 2
    assert "no such file" in capsys.readouterr().err
