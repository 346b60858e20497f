"""`workcell match A B`: align two trajectories (Smith-Waterman on their angle sequences) and
register each match (the transform mapping A's matched part onto B's).

Inputs: .mcap recordings (the tool tip of `--arm`) or CSV files with columns t, x, y, z (seconds,
metres; a header row is skipped). Positions are smoothed over one tremor period first.

Channels beyond position (`--orientation-weight`, `--force-weight`, 0 = off): the rotation angle
between successive tool orientations (rad) and the force magnitude (N) join the tangent and
normal angles, weighted in the similarity (learning.alignment). They need a recording, or a CSV
with the import header of `workcell import` (single-arm t,x,y,z,qw,qx,qy,qz,fx,fy,fz or the
two-arm export header).

JSON output (``--json``), a contract scripts rely on, best match first:
    {"matches": [{"a": [t0, t1], "b": [t0, t1], "score": s, "rotation": [[3x3]],
                  "translation": [x, y, z], "scale": c, "rmsd_m": r}, ...]}
with t0, t1 in seconds of each input's own clock, and b ~ scale * rotation @ a + translation.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from learning.alignment import DEFAULT_GAP, DEFAULT_MIN_SCORE, AngleSequence, align, angle_sequence
from learning.exceptions import LearningError
from learning.preprocess import moving_average, resample_uniform, window_for_rate
from learning.registration import register
from workcell.recording import ARMS, RecordingError, load_recording
from workcell.recording.csv_io import import_csv
from workcell.recording.exceptions import CsvFormatError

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
    parser.add_argument(
        "--orientation-weight", type=float, default=0.0, metavar="W",
        help="weight of the tool-rotation channel (rad), 0 = off",
    )  # fmt: skip
    parser.add_argument(
        "--force-weight", type=float, default=0.0, metavar="W",
        help="weight of the force-magnitude channel (N), 0 = off",
    )  # fmt: skip
    parser.set_defaults(func=run_match)


@dataclass(frozen=True)
class Trajectory:
    """One input: t (N,) s, pos (N, 3) m, and when asked for, wxyz (N, 4) and force (N, 3) N."""

    t: np.ndarray
    pos: np.ndarray
    wxyz: np.ndarray | None = None
    force: np.ndarray | None = None


def _load(path: Path, arm: str, *, orientation: bool, force: bool) -> Trajectory:
    """One input, with the extra channels wanted."""
    if not path.exists():
        raise LearningError(f"{path}: no such file")
    if path.suffix.lower() == ".csv":
        try:  # a CSV with a header `workcell import` reads (any columns beyond t, x, y, z)
            return _load_csv_channels(path, arm, orientation=orientation, force=force)
        except CsvFormatError:
            if orientation or force:
                raise
        try:  # or plain numbers: t, x, y, z (a header row, "#" or not, is skipped)
            rows = np.genfromtxt(path, delimiter=",", dtype=np.float64)
        except ValueError as exc:
            raise LearningError(f"{path}: not a CSV of numbers ({exc})") from exc
        rows = np.atleast_2d(rows)
        rows = rows[~np.all(np.isnan(rows), axis=1)]  # the header row
        if rows.ndim != 2 or rows.shape[1] != 4 or not np.all(np.isfinite(rows)):
            raise LearningError(f"{path}: need 4 numeric columns t, x, y, z, got {rows.shape}")
        return Trajectory(rows[:, 0], rows[:, 1:])
    rec = load_recording(path)
    if rec.samples is None or len(rec.samples) < 4:
        raise LearningError(f"{path}: no samples channel with >= 4 rows")
    s = rec.samples
    return Trajectory(
        np.asarray(s.t),
        np.asarray(s.field(f"{arm}/tip_pos")),
        np.asarray(s.field(f"{arm}/tip_quat")) if orientation else None,
        np.asarray(s.field(f"{arm}/force")) if force else None,
    )


def _load_csv_channels(path: Path, arm: str, *, orientation: bool, force: bool) -> Trajectory:
    """A CSV with orientation and/or force columns, read by the `workcell import` reader."""
    _, spec, rows = import_csv(path, task="match", arm=arm)
    wanted = ["tip_pos"] + ["tip_quat"] * orientation + ["force"] * force
    fields = {name: rows[:, spec.slice(f"{arm}/{name}")] for name in wanted}
    for name, block in fields.items():
        if not np.all(np.isfinite(block)):
            cols = {"tip_pos": "x, y, z", "tip_quat": "qw, qx, qy, qz", "force": "fx, fy, fz"}
            raise LearningError(f"{path}: columns {cols[name]} are missing or not all numbers")
    return Trajectory(
        rows[:, spec.slice("t")].ravel(),
        fields["tip_pos"],
        fields.get("tip_quat"),
        fields.get("force"),
    )


def _sequence(traj: Trajectory, step_m: float) -> AngleSequence:
    t, pos, wxyz, force = traj.t, traj.pos, traj.wxyz, traj.force
    if t.size < 4 or np.any(np.diff(t) <= 0):
        raise LearningError(f"times must be strictly increasing with >= 4 samples, got {t.size}")
    dt = np.diff(t)
    rate = 1.0 / float(np.median(dt))
    if np.ptp(dt) > 1e-6 * np.median(dt):  # irregular times: onto the median rate
        t_old = t
        t, pos = resample_uniform(t_old, pos, rate)
        if wxyz is not None:  # the first sample at or after each time: no component averaging
            wxyz = wxyz[np.clip(np.searchsorted(t_old, t), 0, t_old.size - 1)]
        if force is not None:
            force = np.column_stack([np.interp(t, t_old, force[:, k]) for k in range(3)])
    smooth = moving_average(pos, window_for_rate(rate))
    return angle_sequence(smooth, step_m=step_m, t=t, wxyz=wxyz, forces=force)


def _matches(args: argparse.Namespace) -> list[dict[str, Any]]:
    step_m = args.step_mm * 1e-3
    orientation, force = args.orientation_weight > 0, args.force_weight > 0
    seq_a, seq_b = (
        _sequence(_load(p, args.arm, orientation=orientation, force=force), step_m)
        for p in (args.a, args.b)
    )
    weights = {"orientation_rad": args.orientation_weight, "force_n": args.force_weight}
    found = align(
        seq_a, seq_b, k=args.matches, gapped=args.gapped, gap=args.gap,
        min_score=args.min_score, weights=weights,
    )  # fmt: skip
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
        if not (args.orientation_weight >= 0 and args.force_weight >= 0):
            raise LearningError(
                f"channel weights must be >= 0, got --orientation-weight "
                f"{args.orientation_weight}, --force-weight {args.force_weight}"
            )
        matches = _matches(args)
    except (LearningError, RecordingError, OSError) as exc:  # CsvFormatError is a RecordingError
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
