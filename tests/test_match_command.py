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


def _write_csv(path: Path, t: np.ndarray, pos: np.ndarray, force: np.ndarray) -> Path:
    np.savetxt(
        path, np.column_stack([t, pos, force]), delimiter=",", header="t,x,y,z,fx,fy,fz",
        comments="",
    )  # fmt: skip
    return path


def test_force_channel_picks_the_copy_with_the_same_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """B holds the primitive twice, the same path both times; only the second copy is done with
    A's force profile. Positions alone cannot tell the copies apart; with the force channel
    the best match is the second copy."""
    rng = np.random.default_rng(5)
    primitive = smooth_curve(rng, 1000, sigma=20.0)
    profile = 0.5 + 0.3 * np.sin(np.linspace(0.0, 3 * np.pi, 1000))  # N
    parts_a = [smooth_curve(rng, 1200, sigma=20.0), primitive, smooth_curve(rng, 1200, sigma=20.0)]
    parts_b = [
        smooth_curve(rng, 1000, sigma=20.0), primitive, smooth_curve(rng, 1000, sigma=20.0),
        primitive, smooth_curve(rng, 1000, sigma=20.0),
    ]  # fmt: skip
    force_a = np.concatenate([np.full(1200, 0.2), profile, np.full(1200, 0.2)])
    force_b = np.concatenate(
        [np.full(1000, 0.2), np.full(1000, 1.5), np.full(1000, 0.2), profile, np.full(1000, 0.2)]
    )
    paths = []
    for name, parts, f in (("a", parts_a, force_a), ("b", parts_b, force_b)):
        pos = chain(parts)
        t = np.arange(len(pos)) / RATE_HZ
        mag = np.column_stack([f[: len(pos)], np.zeros((len(pos), 2))])
        paths.append(_write_csv(tmp_path / f"{name}.csv", t, pos, mag))
    # the second copy spans B's samples 3000-4000: 30-40 s
    assert main(["match", *map(str, paths), "--json", "-k", "1", "--force-weight", "1"]) == 0
    best = json.loads(capsys.readouterr().out)["matches"][0]
    assert 29.9 <= best["b"][0] < best["b"][1] <= 40.1
    assert best["b"][1] - best["b"][0] >= 5.0
    assert 11.9 <= best["a"][0] < best["a"][1] <= 22.1
    # positions alone: the best match scores about as high (either copy will do)
    assert main(["match", *map(str, paths), "--json", "-k", "2"]) == 0
    plain = json.loads(capsys.readouterr().out)["matches"]
    assert plain[0]["score"] > 0.9 * best["score"]


def test_channels_need_their_columns(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t = np.arange(200) / RATE_HZ
    pos = np.column_stack([0.01 * np.cos(t), 0.01 * np.sin(t), 0.001 * t])
    path = tmp_path / "plain.csv"
    np.savetxt(path, np.column_stack([t, pos]), delimiter=",", header="t,x,y,z", comments="")
    assert main(["match", str(path), str(path), "--orientation-weight", "1"]) == 2
    err = capsys.readouterr().err
    assert "plain.csv" in err and "qw, qx, qy, qz" in err
    assert main(["match", str(path), str(path), "--force-weight", "-1"]) == 2
    assert "--force-weight -1" in capsys.readouterr().err
