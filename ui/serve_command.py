"""`workcell serve`: the browser UI (ui/app/), on 127.0.0.1:8080 unless told otherwise."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path

from ui.app.exceptions import RemoteBindError
from ui.app.safety import DEFAULT_HOST, check_bind

DEFAULT_PORT = 8080
DEFAULT_RECORDINGS = Path("recordings")
EXIT_ERROR = 2


def add_serve_command(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register `workcell serve`."""
    parser = subparsers.add_parser("serve", help="teleoperate and record in the browser (viser)")
    parser.add_argument("--host", default=DEFAULT_HOST, help="address to listen on")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help="port (0: any free one)")
    parser.add_argument(
        "--recordings", type=Path, default=DEFAULT_RECORDINGS, help="folder for recordings"
    )
    parser.add_argument(
        "--allow-remote",
        action="store_true",
        help="allow a non-loopback --host (viser has no authentication)",
    )
    parser.set_defaults(func=run_serve)


def run_serve(args: argparse.Namespace) -> int:
    """Handler of `workcell serve`: serve until Ctrl-C or SIGTERM, then save and stop."""
    try:
        warning = check_bind(args.host, allow_remote=args.allow_remote)
    except RemoteBindError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_ERROR
    if warning:
        print(warning, file=sys.stderr, flush=True)
    from ui.app.app import WorkcellApp

    app = WorkcellApp(args.recordings, host=args.host, port=args.port)
    app.start()
    print(f"workcell UI at {app.url} (recordings go to {args.recordings}/); Ctrl-C stops",
          flush=True)  # fmt: skip
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        done.wait()
    except KeyboardInterrupt:
        pass
    app.close()  # a recording in progress is closed and saved
    for rec in app.loop.recorder.saved:
        print(f"recorded {rec.path} ({rec.duration_s:.1f} s)")
    return 0
