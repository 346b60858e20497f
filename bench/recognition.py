"""Recognition bars of issue 6 on held-out scripted demonstrations (labels hidden from the code).

Learns one in-memory primitive library and hierarchical model from the first `--train`
demonstrations of every task (interleaved by seed, each stripped of its labels), then
recognizes each of the next `--test` per task (`learning.hmm.recognize.recognize`, also
stripped). The scripted labels of the unstripped recordings are read here, for evaluation only.

- primitive accuracy (library): the held-out demo's own segments matched by the library
  (`Library.segments`, nearest primitive within its threshold, as `bench/discovery.py` does) are
  the reference; a segment is right when the decoded primitive covering most of it on its arm
  is the library's. "isolated" scores the segment's observations with every character alone,
  after the decoder's hold rule (a still segment is the hold of its gripper states).
- motion accuracy: the same over the reference segments that are not holds (a hold is
  stillness and a gripper state, which the decoder's hold rule reads as the library does, so
  these are the figures that the character HMMs alone earn).
- primitive accuracy (phases): each primitive is mapped to the scripted phase it overlaps most
  in the training demos; the share of held-out in-phase observations (both arms) whose decoded
  primitive maps to the scripted phase.
- skill first: the best skill of the full recording is its task.
- knot1 vs knot2: the phases of both tasks have the same names, and a knot1 and a knot2 demo
  with the same seed draw the same variation, so they move identically until they diverge.
  Divergence is measured on that pair of recordings (evaluation only): the first time either
  arm's tip is more than `DIVERGE_POS_M` or `DIVERGE_ANGLE_DEG` from its twin's. In the
  scripts that is about 0.2-0.3 s into the wind, not its end: the winder's jaws turn with the
  circle by a share of the sweep that depends on the number of turns (the roll budget spread
  over 1.4 or 2.1 turns), so the tool's roll differs from the wind's first moment. Without
  the twin (another directory layout), the older definition: a knot1 demo's wind end; for a
  knot2 demo, its wind start plus the mean wind duration of the training knot1 demos. Lag =
  unambiguous time (`Recognition.unambiguous_at_s`) minus divergence: the bar wants
  0 <= lag <= `LAG_BAR_S`; no lag when the recording never became unambiguous or became so
  for the wrong skill. `first_sure` is the first time the on-line posterior of the right skill
  reached the threshold at all (it may have left it again); "first sure within bar" counts the
  knot demos whose first_sure falls 0-`LAG_BAR_S` after the divergence (a weaker reading of
  the bar: right when they part, whatever comes later). "Not sure while identical" counts the
  knot demos whose posterior did not reach the threshold for any skill (the right one or
  another; until December 14 only the right one was checked) before the first sample at which
  the twins differ at all (the literal "stays ambiguous while they are the same": the 1 mm / 5
  degree divergence comes 0.2-0.3 s later, and a recognizer sure in between has seen a real
  difference); beside it the share first sure 0-`LAG_BAR_S` after that first difference, and
  the share unambiguous (and staying so, for the right skill) 0-`LAG_BAR_S` after it.

Folds (`--folds K`): fold 0 is the split above; fold f > 0 holds out the f-th block of `--test`
seeds from the start (seeds 0-3, then 4-7 for 8 + 4) and learns from the other `--train`, so
with K = 3 every one of the first 12 seeds per task is held out once. Each fold's figures are
printed, and the final JSON pools the held-out demonstrations of all folds (48 instead of 16:
one demonstration moves a figure by 2 points instead of 6). `--save`/`--load LIB` keep fold f
beside LIB as LIB-foldF.

Usage: python bench/recognition.py [--demos /work/corpus] [--train 8] [--test 4] [--folds K]
       [--tasks handover,handover_back,knot1,knot2] [--save LIB | --load LIB]
       [--evidence-weight W] [--no-still-cap] [--no-time-band]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from folds import add_folds_option, check_folds, fold_files

from learning.hmm import store
from learning.hmm.character import recognize_isolated
from learning.hmm.features import arm_observations
from learning.hmm.model import HierarchicalModel, symbol
from learning.hmm.recognize import HoldReader, Recognition, recognize
from learning.hmm.streaming import EVIDENCE_WEIGHT, UNAMBIGUOUS_P
from learning.library import Demonstration, Library
from learning.library_store import load as load_library
from learning.library_store import save as save_library
from learning.primitives import geodesic_angles
from ui.learn_command import demonstration
from workcell.recording import load_recording

TASKS = ("handover", "handover_back", "knot1", "knot2")
LAG_BAR_S = 1.0  # s, "as soon as they diverge": unambiguous at most this long after
DIVERGE_POS_M = 0.001  # m, tip distance from the same-seed twin that counts as diverged
DIVERGE_ANGLE_DEG = 5.0  # deg, tip rotation from the twin that counts as diverged
# the first sample at which the twins differ at all (they are bit-identical before it)
DIFFER_POS_M, DIFFER_ANGLE_DEG = 1e-9, 1e-6


def twin_parting(path: Path) -> tuple[float | None, float | None]:
    """(first time (s) a knot1 (knot2) recording's tips differ at all from those of the knot2
    (knot1) recording of the same seed beside it, first time they are more than
    `DIVERGE_POS_M` m or `DIVERGE_ANGLE_DEG` degrees apart) (module docstring); None without
    that twin or where they never part. Both recordings are read once."""
    task, rest = path.name.split("_seed", 1)
    other = {"knot1": "knot2", "knot2": "knot1"}.get(task)
    twin = path.with_name(f"{other}_seed{rest}")
    if other is None or not twin.exists():
        return None, None
    a, b = load_recording(path).samples, load_recording(twin).samples
    if a is None or b is None:
        return None, None
    n = min(len(a.t), len(b.t))
    differ = np.zeros(n, dtype=bool)
    apart = np.zeros(n, dtype=bool)
    for arm in ("left", "right"):
        dp = np.linalg.norm(
            np.asarray(a.field(f"{arm}/tip_pos"))[:n] - np.asarray(b.field(f"{arm}/tip_pos"))[:n],
            axis=1,
        )
        angle = np.degrees(
            geodesic_angles(
                np.asarray(a.field(f"{arm}/tip_quat"))[:n],
                np.asarray(b.field(f"{arm}/tip_quat"))[:n],
            )
        )
        differ |= (dp > DIFFER_POS_M) | (angle > DIFFER_ANGLE_DEG)
        apart |= (dp > DIVERGE_POS_M) | (angle > DIVERGE_ANGLE_DEG)
    t = np.asarray(a.t)
    first = [float(t[hit[0]]) if len(hit) else None for hit in map(np.flatnonzero, (differ, apart))]
    return first[0], first[1]


def reference_segments(lib: Library, demo: Demonstration) -> list[tuple[str, float, float, str]]:
    """(arm, t0, t1, symbol) of the held-out runs the library matches, as `Library.learn` would
    decompose the demonstration (`Library.decompose`; nothing learned)."""
    out = []
    for run in lib.decompose(demo):
        if run.primitive is not None:
            src = run.segment.source
            out.append((src[1], src[2], src[3], symbol(run.primitive)))
    return out


def decoded_at(r: Recognition, arm: str, arm_spans: dict[str, list], t: np.ndarray) -> np.ndarray:
    """(len(t),) decoded symbol at times t on one arm ("" outside every span)."""
    out = np.full(len(t), "", dtype=object)
    for name, t0, t1 in arm_spans[arm]:
        out[(t > t0) & (t <= t1)] = name
    return out


def phase_map(model: HierarchicalModel, train: list[Path]) -> dict[str, str]:
    """Primitive symbol -> the scripted phase it overlaps most in the training demos."""
    overlap: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
    for path in train:
        phases = load_recording(path).metadata.labels["phases"]  # evaluation only
        rec = model.demos[path.name]
        for arm, runs in model.sequences[path.name].items():
            t = rec.obs[arm].t
            for r in runs:
                a, b = t[r.start], t[r.end - 1]
                for ph in phases:
                    ov = min(b, ph["end_s"]) - max(a, ph["start_s"])
                    if ov > 0:
                        overlap[r.symbol][ph["name"]] += ov
    return {k: max(v, key=lambda n: v[n]) for k, v in overlap.items()}


def share_pct(flags: list[bool]) -> float:
    """Percentage of the flags that are True, one decimal."""
    return round(100 * float(np.mean(flags)), 1)


def within_bar(t: float | None, reference: float | None) -> bool:
    """t (s) falls 0-`LAG_BAR_S` after reference (s); False when either is unknown."""
    return t is not None and reference is not None and 0 <= t - reference <= LAG_BAR_S


def evaluate(
    lib: Library,
    model: HierarchicalModel,
    path: Path,
    phases_of: dict[str, str],
    knot1_wind: float,
    *,
    evidence_weight: float = EVIDENCE_WEIGHT,
    still_cap: bool = True,
    time_band: bool = True,
) -> dict[str, Any]:
    """Figures of one held-out recording."""
    labels = load_recording(path).metadata.labels  # evaluation only
    demo = demonstration(path)  # labels stripped
    t0 = time.perf_counter()
    r = recognize(
        model, demo, evidence_weight=evidence_weight, still_cap=still_cap, time_band=time_band
    )
    wall = time.perf_counter() - t0
    spans: dict[str, list] = defaultdict(list)
    for p in r.primitives:
        spans[p.arm].append((p.name, p.start_s, p.end_s))
    ref = reference_segments(lib, demo)
    right = right_iso = motions = right_motions = right_motions_iso = 0
    holds = HoldReader(model, demo)
    characters = list(model.characters.values())
    obs = {
        arm: arm_observations(demo.t, tr.pos, tr.quat, tr.force, tr.grip)
        for arm, tr in demo.arms.items()
    }
    for arm, a, b, sym in ref:
        t = np.asarray(demo.t)[(demo.t >= a) & (demo.t <= b)]
        got = decoded_at(r, arm, spans, t)
        names, counts = np.unique(got, return_counts=True)
        ok = names[np.argmax(counts)] == sym
        right += ok
        moving = sym not in model.holds
        motions += moving
        right_motions += moving and ok
        o = obs[arm]
        x = o.x[(o.t >= a) & (o.t <= b)]
        if len(x) and sym in model.characters:
            best = holds.hold(arm, a, b) or recognize_isolated(characters, x)[0][0]
            right_iso += best == sym
            right_motions_iso += moving and best == sym
    t = np.asarray(demo.t)
    scripted = np.full(len(t), "", dtype=object)
    for ph in labels["phases"]:
        scripted[(t >= ph["start_s"]) & (t <= ph["end_s"])] = ph["name"]
    inside = scripted != ""
    phase_hits = phase_total = 0
    for arm in demo.arms:
        got = decoded_at(r, arm, spans, t)
        mapped = np.array([phases_of.get(s, "") for s in got], dtype=object)
        phase_hits += int(np.sum(mapped[inside] == scripted[inside]))
        phase_total += int(np.sum(inside))
    out: dict[str, Any] = {
        "name": path.name,
        "task": labels["skill"],
        "ref_segments": len(ref),
        "right": right,
        "right_isolated": right_iso,
        "motions": motions,
        "right_motions": right_motions,
        "right_motions_isolated": right_motions_iso,
        "phase_hits": phase_hits,
        "phase_total": phase_total,
        "best": r.skills[0][0],
        "best_p": r.skills[0][1],
        "unambiguous_at_s": r.unambiguous_at_s,
        "wall_s": wall,
        "duration_s": float(t[-1] - t[0]),
    }
    wind = next((ph for ph in labels["phases"] if ph["name"] == "wind"), None)
    if labels["skill"] in ("knot1", "knot2") and wind is not None:
        first_difference, div = twin_parting(path)
        div_kind = "measured"
        if div is None:
            div = wind["end_s"] if labels["skill"] == "knot1" else wind["start_s"] + knot1_wind
            div_kind = "wind"
        col = r.skill_names.index(labels["skill"])
        sure = np.flatnonzero(r.trace[:, col] >= UNAMBIGUOUS_P)
        any_sure = np.flatnonzero(r.trace.max(axis=1) >= UNAMBIGUOUS_P)
        right_skill = r.skills[0][0] == labels["skill"]
        out.update(
            divergence_s=div,
            divergence_kind=div_kind,
            first_difference_s=first_difference,
            wind_start_s=wind["start_s"],
            first_sure_s=float(r.t[sure[0]]) if len(sure) else None,
            first_sure_any_s=float(r.t[any_sure[0]]) if len(any_sure) else None,
            lag_s=None
            if r.unambiguous_at_s is None or not right_skill
            else r.unambiguous_at_s - div,
        )
    return out


def task_of(path: Path) -> str:
    """The task of a recording named TASK_seedNNNN.mcap."""
    return path.name.split("_seed", 1)[0]


def fold_path(lib_path: Path, fold: int) -> Path:
    """Where fold `fold`'s library is saved: LIB itself for fold 0, LIB-foldF otherwise."""
    return (
        lib_path
        if fold == 0
        else lib_path.with_name(f"{lib_path.stem}-fold{fold}{lib_path.suffix}")
    )


def run_fold(
    args: argparse.Namespace, files: dict[str, list[Path]], fold: int
) -> tuple[list[dict[str, Any]], float]:
    """Learn one fold's training demos (or load them) and evaluate its held-out ones: the
    held-out rows and the learning time, s."""
    train, held = fold_files(files, args.train, args.test, fold)
    test = [p for paths in held.values() for p in paths]
    lib, model = Library(), HierarchicalModel()
    t0 = time.perf_counter()
    if args.load:
        path = fold_path(args.load, fold)
        lib, model = load_library(path), store.load(store.model_path(path))
        if list(model.demos) != [p.name for p in train]:
            raise SystemExit(f"error: {path} was not learned from these training demos")
    else:
        for path in train:
            model.learn(demonstration(path), lib)
    learn_s = time.perf_counter() - t0
    print(
        f"fold {fold}: learned {len(train)} demos in {learn_s:.1f} s: {len(lib.primitives)} "
        f"primitives, {len(model.characters)} character HMMs "
        f"({np.mean([c.n_states for c in model.characters.values()]):.1f} states on average), "
        f"{len(model.dictionary.entries())} dictionary entries; held out "
        f"{', '.join(sorted({p.name.split('_seed')[1][:4] for p in test}))}"
    )
    if args.save:
        path = fold_path(args.save, fold)
        save_library(lib, path)
        store.save(model, store.model_path(path))
    phases_of = phase_map(model, train)
    knot1_wind = float(
        np.mean(
            [
                ph["end_s"] - ph["start_s"]
                for p in train
                if task_of(p) == "knot1"
                for ph in load_recording(p).metadata.labels["phases"]
                if ph["name"] == "wind"
            ]
            or [0.0]
        )
    )
    rows = []
    for path in test:
        row = evaluate(
            lib,
            model,
            path,
            phases_of,
            knot1_wind,
            evidence_weight=args.evidence_weight,
            still_cap=not args.no_still_cap,
            time_band=not args.no_time_band,
        )
        row["fold"] = fold
        rows.append(row)
        knot = ""
        if "divergence_s" in row:
            fmt = lambda v: "never" if v is None else f"{v:.2f}"  # noqa: E731
            knot = (
                f"  diverge {row['divergence_s']:.2f} s ({row['divergence_kind']}; wind "
                f"from {row['wind_start_s']:.2f} s), unambiguous "
                f"{fmt(row['unambiguous_at_s'])} s (lag {fmt(row['lag_s'])}), first sure "
                f"{fmt(row['first_sure_s'])} s (any skill {fmt(row['first_sure_any_s'])} s), "
                f"identical until "
                f"{fmt(row['first_difference_s'])} s"
            )
        print(
            f"{row['name']:28s} primitives {row['right']}/{row['ref_segments']} "
            f"(isolated {row['right_isolated']}; motions {row['right_motions']}/"
            f"{row['motions']}, isolated {row['right_motions_isolated']})  phases "
            f"{row['phase_hits'] / max(row['phase_total'], 1):.3f}  best {row['best']} "
            f"{row['best_p']:.3f}  {row['wall_s']:.1f} s{knot}"
        )
    return rows, learn_s


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The bench's figures over held-out rows (one fold's, or all folds' pooled)."""
    ref = sum(r["ref_segments"] for r in rows)
    knots = [r for r in rows if "lag_s" in r]
    lags = [r["lag_s"] for r in knots if r["lag_s"] is not None]
    return {
        "primitive_accuracy_library_pct": round(100 * sum(r["right"] for r in rows) / ref, 1),
        "primitive_accuracy_isolated_pct": round(
            100 * sum(r["right_isolated"] for r in rows) / ref, 1
        ),
        "motion_accuracy_library_pct": round(
            100 * sum(r["right_motions"] for r in rows) / sum(r["motions"] for r in rows), 1
        ),
        "motion_accuracy_isolated_pct": round(
            100 * sum(r["right_motions_isolated"] for r in rows) / sum(r["motions"] for r in rows),
            1,
        ),
        "primitive_accuracy_phases_pct": round(
            100 * sum(r["phase_hits"] for r in rows) / sum(r["phase_total"] for r in rows), 1
        ),
        "skill_first_pct": share_pct([r["best"] == r["task"] for r in rows]),
        "knot_unambiguous_not_before_pct": share_pct(
            [r["lag_s"] is not None and r["lag_s"] >= 0 for r in knots]
        ),
        "knot_unambiguous_within_bar_pct": share_pct([within_bar(r["lag_s"], 0.0) for r in knots]),
        "knot_first_sure_within_bar_pct": share_pct(
            [within_bar(r["first_sure_s"], r["divergence_s"]) for r in knots]
        ),
        "knot_not_sure_while_identical_pct": share_pct(
            [
                r["first_difference_s"] is not None
                and (
                    r["first_sure_any_s"] is None
                    or r["first_sure_any_s"] >= r["first_difference_s"]
                )
                for r in knots
            ]
        ),
        "knot_unambiguous_within_bar_of_difference_pct": share_pct(
            [
                r["lag_s"] is not None
                and within_bar(r["unambiguous_at_s"], r["first_difference_s"])
                for r in knots
            ]
        ),
        "knot_first_sure_within_bar_of_difference_pct": share_pct(
            [within_bar(r["first_sure_s"], r["first_difference_s"]) for r in knots]
        ),
        "knot_lag_median_s": round(float(np.median(lags)), 2) if lags else None,
        "knot_never_unambiguous": sum(r["lag_s"] is None for r in knots),
        "recognize_s_per_demo_s": round(
            sum(r["wall_s"] for r in rows) / sum(r["duration_s"] for r in rows), 3
        ),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=Path, default=Path("/work/corpus"))
    parser.add_argument("--train", type=int, default=8, help="training demos per task")
    parser.add_argument("--test", type=int, default=4, help="held-out demos per task")
    add_folds_option(parser)
    parser.add_argument("--tasks", default=",".join(TASKS))
    parser.add_argument("--save", type=Path, help="write the library and its model here")
    parser.add_argument("--load", type=Path, help="use this library and model (from --save)")
    parser.add_argument(
        "--evidence-weight",
        type=float,
        default=EVIDENCE_WEIGHT,
        help="weight of the skill filters' log-likelihoods (learning/hmm/streaming.py)",
    )
    parser.add_argument(
        "--no-still-cap",
        action="store_true",
        help="let a motion's onset explain a still arm better than a hold (streaming.py)",
    )
    parser.add_argument(
        "--no-time-band",
        action="store_true",
        help="let the entry models reach any unit at any time (learning/hmm/entries.py)",
    )
    args = parser.parse_args()
    check_folds(args.folds, args.train, args.test)
    tasks = args.tasks.split(",")
    files = {k: sorted(args.demos.glob(f"{k}_seed*.mcap")) for k in tasks}
    for k, fs in files.items():
        if len(fs) < args.train + args.test:
            raise SystemExit(f"error: {args.demos} holds {len(fs)} {k} demos, need more")
    rows: list[dict[str, Any]] = []
    learn_s: list[float] = []
    for fold in range(args.folds):
        fold_rows, seconds = run_fold(args, files, fold)
        rows += fold_rows
        learn_s.append(seconds)
        if args.folds > 1:
            print(f"fold {fold}: {json.dumps(summary(fold_rows))}")
    figures = {
        "train_per_task": args.train,
        "evidence_weight": args.evidence_weight,
        "still_cap": not args.no_still_cap,
        "time_band": not args.no_time_band,
        "test_per_task": args.test,
        "folds": args.folds,
        **summary(rows),
        "learn_s": round(float(np.mean(learn_s)), 1),
    }
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
