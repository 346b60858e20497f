"""Streaming of `workcell serve` to one headless browser: scene frames per second the page
receives, and the simulation's real-time factor meanwhile.

The app runs in a child process of its own (as `workcell serve` would), so the harness (playwright
and the decoding of what the page receives) does not share its interpreter. Phases (each prints
as it ends; one line of JSON closes the run):
- baseline: the app with no page (physics + drawing thread, nobody to send to);
- resting: one chromium page (Debian's, software WebGL), the scene at rest;
- moving: the same page while both gizmos circle (2 cm radius, 0.5 Hz), so every frame changes.
"received" counts the scene frames the app sent to the page during the phase, each decoded from
what the page received (viser drops unchanged values and stale poses, so a slow page gets fewer,
newer frames); "animation" counts the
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
from collections import Counter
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
    """What the page receives: per websocket message, the server's send time (viser stamps
    each with its perf_counter, the app's clock) and the drawn nodes it updates.

    Frames are counted by when the app sent them, so a page that is handed its messages late
    (playwright delivers them in bursts when chromium is starved) is not credited with bursts;
    everything sent is received by the end of the run (the harness drains before counting)."""

    def __init__(self) -> None:
        self.messages: list[tuple[float, set[str]]] = []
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
        self.bytes += len(raw)
        names = {m.get("name") or "" for m in inner["messages"]}
        self.messages.append(
            (float(inner["timestampSec"]), {n for n in names if n.startswith("/workcell/")})
        )

    def rates(self, window_s: tuple[float, float]) -> tuple[float, float]:
        """(scene frames, websocket messages) per second sent within the window and received.

        A frame is counted once even when viser splits it over two messages: by the drawn node
        updated most often (a moving shaft changes in every frame)."""
        t0, t1 = window_s
        inside = [names for t, names in self.messages if t0 <= t < t1]
        per_node = Counter(name for names in inside for name in names)
        return max(per_node.values(), default=0) / (t1 - t0), len(inside) / (t1 - t0)


ANIMATION_JS = (
    "window.__animationFrames = 0;"
    " (function f() { window.__animationFrames++; requestAnimationFrame(f); })();"
)


def measure(app: App, page: Any, seconds: float) -> dict:
    """Rates over `seconds` of wall time (page events are handled while playwright waits)."""
    js = "[performance.now(), window.__animationFrames]"
    p0 = page.evaluate(js) if page is not None else [0.0, 0]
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
    p1 = page.evaluate(js) if page is not None else [1.0, 0]
    app_wall = s1["wall_s"] - s0["wall_s"]
    return {
        "window_s": (s0["wall_s"], s1["wall_s"]),
        "animation_hz": (p1[1] - p0[1]) / max((p1[0] - p0[0]) / 1000.0, 1e-9),
        "sent_hz": (s1["sent"] - s0["sent"]) / app_wall,
        "rtf": (s1["sim_s"] - s0["sim_s"]) / app_wall,
        "rtf_min_1s": float(min(rtfs[2:] or rtfs)),
        "app_cpu": (s1["cpu_s"] - s0["cpu_s"]) / app_wall,
        "received_hz": 0.0,
        "messages_hz": 0.0,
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
        base = measure(app, None, BASELINE_S)
        show("baseline", base)
        counter = FrameCounter()
        with browser() as b:
            page = b.new_page(viewport=VIEWPORT)
            page.on("websocket", lambda ws: ws.on("framereceived", counter))
            page.add_init_script(ANIMATION_JS)
            t0 = time.perf_counter()
            page.goto(app.url)
            while app.stats()["operator"] is None:
                page.wait_for_timeout(100)
            page.wait_for_timeout(3000)  # first frames rendered
            print(f"page connected and drawing after {time.perf_counter() - t0:.1f} s")
            if args.browser_nice:
                n = renice_browser(args.browser_nice)
                print(f"chromium: {n} processes set to nice {args.browser_nice}")
            resting = measure(app, page, PHASE_S)
            app.send("move")
            moving = measure(app, page, PHASE_S)
            app.send("rest")
            page.wait_for_timeout(3000)  # the page receives what was sent
            for phase in (resting, moving):
                phase["received_hz"], phase["messages_hz"] = counter.rates(phase["window_s"])
            show("resting", resting)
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
