"""`workcell recognize FILE --library LIB [--json]` and `workcell recognize --learn FILE...`.

The hierarchical model (docs/learning-recognition.md) lives beside the library, `LIB.hmm.npz`
for `LIB.json`. `--learn` updates the library and the model with each recording (a directory
stands for its *.mcap files, sorted) under the library's lock, as `workcell learn` does
(`ui.learn_command.learn_recordings`), and prints the model's changes; a recording the library
learned with `workcell learn --library-only` is only added to the model.
Without `--learn`, one recording is recognized (its labels are never read) and the command
prints the primitive sequence, the skill ranking and the time the skill became unambiguous.

`--json` prints the contract that scripts rely on:
    {"primitives": [{"name": p, "start_s": t0, "end_s": t1}, ...],
     "skills": [{"name": k, "probability": q}, ...], "unambiguous_at_s": t_or_null}
primitives in order of their start (both arms), skills best first, times in seconds of the
recording's clock.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from learning.exceptions import LearningError
from learning.hmm import store
from learning.hmm.recognize import recognize
from ui.learn_command import demonstration, learn_recordings, recording_paths
from workcell.recording import RecordingError

EXIT_ERROR = 2


def add_recognize_command(
    subparsers: argparse._SubParsersAction[argparse.ArgumentParser],
) -> None:
    """Register `workcell recognize`."""
    p = subparsers.add_parser(
        "recognize", help="recognize primitives and skill of a recording (or --learn)"
    )
    p.add_argument("inputs", type=Path, nargs="+", help=".mcap recording (--learn: or dirs)")
    p.add_argument("--library", type=Path, required=True, help="library file (JSON)")
    p.add_argument("--learn", action="store_true", help="update library and model instead")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_recognize)


def _learn(args: argparse.Namespace) -> int:
    result = learn_recordings(args.library, recording_paths(args.inputs))
    model = result.model
    assert model is not None  # with_model=True
    if args.json:
        print(
            json.dumps(
                {
                    "learned": result.learned,
                    "skipped": result.skipped,
                    "changes": [vars(c) for c in result.model_changes],
                    "skills": model.skills,
                    "characters": len(model.characters),
                }
            )
        )
        return 0
    for name in result.skipped:
        print(f"skipped {name}: already in the model")
    for c in result.model_changes:
        print(f"{c.demo}: {c.kind} {c.subject}: {c.reason}")
    print(
        f"learned {len(result.learned)} demos: {len(model.characters)} character HMMs, "
        f"{len(model.skills)} skills ({', '.join(model.skills)}) in "
        f"{store.model_path(args.library)}"
    )
    return 0


def _recognize(args: argparse.Namespace) -> int:
    if len(args.inputs) != 1:
        raise LearningError(f"recognize takes one recording, got {len(args.inputs)}")
    path = store.model_path(args.library)
    if not path.exists():
        raise LearningError(
            f"{path}: no hierarchical model beside {args.library}; build it with "
            f"`workcell recognize --learn RECORDINGS --library {args.library}`"
        )
    model = store.load(path)
    if not model.skills:
        raise LearningError(f"{path}: the model has learned no demonstration")
    result = recognize(model, demonstration(args.inputs[0]))
    if args.json:
        print(json.dumps(result.to_json()))
        return 0
    print(f"{args.inputs[0]}: {len(result.primitives)} primitives")
    for p in result.primitives:
        print(f"  {p.start_s:7.2f} - {p.end_s:7.2f} s  {p.arm:6s} {p.name}")
    print("skills:")
    for k, q in result.skills:
        print(f"  {k:16s} {q:.3f}")
    words = ", ".join(f"{k} {q:.3f}" for k, q in result.word_skills)
    print(f"word models (forward filters): {words}")
    when = result.unambiguous_at_s
    best = result.skills[0][0]
    print("unambiguous: never" if when is None else f"unambiguous at {when:.2f} s: {best}")
    return 0


def run_recognize(args: argparse.Namespace) -> int:
    """Handler of `workcell recognize`; returns the exit code."""
    try:
        return _learn(args) if args.learn else _recognize(args)
    except (LearningError, RecordingError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_ERROR
