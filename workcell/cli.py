"""The `workcell` command line: sessions, recordings, replay.

workcell session              run and record the headless scripted session (main job)
workcell replay FILE          re-run a recording from its input, report the deviation
workcell info FILE            summarize a recording
workcell export FILE --csv    recording samples to CSV
workcell import CSV... --out  CSV trajectories to recordings
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import asdict
from importlib.metadata import entry_points
from pathlib import Path

from workcell.exceptions import WorkcellError
from workcell.recording import RecordingError, load_recording
from workcell.recording.commands import add_recording_commands

DEFAULT_RECORDINGS = Path("recordings")


def _run_session(args: argparse.Namespace) -> int:
    from workcell.headless import run_headless_session

    result = run_headless_session(
        args.out,
        seed=args.seed,
        tremor_m=args.tremor_mm * 1e-3,
        operator=args.operator,
        duration_s=args.duration,
    )
    rtf = result.duration_s / max(result.wall_s, 1e-9)
    print(
        f"recorded {result.duration_s:.1f} s of simulation in {result.wall_s:.1f} s wall "
        f"(real-time factor {rtf:.2f}); grasped thread lifted {result.lifted_m * 1e3:.1f} mm"
    )
    if result.events:
        print(f"refused or clamped inputs: {result.events}")
    print(f"recording written to {result.path}")
    return 0


def _run_demo(args: argparse.Namespace) -> int:
    from workcell.demo import run_demos
    from workcell.tasks.library import TASKS
    from workcell.tasks.rehearsal import MAX_TAKES

    if args.list or args.task is None:
        for name, spec in TASKS.items():
            print(f"{name:14s} {spec.description}")
        return 0 if args.list else 2
    if args.task not in TASKS:
        print(
            f"error: unknown task '{args.task}'; `workcell demo --list` names them", file=sys.stderr
        )
        return 2
    takes = MAX_TAKES if args.takes is None else args.takes
    if takes < 1:
        print(f"error: --takes must be at least 1, got {takes}", file=sys.stderr)
        return 2
    seeds = list(range(args.seed, args.seed + args.n))
    done: list[object] = []
    bar = sys.stderr.isatty()  # a live progress bar for people; plain lines for logs

    def report(result: object) -> None:
        done.append(result)
        if bar:
            print("\r" + " " * 40 + "\r", end="", file=sys.stderr)
        print(result.summary(), flush=True)  # type: ignore[attr-defined]
        if bar:
            filled = "#" * round(20 * len(done) / len(seeds))
            print(f"[{filled:20s}] {len(done)}/{len(seeds)}", end="", file=sys.stderr, flush=True)

    if bar:
        print(f"[{'':20s}] 0/{len(seeds)}", end="", file=sys.stderr, flush=True)
    results = run_demos(
        args.task, seeds, args.out, workers=args.workers, max_takes=takes, on_result=report
    )
    if bar:
        print(file=sys.stderr)
    ok = sum(r.success for r in results)
    first = sum(r.success and not r.metrics.get("retakes") for r in results)
    print(
        f"{args.task}: {ok}/{len(results)} succeeded ({first} without a retake); "
        f"recordings in {args.out}"
    )
    return 0


def _run_replay(args: argparse.Namespace) -> int:
    from workcell.replay import replay_recording

    report = replay_recording(load_recording(args.file), allow_other_model=args.allow_other_model)
    if args.json:
        print(json.dumps({**asdict(report), "identical": report.identical}))
    else:
        print(
            f"replayed {report.duration_s:.2f} s ({report.samples_compared} samples): largest "
            f"deviation {report.max_position_error_m:.3g} m in tip position, "
            f"{report.max_quat_error:.3g} in orientation, {report.max_force_error_n:.3g} N in "
            f"force, {report.max_grip_error:.3g} in grip"
            + (" - identical" if report.identical else "")
        )
        if not report.engine_matches:
            print(
                f"recorded with MuJoCo {report.recorded_mujoco}, replayed with "
                f"{report.replayed_mujoco}: another engine need not reproduce it"
            )
        if not report.arithmetic_matches:
            print(
                f"recorded with arithmetic version {report.recorded_arithmetic}, replayed with "
                f"{report.replayed_arithmetic} (0: before it was made independent of the CPU, "
                "docs/workcell.md): it need not reproduce exactly"
            )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="workcell",
        description="Simulated surgical workcell: record, inspect and replay demonstrations.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    session = sub.add_parser(
        "session", help="run and record the headless scripted session (grasp and lift)"
    )
    session.add_argument(
        "--out", type=Path, default=DEFAULT_RECORDINGS, help="folder to write into"
    )
    session.add_argument("--seed", type=int, default=0, help="varies the path; seeds the tremor")
    session.add_argument("--tremor-mm", type=float, default=0.2, help="RMS tremor, millimetres")
    session.add_argument("--operator", default="scripted", help="operator name in the metadata")
    session.add_argument("--duration", type=float, default=None, help="seconds of simulation")
    session.set_defaults(func=_run_session)

    demo = sub.add_parser("demo", help="record scripted demonstrations of a task, one per seed")
    demo.add_argument("task", nargs="?", help="task name (see --list)")
    demo.add_argument("--list", action="store_true", help="name the tasks and exit")
    demo.add_argument("--n", type=int, default=1, help="how many demonstrations")
    demo.add_argument("--seed", type=int, default=0, help="first seed; seeds seed..seed+n-1")
    demo.add_argument("--out", type=Path, default=DEFAULT_RECORDINGS / "demos", help="folder")
    demo.add_argument("--workers", type=int, default=1, help="parallel processes")
    demo.add_argument(
        "--takes",
        type=int,
        default=None,
        help="takes of a checked stretch of phases at most, when its check fails (1: no "
        "retakes; default: MAX_TAKES of workcell/tasks/rehearsal.py, 6)",
    )
    demo.set_defaults(func=_run_demo)

    replay = sub.add_parser("replay", help="re-run a recording from its input; report deviation")
    replay.add_argument("file", help="a .mcap recording made by a session")
    replay.add_argument("--json", action="store_true", help="print one JSON object")
    replay.add_argument(
        "--allow-other-model", action="store_true", help="replay even if the model changed"
    )
    replay.set_defaults(func=_run_replay)

    add_recording_commands(sub)
    for entry in entry_points(group="workcell.commands"):  # learning and UI commands (ui/)
        entry.load()(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (WorkcellError, RecordingError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
