"""Primitive discovery on scripted demos: phase matching, adjusted Rand index and coverage.

Learns one in-memory primitive library (`learning/library.py`) from the first `--train`
demonstrations of every task (seeds 0..train-1, interleaved by seed: seed 0 of every task, then
seed 1, ...), each stripped of its labels (`ui.learn_command.demonstration`). Each of the next
`--test` demonstrations per task (held out, also stripped) is then decomposed with the library
without changing it: its segments (`Library.segments`) are matched with the rule of
`Library.learn` (nearest primitive, distance at most its adaptive threshold) but nothing is
added, so a held-out segment is "known" only if it matches a primitive learned from training.
The scripted labels of the unstripped recording are read for evaluation only: its steps (the
motions a scripted phase is made of, `ctx.step`; a phase without steps is one) where it has
them, else its phases (`workcell.demo.scripted_primitives`); "phase" below means either:

- phase matched: some learned primitive's matched segments (union over both arms) overlap the
  scripted phase for more than half of the phase's duration;
- adjusted Rand index, per sample, between the learned labels (per arm the matched primitive
  id, -1 for an unmatched segment, 0 outside any segment; a sample's label is the (left, right)
  pair) and the scripted phase ids (all pauses between phases merged into one id); beside it the
  ARI of a baseline measured in the same run, as many equal-length pieces as scripted phases;
- coverage: fraction of the demo's duration (first to last sample, pauses included) where every
  arm's segment is a known primitive (a motion matched, or a hold: an arm holding still, known
  by its gripper state); beside it the known fraction of the time some arm moves ("of
  moving"). Phases are matched by motions and by loaded holds (an arm holding still while it
  pulls or presses, `Segment.loaded`: the only learned primitive that says "pulling here"),
  never by slack holds, which any still stretch of the same jaws matches; beside it the figure
  by motions alone ("by motions").

The issue's bars (10 training demos per task): every phase matched, ARI >= 0.7, coverage >= 0.9.
Defaults are a quick run (`--train 4 --test 1`); knot demos take about 30 s of wall time each
to generate, so `--generate --train 10 --test 2` on all four tasks takes about 15 minutes.
Folds (`--folds K`): fold 0 is the split above; fold f > 0 holds out the f-th block of `--test`
seeds from the start and learns from the other `--train`; the final figures pool every fold's
held-out demonstrations (with 10 + 2 and K = 6, each of the 12 seeds per task is held out once).
Usage: python bench/discovery.py [--demos DIR] [--train 4] [--test 1] [--folds K]
       [--tasks handover,handover_back,knot1,knot2] [--generate]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from folds import add_folds_option, check_folds, fold_files, fold_seeds

from learning.library import Demonstration, Library
from ui.learn_command import demonstration
from workcell.demo import run_demos, scripted_primitives
from workcell.recording import load_recording

PAUSE_ID = -1  # scripted id of every sample between phases
MAJORITY = 0.5  # fraction of a phase's duration a primitive must overlap


def adjusted_rand_index(a: np.ndarray, b: np.ndarray) -> float:
    """ARI of two labelings of the same samples (Hubert and Arabie), from the contingency table."""
    _, ia = np.unique(a, return_inverse=True, axis=0)
    _, ib = np.unique(b, return_inverse=True, axis=0)
    table = np.zeros((ia.max() + 1, ib.max() + 1))
    np.add.at(table, (ia.ravel(), ib.ravel()), 1)

    def pairs(x: np.ndarray) -> float:
        return float(np.sum(x * (x - 1) / 2))

    index, rows, cols = pairs(table), pairs(table.sum(1)), pairs(table.sum(0))
    expected = rows * cols / pairs(np.array([float(len(ia))]))
    top = 0.5 * (rows + cols)
    return 1.0 if top == expected else (index - expected) / (top - expected)


class Span(NamedTuple):
    """One run of `Library.decompose` on one arm."""

    arm: str
    t0: float  # s
    t1: float  # s
    pid: int  # the matched primitive, or -1
    hold: bool
    loaded: bool  # a hold under load


def decompose(lib: Library, demo: Demonstration) -> list[Span]:
    """The runs of `Library.decompose` (what `Library.learn` would do, nothing added)."""
    out = []
    for run in lib.decompose(demo):
        seg = run.segment
        pid = run.primitive if run.primitive is not None else -1
        out.append(Span(seg.source[1], seg.source[2], seg.source[3], pid, seg.still, seg.loaded))
    return out


def union_length(intervals: list[tuple[float, float]]) -> float:
    """Total length of a union of intervals, s."""
    total, end = 0.0, -np.inf
    for a, b in sorted(intervals):
        if b > end:
            total += b - max(a, end)
            end = b
    return total


def clip(intervals: list[tuple[float, float]], lo: float, hi: float) -> list[tuple[float, float]]:
    return [(max(a, lo), min(b, hi)) for a, b in intervals if min(b, hi) > max(a, lo)]


def evaluate(lib: Library, path: Path) -> dict[str, Any]:
    """Figures of one held-out recording."""
    phases = scripted_primitives(load_recording(path).metadata.labels)  # evaluation only
    demo = demonstration(path)  # labels stripped
    t = np.asarray(demo.t)
    segs = decompose(lib, demo)
    by_pid: dict[int, list[tuple[float, float]]] = defaultdict(list)
    loaded_pids = set()
    for r in segs:
        if r.pid > 0 and (not r.hold or r.loaded):  # a motion or a pull held, not a slack hold
            by_pid[r.pid].append((r.t0, r.t1))
            if r.hold:
                loaded_pids.add(r.pid)
    matched_phases, by_motions = [], []
    for ph in phases:
        s0, s1 = ph["start_s"], ph["end_s"]
        overlap = {pid: union_length(clip(v, s0, s1)) for pid, v in by_pid.items()}
        best = max(overlap.values(), default=0.0)
        best_motion = max((o for pid, o in overlap.items() if pid not in loaded_pids), default=0.0)
        matched_phases.append((ph["name"], best > MAJORITY * (s1 - s0)))
        by_motions.append(best_motion > MAJORITY * (s1 - s0))
    arms = list(demo.arms)
    learned = np.zeros((t.size, len(arms)), dtype=int)
    for r in segs:
        learned[(t >= r.t0) & (t <= r.t1), arms.index(r.arm)] = r.pid
    scripted = np.full(t.size, PAUSE_ID)
    for k, ph in enumerate(phases):
        scripted[(t >= ph["start_s"]) & (t <= ph["end_s"])] = k
    baseline = np.minimum((t - t[0]) / (t[-1] - t[0]) * len(phases), len(phases) - 1).astype(int)
    duration = float(t[-1] - t[0])
    covered = np.ones(t.size, dtype=bool)  # every arm's segment there is a known primitive
    for arm in arms:
        mask = np.zeros(t.size, dtype=bool)
        for r in segs:
            if r.arm == arm and r.pid > 0:
                mask |= (t >= r.t0) & (t <= r.t1)
        covered &= mask
    known = float(np.count_nonzero(covered)) / max(t.size - 1, 1) * duration
    motions = [(r.t0, r.t1) for r in segs if not r.hold]
    moving = union_length(motions)
    known_moving = union_length([(r.t0, r.t1) for r in segs if r.pid > 0 and not r.hold])
    return {
        "phases": matched_phases,
        "phases_by_motions": by_motions,
        "ari": adjusted_rand_index(learned, scripted),
        "ari_baseline": adjusted_rand_index(baseline, scripted),
        "coverage": known / duration,
        "coverage_of_segmented": known_moving / moving if moving > 0 else 0.0,
        "segments": len(segs),
        "known_segments": sum(r.pid > 0 for r in segs),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=Path, default=Path("/tmp/discovery_demos"))
    parser.add_argument("--train", type=int, default=4, help="training demos per task")
    parser.add_argument("--test", type=int, default=1, help="held-out demos per task")
    parser.add_argument("--tasks", default="handover,handover_back,knot1,knot2")
    parser.add_argument("--generate", action="store_true", help="run the scripted demos first")
    add_folds_option(parser)
    args = parser.parse_args()
    check_folds(args.folds, args.train, args.test)
    tasks = args.tasks.split(",")
    seeds = list(range(args.train + args.test))
    if args.generate:
        for task in tasks:
            t0 = time.perf_counter()
            results = run_demos(task, seeds, args.demos, workers=2)
            ok = sum(r.success for r in results)
            print(
                f"generated {task}: {len(results)} demos ({ok} succeeded) "
                f"in {time.perf_counter() - t0:.0f} s"
            )
    files = {task: sorted(args.demos.glob(f"{task}_seed*.mcap"))[: len(seeds)] for task in tasks}
    for task, fs in files.items():
        if len(fs) < len(seeds):
            raise SystemExit(f"error: {args.demos} holds {len(fs)} {task} demos, need {len(seeds)}")
    figures: dict[str, Any] = {
        "train_per_task": args.train,
        "test_per_task": args.test,
        "folds": args.folds,
    }
    every: dict[str, list[dict[str, Any]]] = defaultdict(list)
    primitives, learn_s = [], []
    for fold in range(args.folds):
        rows, n_primitives, seconds = _run_fold(files, args.train, args.test, fold)
        primitives.append(n_primitives)
        learn_s.append(seconds)
        for task, task_rows in rows.items():
            every[task] += task_rows
        if args.folds > 1:
            print(f"fold {fold}: {json.dumps(_summary([r for v in rows.values() for r in v]))}")
    for task in tasks:
        summary = _summary(every[task])
        print(
            f"task {task:14s} phases matched {summary['phase_matched_fraction']:.3f} "
            f"({summary['phase_matched_by_motions_fraction']:.3f} by motions)  "
            f"ARI {summary['ari_mean']:.3f} (baseline {summary['ari_baseline_mean']:.3f})  "
            f"coverage {summary['coverage_mean']:.3f}"
        )
        figures.update({f"{task}_{k}": v for k, v in summary.items()})
    overall = _summary([r for task in tasks for r in every[task]])
    print(
        f"overall             phases matched {overall['phase_matched_fraction']:.3f} "
        f"({overall['phase_matched_by_motions_fraction']:.3f} by motions)  "
        f"ARI {overall['ari_mean']:.3f} (baseline {overall['ari_baseline_mean']:.3f})  "
        f"coverage {overall['coverage_mean']:.3f} "
        f"({overall['coverage_of_segmented_mean']:.3f} of moving)"
    )
    figures.update(overall)
    figures.update(
        primitives=round(float(np.mean(primitives)), 1), learn_s=round(float(np.mean(learn_s)), 2)
    )
    print(json.dumps(figures))


def _run_fold(
    files: dict[str, list[Path]], n_train: int, n_test: int, fold: int
) -> tuple[dict[str, list[dict[str, Any]]], int, float]:
    """Learn a library from one fold's training demos (`bench/folds.py`, interleaved by seed)
    and evaluate its held-out ones: rows per task, the number of primitives learned and the
    learning time, s."""
    train, held = fold_files(files, n_train, n_test, fold)
    lib = Library()
    t0 = time.perf_counter()
    for path in train:
        lib.learn(demonstration(path))
    learn_s = time.perf_counter() - t0
    print(
        f"fold {fold}: learned {len(train)} demos in {learn_s:.1f} s: "
        f"{len(lib.primitives)} primitives; held out seeds {fold_seeds(n_train, n_test, fold)[1]}"
    )
    rows: dict[str, list[dict[str, Any]]] = {}
    for task, paths in held.items():
        rows[task] = [evaluate(lib, path) for path in paths]
        for path, r in zip(paths, rows[task], strict=True):
            missed = [name for name, ok in r["phases"] if not ok]
            print(
                f"{path.name:28s} phases {len(r['phases']) - len(missed)}/{len(r['phases'])} "
                f"matched  ARI {r['ari']:.3f} (baseline {r['ari_baseline']:.3f})  "
                f"coverage {r['coverage']:.3f} "
                f"({r['coverage_of_segmented']:.3f} of moving)  known segments "
                f"{r['known_segments']}/{r['segments']}  missed: {', '.join(missed) or '-'}"
            )
    return rows, len(lib.primitives), learn_s


def _summary(rows: list[dict[str, Any]]) -> dict[str, float]:
    flags = [ok for r in rows for _, ok in r["phases"]]
    return {
        "phase_matched_fraction": round(float(np.mean(flags)), 3),
        "phase_matched_by_motions_fraction": round(
            float(np.mean([ok for r in rows for ok in r["phases_by_motions"]])), 3
        ),
        "ari_mean": round(float(np.mean([r["ari"] for r in rows])), 3),
        "ari_baseline_mean": round(float(np.mean([r["ari_baseline"] for r in rows])), 3),
        "coverage_mean": round(float(np.mean([r["coverage"] for r in rows])), 3),
        "coverage_of_segmented_mean": round(
            float(np.mean([r["coverage_of_segmented"] for r in rows])), 3
        ),
    }


if __name__ == "__main__":
    main()
