"""The `workcell info`, `workcell export` and `workcell import` commands.

The main CLI calls :func:`add_recording_commands`; this module also runs on its own:
``python -m workcell.recording.commands info FILE``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from workcell.recording.channels import ARMS
from workcell.recording.csv_io import export_csv, import_csv_to_recording
from workcell.recording.exceptions import RecordingError
from workcell.recording.reader import load_recording
from workcell.recording.summary import RecordingSummary, summarize

EXIT_OK = 0
EXIT_BAD_FILE = 2  # a RecordingError: bad, truncated or newer file, bad CSV


def add_recording_commands(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Registers ``info``, ``export`` and ``import``; each sets ``func(args) -> exit code``."""
    info = subparsers.add_parser("info", help="summarize a recording file")
    info.add_argument("file", help="a .mcap recording")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.add_argument(
        "--recover",
        action="store_true",
        help="read the readable part of a file whose writer was killed",
    )
    info.set_defaults(func=run_info)

    export = subparsers.add_parser("export", help="write a recording's samples as CSV")
    export.add_argument("file", help="a .mcap recording")
    export.add_argument("--csv", required=True, metavar="OUT", help="CSV file to write")
    export.add_argument("--recover", action="store_true", help="export the readable part")
    export.set_defaults(func=run_export)

    imp = subparsers.add_parser("import", help="convert trajectory CSVs into recordings")
    imp.add_argument("csv", nargs="+", help="CSV files (two-arm or single-arm header)")
    imp.add_argument("--out", required=True, metavar="DIR", help="directory for <stem>.mcap")
    imp.add_argument("--task", default="", help="task name stored in the metadata")
    imp.add_argument("--arm", choices=ARMS, default="left", help="arm of a single-arm CSV")
    imp.add_argument("--operator", default="", help="operator stored in the metadata")
    imp.add_argument("--force", action="store_true", help="overwrite existing recordings")
    imp.set_defaults(func=run_import)


def run_info(args: argparse.Namespace) -> int:
    """Prints the summary of ``args.file`` (as JSON with ``args.json``)."""
    try:
        summary = summarize(load_recording(args.file, recover=args.recover))
    except RecordingError as exc:
        return _fail(exc)
    if args.json:
        print(json.dumps(summary.to_json()))
    else:
        print(format_summary(summary))
    return EXIT_OK


def run_export(args: argparse.Namespace) -> int:
    """Writes the ``samples`` channel of ``args.file`` to ``args.csv``."""
    try:
        print(export_csv(load_recording(args.file, recover=args.recover), args.csv))
    except RecordingError as exc:
        return _fail(exc)
    return EXIT_OK


def run_import(args: argparse.Namespace) -> int:
    """Converts each CSV to ``args.out/<stem>.mcap``; goes on past a bad file, then returns 2."""
    status = EXIT_OK
    for csv_path in args.csv:
        try:
            path = import_csv_to_recording(
                csv_path,
                args.out,
                task=args.task,
                arm=args.arm,
                operator=args.operator,
                overwrite=args.force,
            )
        except RecordingError as exc:
            status = _fail(exc)
            continue
        print(path)
    return status


def format_summary(summary: RecordingSummary) -> str:
    """Returns the human-readable `workcell info` text."""

    def optional(value: float | None, unit: str) -> str:
        return "n/a" if value is None else f"{value:.4f} {unit}"

    lines = [
        f"file:       {summary.path} ({summary.file_bytes / 1e6:.2f} MB)",
        f"task:       {summary.task or '-'}",
        f"operator:   {summary.operator or '-'}",
        f"seed:       {summary.seed if summary.seed is not None else '-'}",
        f"created:    {summary.created_utc or '-'}",
        f"source:     {summary.source or '-'}",
        f"format:     {summary.format_version}",
        f"model:      {summary.model_sha256 or '-'}",
        f"engine:     {'MuJoCo ' + summary.mujoco_version if summary.mujoco_version else '-'}"
        f", arithmetic {summary.arithmetic_version}",
        f"duration:   {summary.duration_s:.3f} s",
    ]
    if summary.recovered:
        lines.append(f"recovered:  yes ({summary.recovery_problem})")
    lines.append("channels:")
    for channel in summary.channels:
        lines.append(
            f"  {channel.name:<8} {channel.rows:>8} rows  {channel.rate_hz:g} Hz  "
            f"{channel.duration_s:.3f} s"
        )
        lines.append(f"           present: {', '.join(channel.present_fields) or 'none'}")
    keys = f" ({', '.join(summary.label_keys)})" if summary.label_keys else ""
    lines.append(f"labels:     {summary.label_count}{keys}")
    for arm in summary.arms:
        lines.append(
            f"{arm.arm + ':':<11} path {optional(arm.path_length_m, 'm')}, "
            f"max |force| {optional(arm.max_force_n, 'N')}"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the recording commands alone, as ``python -m workcell.recording.commands``."""
    parser = argparse.ArgumentParser(prog="workcell", description=__doc__)
    subparsers = parser.add_subparsers(dest="command", required=True)
    add_recording_commands(subparsers)
    args = parser.parse_args(argv)
    return int(args.func(args))


def _fail(exc: RecordingError) -> int:
    print(f"error: {exc}", file=sys.stderr)
    return EXIT_BAD_FILE


if __name__ == "__main__":
    sys.exit(main())
