"""Streaming of `workcell serve` to one headless browser: scene frames per second the page
receives, and the simulation's real-time factor meanwhile.

The app runs in a child process of its own (as `workcell serve` would), so the harness (playwright
and the decoding of what the page receives) does not share its interpreter. Phases (each prints
as it ends; one line of JSON closes the run):
- baseline: the app with no page (physics + drawing thread, nobody to send to);
- resting: one chromium page (Debian's, software WebGL), the scene at rest;
- moving: the same page while both gizmos circle (2 cm radius, 0.5 Hz), so every frame changes.
"received" counts websocket messages that carry updates of the drawn scene (viser drops
unchanged values and stale poses, so this is what reaches the page); "animation" counts the
page's requestAnimationFrame callbacks (an upper bound of what it draws). The bar: >= 30 Hz
received while the real-time factor stays >= 0.95.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import zstandard

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

PHASE_S = 10.0  # wall seconds per phase with the page
BASELINE_S = 5.0
BAR_HZ = 30.0
BAR_RTF = 0.95
CIRCLE_M = 0.02
CIRCLE_HZ = 0.5


# -- the child: the app, answering "stats", "move", "rest", "quit" on stdin ---------------------
def child() -> None:
    from ui.app.app import WorkcellApp

    with tempfile.TemporaryDirectory() as tmp:
        app = WorkcellApp(Path(tmp), port=0)
        app.start()
        print(json.dumps({"url": app.url}), flush=True)
        moving = threading.Event()
        threading.Thread(target=_circle, args=(app, moving), daemon=True).start()
        for line in sys.stdin:
            command = line.strip()
            if command == "stats":
                stats = {
                    "sim_s": app.loop.workcell.time,
                    "rtf": app.loop.rtf,
                    "sent": app.frames_sent,
                    "cpu_s": time.process_time(),
                    "wall_s": time.perf_counter(),
                    "operator": app.seat.holder,
                }
                print(json.dumps(stats), flush=True)
            elif command == "move":
                moving.set()
            elif command == "rest":
                moving.clear()
            elif command == "quit":
                break
        app.close()


def _circle(app: Any, moving: threading.Event) -> None:
    homes: dict[str, np.ndarray] = {}
    t0 = time.perf_counter()
    while True:
        moving.wait()
        phase = 2 * np.pi * CIRCLE_HZ * (time.perf_counter() - t0)
        for sign, arm in ((1, "left"), (-1, "right")):
            gizmo = app.gizmo(arm)
            if gizmo is None:
                continue
            home = homes.setdefault(arm, np.array(gizmo.position))
            gizmo.position = home + CIRCLE_M * np.array(
                [sign * (np.cos(phase) - 1), np.sin(phase), 0.0]
            )
        time.sleep(0.02)


class App:
    """The child process, seen from the harness."""

    def __init__(self) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, __file__, "--child"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            cwd=ROOT,
            # its own session, as `workcell serve` started from a terminal is: with autogroup
            # scheduling the app and the browser then compete as two programs, not as one
            start_new_session=True,
        )
        self.url = self._read()["url"]

    def _read(self) -> dict:
        assert self.proc.stdout is not None
        while True:
            line = self.proc.stdout.readline()
            if not line:
                raise RuntimeError("the app process ended")
            if line.startswith("{"):
                return json.loads(line)

    def send(self, command: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def stats(self) -> dict:
        self.send("stats")
        return self._read()

    def close(self) -> None:
        self.send("quit")
        self.proc.wait(timeout=30)


# -- the harness ------------------------------------------------------------------------------
class FrameCounter:
    """Counts websocket messages from the server that carry updates of the drawn scene."""

    def __init__(self) -> None:
        self.scene_frames = 0
        self.messages = 0
        self.bytes = 0
        self._zstd = zstandard.ZstdDecompressor()

    def __call__(self, payload: Any) -> None:
        if isinstance(payload, str):
            return
        raw = bytes(payload)
        size, packed = int.from_bytes(raw[0:8], "little"), int.from_bytes(raw[8:16], "little")
        inner = msgspec.msgpack.decode(
            self._zstd.decompress(raw[16 : 16 + packed], max_output_size=size)
        )
        names = [m.get("name") or "" for m in inner["messages"]]
        self.messages += 1
        self.bytes += len(raw)
        if any(n.startswith("/workcell/") for n in names):
            self.scene_frames += 1


def measure(app: App, page: Any, counter: FrameCounter, seconds: float) -> dict:
    """Rates over `seconds` of wall time (page events are handled while playwright waits)."""
    f0, m0 = counter.scene_frames, counter.messages
    a0 = page.evaluate("window.__animationFrames") if page is not None else 0
    s0 = app.stats()
    t0 = time.perf_counter()
    rtfs = []
    while time.perf_counter() - t0 < seconds:
        if page is not None:
            page.wait_for_timeout(500)
        else:
            time.sleep(0.5)
        rtfs.append(app.stats()["rtf"])
    s1 = app.stats()
    wall = time.perf_counter() - t0
    a1 = page.evaluate("window.__animationFrames") if page is not None else 0
    app_wall = s1["wall_s"] - s0["wall_s"]
    return {
        "received_hz": (counter.scene_frames - f0) / wall,
        "messages_hz": (counter.messages - m0) / wall,
        "animation_hz": (a1 - a0) / wall,
        "sent_hz": (s1["sent"] - s0["sent"]) / app_wall,
        "rtf": (s1["sim_s"] - s0["sim_s"]) / app_wall,
        "rtf_min_1s": float(min(rtfs[2:] or rtfs)),
        "app_cpu": (s1["cpu_s"] - s0["cpu_s"]) / app_wall,
    }


def show(name: str, r: dict) -> None:
    print(
        f"{name:9s} received {r['received_hz']:5.1f} Hz (websocket messages {r['messages_hz']:5.1f}"
        f" Hz), page animation {r['animation_hz']:5.1f} Hz, sent {r['sent_hz']:5.1f} Hz, "
        f"real-time factor {r['rtf']:.3f} (lowest 1 s window {r['rtf_min_1s']:.2f}), "
        f"app process {r['app_cpu']:.2f} cores",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--browser-nice",
        type=int,
        default=0,
        help="set chromium's processes (all threads, their autogroups) to this nice level",
    )
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child()
        return
    from tests.ui_browser import VIEWPORT, browser, renice_browser

    load0 = os.getloadavg()[0]
    print(f"load average before: {load0:.2f} on {os.cpu_count()} cores; chromium nice "
          f"{args.browser_nice}", flush=True)  # fmt: skip
    app = App()
    try:
        time.sleep(1.0)
        base = measure(app, None, FrameCounter(), BASELINE_S)
        show("baseline", base)
        counter = FrameCounter()
        with browser() as b:
            page = b.new_page(viewport=VIEWPORT)
            page.on("websocket", lambda ws: ws.on("framereceived", counter))
            page.add_init_script(
                "window.__animationFrames = 0; (function f() { window.__animationFrames++;"
                " requestAnimationFrame(f); })();"
            )
            t0 = time.perf_counter()
            page.goto(app.url)
            while app.stats()["operator"] is None:
                page.wait_for_timeout(100)
            page.wait_for_timeout(3000)  # first frames rendered
            print(f"page connected and drawing after {time.perf_counter() - t0:.1f} s")
            if args.browser_nice:
                n = renice_browser(args.browser_nice)
                print(f"chromium: {n} processes set to nice {args.browser_nice}")
            resting = measure(app, page, counter, PHASE_S)
            show("resting", resting)
            app.send("move")
            moving = measure(app, page, counter, PHASE_S)
            app.send("rest")
            show("moving", moving)
            kib_s = counter.bytes / 1024 / (time.perf_counter() - t0)
    finally:
        app.close()
    worst = min(resting["received_hz"], moving["received_hz"])
    worst_rtf = min(resting["rtf"], moving["rtf"])
    ok = worst >= BAR_HZ and worst_rtf >= BAR_RTF
    print(
        f"bar (>= {BAR_HZ:.0f} Hz received while RTF >= {BAR_RTF}): "
        f"{'met' if ok else 'NOT met'}; received {worst:.1f} Hz, RTF {worst_rtf:.3f}; "
        f"RTF with a page / without: {worst_rtf / base['rtf']:.3f}"
    )
    print(
        json.dumps(
            {
                "baseline_rtf": round(base["rtf"], 3),
                "baseline_sent_hz": round(base["sent_hz"], 1),
                "baseline_app_cores": round(base["app_cpu"], 2),
                "resting_received_hz": round(resting["received_hz"], 1),
                "resting_animation_hz": round(resting["animation_hz"], 1),
                "resting_rtf": round(resting["rtf"], 3),
                "moving_received_hz": round(moving["received_hz"], 1),
                "moving_animation_hz": round(moving["animation_hz"], 1),
                "moving_sent_hz": round(moving["sent_hz"], 1),
                "moving_rtf": round(moving["rtf"], 3),
                "moving_rtf_min_1s": round(moving["rtf_min_1s"], 3),
                "moving_app_cores": round(moving["app_cpu"], 2),
                "stream_kib_per_s": round(kib_s, 1),
                "bar_met": ok,
                "browser_nice": args.browser_nice,
                "load_average_1min_before": round(load0, 2),
                "load_average_1min_after": round(os.getloadavg()[0], 2),
            }
        )
    )


if __name__ == "__main__":
    main()
