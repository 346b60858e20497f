"""Streaming of `workcell serve` to one headless browser: scene frames per second the page
receives, and the simulation's real-time factor meanwhile.

Phases (each prints as it ends; one line of JSON closes the run):
- baseline: the server with no page (physics + drawing thread, nobody to send to);
- resting: one chromium page (Debian's, software WebGL), the scene at rest;
- moving: the same page while both gizmos circle (2 cm radius, 0.5 Hz), so every frame changes.
"received" counts websocket messages that carry scene updates (viser drops unchanged values and
stale poses, so this is what reaches the page); "animation" counts the page's
requestAnimationFrame callbacks (an upper bound of what it draws). The bar: >= 30 Hz received
while the real-time factor stays >= 0.95.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import zstandard

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.ui_browser import browser  # noqa: E402
from ui.app.app import WorkcellApp  # noqa: E402

PHASE_S = 10.0  # wall seconds per phase with the page
BASELINE_S = 5.0
BAR_HZ = 30.0
BAR_RTF = 0.95
CIRCLE_M = 0.02
CIRCLE_HZ = 0.5


class FrameCounter:
    """Counts websocket messages from the server that carry scene-node updates."""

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


def measure(app: WorkcellApp, page: Any, counter: FrameCounter, seconds: float) -> dict:
    """Rates over `seconds` of wall time (page events are handled while playwright waits)."""
    f0, s0, m0 = counter.scene_frames, app.frames_sent, counter.messages
    a0 = page.evaluate("window.__animationFrames") if page is not None else 0
    sim0, wall0, cpu0 = app.loop.workcell.time, time.perf_counter(), time.process_time()
    rtfs = []
    while time.perf_counter() - wall0 < seconds:
        if page is not None:
            page.wait_for_timeout(250)
        else:
            time.sleep(0.25)
        rtfs.append(app.loop.rtf)
    wall = time.perf_counter() - wall0
    a1 = page.evaluate("window.__animationFrames") if page is not None else 0
    return {
        "received_hz": (counter.scene_frames - f0) / wall,
        "messages_hz": (counter.messages - m0) / wall,
        "animation_hz": (a1 - a0) / wall,
        "sent_hz": (app.frames_sent - s0) / wall,
        "rtf": (app.loop.workcell.time - sim0) / wall,
        "rtf_min_1s": float(min(rtfs[4:] or rtfs)),
        "server_cpu": (time.process_time() - cpu0) / wall,
    }


def circle(app: WorkcellApp, stop: threading.Event) -> None:
    homes = {arm: np.array(app.gizmo(arm).position) for arm in ("left", "right")}  # type: ignore[union-attr]
    t0 = time.perf_counter()
    while not stop.is_set():
        phase = 2 * np.pi * CIRCLE_HZ * (time.perf_counter() - t0)
        for sign, arm in ((1, "left"), (-1, "right")):
            gizmo = app.gizmo(arm)
            if gizmo is not None:
                offset = CIRCLE_M * np.array([sign * np.cos(phase) - sign, np.sin(phase), 0.0])
                gizmo.position = homes[arm] + offset
        time.sleep(0.01)


def show(name: str, r: dict) -> None:
    print(
        f"{name:9s} received {r['received_hz']:5.1f} Hz (websocket messages {r['messages_hz']:5.1f}"
        f" Hz), page animation {r['animation_hz']:5.1f} Hz, sent {r['sent_hz']:5.1f} Hz, "
        f"real-time factor {r['rtf']:.3f} (lowest 1 s window {r['rtf_min_1s']:.2f}), "
        f"server process {r['server_cpu']:.2f} cores",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--browser-nice", type=int, default=0, help="run chromium at this nice level (0: as is)"
    )
    args = parser.parse_args()
    load0 = os.getloadavg()[0]
    print(f"load average before: {load0:.2f} on {os.cpu_count()} cores; chromium nice "
          f"{args.browser_nice}", flush=True)  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        app = WorkcellApp(Path(tmp), port=0)
        app.start()
        try:
            time.sleep(1.0)
            base = measure(app, None, FrameCounter(), BASELINE_S)
            show("baseline", base)
            counter = FrameCounter()
            with browser(nice=args.browser_nice) as b:
                page = b.new_page(viewport={"width": 1100, "height": 700})
                page.on("websocket", lambda ws: ws.on("framereceived", counter))
                page.add_init_script(
                    "window.__animationFrames = 0; (function f() { window.__animationFrames++;"
                    " requestAnimationFrame(f); })();"
                )
                t0 = time.perf_counter()
                page.goto(app.url)
                page.wait_for_function("window.__animationFrames > 0")
                while app.seat.holder is None:
                    page.wait_for_timeout(100)
                page.wait_for_timeout(3000)  # first frames rendered
                print(f"page connected and drawing after {time.perf_counter() - t0:.1f} s")
                resting = measure(app, page, counter, PHASE_S)
                show("resting", resting)
                stop = threading.Event()
                mover = threading.Thread(target=circle, args=(app, stop), daemon=True)
                mover.start()
                moving = measure(app, page, counter, PHASE_S)
                stop.set()
                mover.join()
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
                "resting_received_hz": round(resting["received_hz"], 1),
                "resting_animation_hz": round(resting["animation_hz"], 1),
                "resting_rtf": round(resting["rtf"], 3),
                "moving_received_hz": round(moving["received_hz"], 1),
                "moving_animation_hz": round(moving["animation_hz"], 1),
                "moving_sent_hz": round(moving["sent_hz"], 1),
                "moving_rtf": round(moving["rtf"], 3),
                "moving_rtf_min_1s": round(moving["rtf_min_1s"], 3),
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
