"""`workcell learn RECORDING_OR_DIR... --library LIB` and `workcell library LIB [--json]`.

`learn` updates the primitive library on disk (docs/learning-library.md) with each recording
(a directory stands for its *.mcap files, sorted), under the library's lock, and prints every
change. The hierarchical HMM beside it (`LIB.hmm.npz`, docs/learning-recognition.md) is updated
in the same step, so `workcell recognize` knows every demonstration `learn` took; `--library-only`
leaves the model alone (faster, for discovery experiments). The skill of a demonstration is its
recording's task name; learners get the recording without labels. A recording already in the
library and the model (same file name) is skipped; one the library has but the model lacks (a
`--library-only` run) is added to the model only.

`library --json` prints the object of `Library.summary()`:
    {"demos": [name, ...], "primitives": [{"id", "instances", "skills": {skill: n}, "value",
     "updates", "grip": [closed_start, closed_end], "kind": "segment" | "hold" | "loaded hold",
     "threshold", "ranges": {param: [lo, hi]}}]}
`learn --json` prints {"learned": [name, ...], "skipped": [name, ...], "changes": [{"kind",
"primitives", "reason", "demo", "numbers"}, ...], "primitives": n, "model": {"changes": [{"kind",
"subject", "demo", "reason"}, ...], "skills": [k, ...], "characters": n, "missing": [name, ...]}
or null with `--library-only`}; "missing" names the library's demonstrations the model lacks.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from learning.exceptions import LearningError
from learning.hmm import store
from learning.hmm.model import HierarchicalModel, ModelChange
from learning.library import ArmTrack, Change, Demonstration
from learning.library_store import load, locked
from learning.library_store import save as save_library
from workcell.recording import ARMS, RecordingError, load_recording

EXIT_ERROR = 2


def add_learn_commands(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register `workcell learn` and `workcell library`."""
    learn = subparsers.add_parser("learn", help="update a primitive library with recordings")
    learn.add_argument("inputs", type=Path, nargs="+", help=".mcap recordings or directories")
    learn.add_argument("--library", type=Path, required=True, help="library file (JSON)")
    learn.add_argument("--json", action="store_true", help="print one JSON object")
    learn.add_argument(
        "--library-only", action="store_true", help="do not update the HMM beside the library"
    )
    learn.set_defaults(func=run_learn)
    show = subparsers.add_parser("library", help="show a primitive library")
    show.add_argument("library", type=Path, help="library file (JSON)")
    show.add_argument("--json", action="store_true", help="print one JSON object")
    show.set_defaults(func=run_library)


def recording_paths(inputs: list[Path]) -> list[Path]:
    """The .mcap files named, or held by the directories named, in order.

    Raises:
        LearningError: a missing path, or a directory without recordings.
    """
    out: list[Path] = []
    for p in inputs:
        if p.is_dir():
            found = sorted(p.glob("*.mcap"))
            if not found:
                raise LearningError(f"{p}: directory holds no .mcap recordings")
            out += found
        elif p.exists():
            out.append(p)
        else:
            raise LearningError(f"{p}: no such file or directory")
    return out


def demonstration(path: Path) -> Demonstration:
    """A recording as an unlabelled demonstration of the skill its task name says."""
    rec = load_recording(path).without_labels()
    s = rec.samples
    if s is None or len(s) < 8:
        raise LearningError(f"{path}: no samples channel with >= 8 rows")
    if not rec.metadata.task:
        raise LearningError(f"{path}: recording has no task name, so no skill to learn")
    arms = {
        a: ArmTrack(
            *(np.asarray(s.field(f"{a}/{f}")) for f in ("tip_pos", "tip_quat", "force", "grip"))
        )
        for a in ARMS
    }
    return Demonstration(path.name, rec.metadata.task, np.asarray(s.t), arms)


@dataclass
class LearnOutcome:
    """What `learn_recordings` did: demonstrations learned and skipped, the library's and the
    model's changes, and the model (None when it was left alone)."""

    learned: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    changes: list[Change] = field(default_factory=list)
    model_changes: list[ModelChange] = field(default_factory=list)
    primitives: int = 0
    model: HierarchicalModel | None = None
    missing: list[str] = field(default_factory=list)


def learn_recordings(library: Path, paths: list[Path], *, with_model: bool = True) -> LearnOutcome:
    """Learn recordings into the library file and (`with_model`) the model beside it, under the
    library's lock, both written atomically at the end (module docstring).

    Raises:
        LearningError, RecordingError: a bad recording (nothing is written then).
        ModelFormatError, LibraryFormatError: a file on disk that cannot be read.
    """
    demos = [demonstration(p) for p in paths]
    out = LearnOutcome()
    with locked(library):
        lib = load(library)
        model = store.load(store.model_path(library)) if with_model else None
        for d in demos:
            in_lib = d.name in lib.demos
            if in_lib and (model is None or d.name in model.demos):
                out.skipped.append(d.name)
                continue
            if not in_lib:
                out.changes += lib.learn(d)
            if model is not None:
                out.model_changes += model.observe(d, lib)
            out.learned.append(d.name)
        save_library(lib, library)
        if model is not None:
            store.save(model, store.model_path(library))
            out.missing = [n for n in lib.demos if n not in model.demos]
    out.primitives, out.model = len(lib.primitives), model
    return out


def run_learn(args: argparse.Namespace) -> int:
    """Handler of `workcell learn`; returns the exit code."""
    try:
        result = learn_recordings(
            args.library, recording_paths(args.inputs), with_model=not args.library_only
        )
    except (LearningError, RecordingError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    model = result.model
    if args.json:
        print(
            json.dumps(
                {
                    "learned": result.learned,
                    "skipped": result.skipped,
                    "changes": [dataclasses.asdict(c) for c in result.changes],
                    "primitives": result.primitives,
                    "model": None
                    if model is None
                    else {
                        "changes": [vars(c) for c in result.model_changes],
                        "skills": model.skills,
                        "characters": len(model.characters),
                        "missing": result.missing,
                    },
                }
            )
        )
        return 0
    for name in result.skipped:
        print(f"skipped {name}: already learned")
    for c in result.changes:
        nums = " ".join(f"{k}={v:.3g}" for k, v in c.numbers.items())
        ids = ",".join(str(i) for i in c.primitives)
        print(f"{c.demo}: {c.kind} [{ids}] {c.reason} {nums}".rstrip())
    counts: dict[str, int] = {}
    for c in result.changes:
        counts[c.kind] = counts.get(c.kind, 0) + 1
    summary = ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) or "no changes"
    if model is not None:
        print(
            f"model {store.model_path(args.library)}: {len(result.model_changes)} changes, "
            f"{len(model.characters)} character HMMs, skills {', '.join(model.skills) or '-'}"
        )
        if result.missing:
            print(
                f"note: the model lacks {len(result.missing)} demos of the library (learned "
                f"with --library-only); pass their recordings to `workcell learn` to add them"
            )
    print(
        f"learned {len(result.learned)} demos: {summary}; "
        f"{result.primitives} primitives in {args.library}"
    )
    return 0


def run_library(args: argparse.Namespace) -> int:
    """Handler of `workcell library`; returns the exit code."""
    try:
        if not args.library.exists():
            raise LearningError(f"{args.library}: no such library")
        summary = load(args.library).summary()
    except (LearningError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    if args.json:
        print(json.dumps(summary))
        return 0
    print(
        f"{args.library}: {len(summary['primitives'])} primitives from "
        f"{len(summary['demos'])} demos"
    )
    for p in summary["primitives"]:
        skills = ", ".join(f"{k} x{v}" for k, v in sorted(p["skills"].items()))
        grip = "".join("C" if g else "O" for g in p["grip"])
        dur = p["ranges"]["duration_s"]
        print(
            f"  #{p['id']:<4} {p['instances']:>3} instances  value {p['value']:.2f} "
            f"({p['updates']} updates)  {p['kind']:<11}  grip {grip}  "
            f"duration {dur[0]:.2f}-{dur[1]:.2f} s  "
            f"threshold {p['threshold']:.3f}  [{skills}]"
        )
    return 0
