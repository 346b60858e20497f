"""`workcell features FILE`: the low-level learning stage on a recording, as text, JSON or plots.

JSON output (``--json``), one object:
    {"file": str, "rate_hz": float, "arms": {ARM: {...}}} with, per arm,
    duration_s, samples, path_length_m, mean/median/max_curvature_per_m, mean_abs_torsion_per_m,
    straight_fraction, orientation_path_rad (path length of the rotation-vector curve),
    force_max_n, force_path_n (null if the force never changes), lattice_cell_m,
    chain_code_length (Freeman steps), freeman_prefix (first 32 codes 0..25),
    bribiesca_length, bribiesca_prefix (first 32 symbols 0..4), fourier_magnitudes (16 normalized
    harmonic sizes of the position chain code, null if degenerate), feature_names and
    feature_matrix_shape [windows, features].
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from learning.exceptions import LearningError
from learning.pipeline import ArmLowLevel, arm_low_level
from learning.preprocess import resample_uniform
from workcell.recording import ARMS, RecordingError, load_recording

PREFIX = 32  # codes shown in the JSON prefixes


def add_features_command(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register `workcell features`."""
    parser = subparsers.add_parser(
        "features", help="low-level features: smoothing, splines, curvature, chain codes"
    )
    parser.add_argument("file", type=Path, help="a .mcap recording")
    parser.add_argument("--arm", choices=ARMS, default=None, help="one arm (default both)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--plot", type=Path, default=None, metavar="OUT.png", help="write figures")
    parser.set_defaults(func=run_features)


def _arm_inputs(rec: Any, arm: str) -> dict[str, np.ndarray]:
    samples = rec.samples
    if samples is None or len(samples) < 4:
        raise LearningError(f"{rec.path}: no samples channel with >= 4 rows")
    t = samples.t
    data = {
        "pos": samples.field(f"{arm}/tip_pos"),
        "quat": samples.field(f"{arm}/tip_quat"),
        "force": samples.field(f"{arm}/force"),
    }
    dt = np.diff(t)
    rate = 1.0 / float(np.median(dt))
    if np.ptp(dt) > 1e-6 * np.median(dt):  # irregular times (e.g. a CSV import): resample
        grid = resample_uniform(t, data["pos"], rate)[0]
        data = {k: resample_uniform(t, v, rate)[1] for k, v in data.items()}
        t = grid
    return {"t": t, "rate": np.array(rate), **data}


def _summary(arm: ArmLowLevel) -> dict[str, Any]:
    pos = arm.position
    fr = pos.sample_frames
    fourier = pos.fourier
    mags = None
    if fourier is not None:
        mags = [round(float(m), 6) for m in np.sqrt(np.sum(fourier.a**2 + fourier.b**2, axis=1))]
    return {
        "duration_s": float(arm.t[-1] - arm.t[0]),
        "samples": int(arm.t.size),
        "path_length_m": pos.length,
        "mean_curvature_per_m": float(np.mean(fr.curvature)),
        "median_curvature_per_m": float(np.median(fr.curvature)),
        "max_curvature_per_m": float(np.max(fr.curvature)),
        "mean_abs_torsion_per_m": float(np.mean(np.abs(fr.torsion))),
        "straight_fraction": float(np.mean(fr.straight)),
        "orientation_path_rad": arm.orientation.length if arm.orientation else 0.0,
        "force_max_n": float(np.max(np.linalg.norm(arm.forces, axis=1))),
        "force_path_n": arm.force.length if arm.force else None,
        "lattice_cell_m": pos.lattice.cell,
        "chain_code_length": int(pos.freeman.size),
        "freeman_prefix": pos.freeman[:PREFIX].tolist(),
        "bribiesca_length": int(pos.bribiesca.symbols.size),
        "bribiesca_prefix": pos.bribiesca.symbols[:PREFIX].tolist(),
        "fourier_magnitudes": mags,
        "feature_names": list(arm.features.names),
        "feature_matrix_shape": list(arm.features.values.shape),
    }


def run_features(args: argparse.Namespace) -> int:
    """Handler of `workcell features`; returns the exit code (2 with one error line on failure)."""
    path: Path = args.file
    if not path.is_file():
        print(f"error: {path}: no such file", file=sys.stderr)
        return 2
    try:
        rec = load_recording(path)
        arms = [args.arm] if args.arm else list(ARMS)
        raw = {arm: _arm_inputs(rec, arm) for arm in arms}
        results = {
            arm: arm_low_level(d["t"], d["pos"], d["quat"], d["force"]) for arm, d in raw.items()
        }
    except (RecordingError, LearningError) as err:
        print(f"error: {path}: {err}", file=sys.stderr)
        return 2
    summary = {arm: _summary(res) for arm, res in results.items()}
    rate = float(next(iter(raw.values()))["rate"])
    if args.json:
        print(json.dumps({"file": str(path), "rate_hz": rate, "arms": summary}))
    else:
        for arm, s in summary.items():
            print(
                f"{arm}: {s['duration_s']:.2f} s, path {s['path_length_m'] * 1e3:.1f} mm, "
                f"curvature median {s['median_curvature_per_m']:.0f} / max "
                f"{s['max_curvature_per_m']:.0f} 1/m, mean |torsion| "
                f"{s['mean_abs_torsion_per_m']:.0f} 1/m, chain code {s['chain_code_length']} "
                f"steps, features {s['feature_matrix_shape'][0]} x {s['feature_matrix_shape'][1]}"
            )
    if args.plot is not None:
        from ui.feature_plots import plot_features

        plot_features({arm: (raw[arm], results[arm]) for arm in arms}, args.plot)
        if not args.json:
            print(f"figures written to {args.plot}")
    return 0
