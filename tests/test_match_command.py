"""`workcell match A B` on CSV trajectories with a planted primitive and on the sample demos."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from synthetic_curves import chain, smooth_curve

from workcell.cli import main

RATE_HZ = 100.0  # CSV sample rate: the one-tremor-period smoothing spans 10 samples (2 mm)
SAMPLES = Path(__file__).resolve().parents[1] / "recordings" / "samples"


@pytest.fixture(scope="module")
def planted_csvs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    rng = np.random.default_rng(11)
    primitive = smooth_curve(rng, 1000, sigma=20.0)
    rot = Rotation.from_euler("zyx", [0.7, -0.4, 1.9]).as_matrix()
    a = chain([smooth_curve(rng, 2000, sigma=20.0), primitive, smooth_curve(rng, 1500, sigma=20.0)])
    b = chain(
        [
            smooth_curve(rng, 1500, sigma=20.0),
            primitive @ rot.T,
            smooth_curve(rng, 2500, sigma=20.0),
        ]
    )
    folder = tmp_path_factory.mktemp("match")
    paths = {}
    for name, pos, t0 in (("a", a, 100.0), ("b", b, 7.0)):
        t = t0 + np.arange(len(pos)) / RATE_HZ
        paths[name] = folder / f"{name}.csv"
        np.savetxt(paths[name], np.column_stack([t, pos]), delimiter=",", header="t,x,y,z")
    # B's primitive = rot @ A's primitive + translation
    translation = b[1500] - rot @ a[2000]
    return {"a": paths["a"], "b": paths["b"], "rotation": rot, "translation": translation}


def test_json_contract_on_a_planted_primitive(
    planted_csvs: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["match", str(planted_csvs["a"]), str(planted_csvs["b"]), "--json", "-k", "2"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"matches"}
    assert 1 <= len(out["matches"]) <= 2
    best = out["matches"][0]
    assert set(best) == {"a", "b", "score", "rotation", "translation", "scale", "rmsd_m"}
    # times of each input's own clock: the primitive is 120-130 s in A, 22-32 s in B
    assert 119.9 <= best["a"][0] < best["a"][1] <= 130.1
    assert 21.9 <= best["b"][0] < best["b"][1] <= 32.1
    assert best["a"][1] - best["a"][0] >= 5.0
    np.testing.assert_allclose(best["rotation"], planted_csvs["rotation"], atol=0.02)
    np.testing.assert_allclose(best["translation"], planted_csvs["translation"], atol=3e-3)
    assert best["scale"] == 1.0
    assert best["rmsd_m"] < 1e-3
    scores = [m["score"] for m in out["matches"]]
    assert scores == sorted(scores, reverse=True)


def test_text_output_and_gapped_variant(
    planted_csvs: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        main(["match", str(planted_csvs["a"]), str(planted_csvs["b"]), "--gapped", "-k", "1"]) == 0
    )
    line = capsys.readouterr().out.strip()
    assert line.startswith("1. A 1") and "RMSD" in line


def test_sample_demos_share_primitives(capsys: pytest.CaptureFixture[str]) -> None:
    a, b = SAMPLES / "handover_seed0000.mcap", SAMPLES / "handover_seed0001.mcap"
    assert main(["match", str(a), str(b), "--json"]) == 0
    matches = json.loads(capsys.readouterr().out)["matches"]
    assert matches, "the two handover demos share primitives"
    for m in matches:
        assert 0.0 <= m["a"][0] < m["a"][1] <= 10.1 and 0.0 <= m["b"][0] < m["b"][1] <= 7.2
        assert np.linalg.det(m["rotation"]) == pytest.approx(1.0, abs=1e-9)


def test_bad_input_is_one_error_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y\n0,1,2\n1,2,3\n")
    assert main(["match", str(bad), str(tmp_path / "missing.csv")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
