"""`workcell match A B`: align two trajectories (Smith-Waterman on their angle sequences) and
register each match (the transform mapping A's matched part onto B's).

Inputs: .mcap recordings (the tool tip of `--arm`) or CSV files with columns t, x, y, z (seconds,
metres; a header row is skipped). Positions are smoothed over one tremor period first.

JSON output (``--json``), a contract scripts rely on, best match first:
    {"matches": [{"a": [t0, t1], "b": [t0, t1], "score": s, "rotation": [[3x3]],
                  "translation": [x, y, z], "scale": c, "rmsd_m": r}, ...]}
with t0, t1 in seconds of each input's own clock, and b ~ scale * rotation @ a + translation.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from learning.alignment import DEFAULT_GAP, DEFAULT_MIN_SCORE, AngleSequence, align, angle_sequence
from learning.exceptions import LearningError
from learning.preprocess import moving_average, resample_uniform, window_for_rate
from learning.registration import register
from workcell.recording import ARMS, RecordingError, load_recording

EXIT_ERROR = 2
DEFAULT_MATCHES = 3
DEFAULT_STEP_MM = 1.0  # mm between equidistant samples of the angle sequence


def add_match_command(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register `workcell match`."""
    parser = subparsers.add_parser(
        "match", help="align two trajectories and register the matched parts"
    )
    parser.add_argument("a", type=Path, help="a .mcap recording or a CSV file (t, x, y, z)")
    parser.add_argument("b", type=Path, help="a .mcap recording or a CSV file (t, x, y, z)")
    parser.add_argument("--arm", choices=ARMS, default="left", help="arm of .mcap inputs")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("-k", "--matches", type=int, default=DEFAULT_MATCHES, help="matches wanted")
    parser.add_argument("--gapped", action="store_true", help="allow insertions and deletions")
    parser.add_argument("--gap", type=float, default=DEFAULT_GAP, help="score per gap sample")
    parser.add_argument("--step-mm", type=float, default=DEFAULT_STEP_MM, help="sample spacing")
    parser.add_argument("--min-score", type=float, default=DEFAULT_MIN_SCORE)
    parser.add_argument("--scale", action="store_true", help="also estimate a uniform scale")
    parser.set_defaults(func=run_match)


def _load(path: Path, arm: str) -> tuple[np.ndarray, np.ndarray]:
    """(t (N,) s, positions (N, 3) m) of one input."""
    if not path.exists():
        raise LearningError(f"{path}: no such file")
    if path.suffix.lower() == ".csv":
        try:
            rows = np.genfromtxt(path, delimiter=",", dtype=np.float64)
        except ValueError as exc:
            raise LearningError(f"{path}: not a CSV of numbers ({exc})") from exc
        rows = np.atleast_2d(rows)
        rows = rows[~np.all(np.isnan(rows), axis=1)]  # the header row
        if rows.ndim != 2 or rows.shape[1] != 4 or not np.all(np.isfinite(rows)):
            raise LearningError(f"{path}: need 4 numeric columns t, x, y, z, got {rows.shape}")
        return rows[:, 0], rows[:, 1:]
    rec = load_recording(path)
    if rec.samples is None or len(rec.samples) < 4:
        raise LearningError(f"{path}: no samples channel with >= 4 rows")
    return np.asarray(rec.samples.t), np.asarray(rec.samples.field(f"{arm}/tip_pos"))


def _sequence(t: np.ndarray, pos: np.ndarray, step_m: float) -> AngleSequence:
    if t.size < 4 or np.any(np.diff(t) <= 0):
        raise LearningError(f"times must be strictly increasing with >= 4 samples, got {t.size}")
    dt = np.diff(t)
    rate = 1.0 / float(np.median(dt))
    if np.ptp(dt) > 1e-6 * np.median(dt):  # irregular times: onto the median rate
        t, pos = resample_uniform(t, pos, rate)
    smooth = moving_average(pos, window_for_rate(rate))
    return angle_sequence(smooth, step_m=step_m, t=t)


def _matches(args: argparse.Namespace) -> list[dict[str, Any]]:
    step_m = args.step_mm * 1e-3
    seq_a = _sequence(*_load(args.a, args.arm), step_m)
    seq_b = _sequence(*_load(args.b, args.arm), step_m)
    found = align(
        seq_a, seq_b, k=args.matches, gapped=args.gapped, gap=args.gap, min_score=args.min_score
    )
    out = []
    for m in found:
        pairs = m.sample_pairs()
        reg = register(seq_a.points[pairs[:, 0]], seq_b.points[pairs[:, 1]], scale=args.scale)
        assert seq_a.t is not None and seq_b.t is not None
        out.append(
            {
                "a": [float(seq_a.t[pairs[0, 0]]), float(seq_a.t[pairs[-1, 0]])],
                "b": [float(seq_b.t[pairs[0, 1]]), float(seq_b.t[pairs[-1, 1]])],
                "score": float(m.score),
                "rotation": reg.rotation.tolist(),
                "translation": reg.translation.tolist(),
                "scale": reg.scale,
                "rmsd_m": reg.rmsd,
            }
        )
    return out


def run_match(args: argparse.Namespace) -> int:
    """Handler of `workcell match`; returns the exit code."""
    try:
        if args.matches < 1 or not args.step_mm > 0:
            raise LearningError(f"need --matches >= 1 and --step-mm > 0, got {args.matches}, "
                                f"{args.step_mm}")  # fmt: skip
        matches = _matches(args)
    except (LearningError, RecordingError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    if args.json:
        print(json.dumps({"matches": matches}))
        return 0
    if not matches:
        print(f"no match scores >= {args.min_score}")
    for i, m in enumerate(matches):
        angle = np.degrees(np.arccos(np.clip((np.trace(m["rotation"]) - 1) / 2, -1.0, 1.0)))
        print(
            f"{i + 1}. A {m['a'][0]:.3f}-{m['a'][1]:.3f} s  B {m['b'][0]:.3f}-{m['b'][1]:.3f} s  "
            f"score {m['score']:.1f}  rotation {angle:.1f} deg  translation "
            f"[{', '.join(f'{v:.4f}' for v in m['translation'])}] m  scale {m['scale']:.3f}  "
            f"RMSD {m['rmsd_m'] * 1e3:.2f} mm"
        )
    return 0
