"""Helpers of the browser tests and bench/ui_stream.py: Debian's chromium through playwright,
with the flags measured in ../shared/notes/viser-browser-testing.md, and the maths to find a
world point on the page."""

from __future__ import annotations

import io
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--no-sandbox",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]
VIEWPORT = {"width": 1100, "height": 700}


def chromium_missing_reason() -> str | None:
    """Why browser tests cannot run here, or None. In CI (CI=true) a missing browser fails."""
    if CHROMIUM.exists():
        return None
    return f"{CHROMIUM} not found: apt-get install -y chromium (.ci/run does)"


@contextmanager
def browser() -> Iterator[Any]:
    """A headless chromium (playwright Browser) for one test module."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


def _children(pid: int) -> list[int]:
    kids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(entry.name))
    return kids


def renice_browser(nice: int) -> int:
    """Lower the CPU priority of the chromium processes this process started (every thread,
    and each process's autogroup: chromium raises some of its threads to nice -8 and puts its
    processes in sessions of their own). Returns how many processes were changed."""
    todo, changed = _children(os.getpid()), 0
    while todo:
        pid = todo.pop()
        todo += _children(pid)
        try:
            if "chrom" not in Path(f"/proc/{pid}/comm").read_text():
                continue
            for task in Path(f"/proc/{pid}/task").iterdir():
                os.setpriority(os.PRIO_PROCESS, int(task.name), nice)
            Path(f"/proc/{pid}/autogroup").write_text(str(nice))
            changed += 1
        except OSError:
            continue  # ended meanwhile, or not allowed: leave it
    return changed


def _truthy(value: Any) -> bool:
    """bool() that also takes arrays (non-empty is true)."""
    if value is None or value is False:
        return False
    return len(value) > 0 if hasattr(value, "__len__") else bool(value)


def wait_for(predicate: Any, timeout_s: float, what: str, poll_s: float = 0.05) -> Any:
    """Poll `predicate()` until truthy; its value, or AssertionError naming `what`."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if _truthy(value):
            return value
        time.sleep(poll_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def open_page(b: Any, app: Any, *, timeout_s: float = 30.0) -> tuple[Any, Any]:
    """A new page on the app, once viser has registered it; returns (page, client handle)."""
    before = set(app.clients)
    page = b.new_page(viewport=VIEWPORT)
    page.goto(app.url)
    new = wait_for(lambda: set(app.clients) - before, timeout_s, "the page to connect")
    return page, app.clients[min(new)]


def screenshot_rgb(page: Any) -> np.ndarray:
    """(H, W, 3) uint8 of the page as drawn."""
    from PIL import Image

    png = page.screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def project(client: Any, point_m: np.ndarray) -> tuple[float, float]:
    """Pixel (x, y) in the canvas of a world point, with the page's camera.

    viser's camera: wxyz world-from-camera in the OpenCV convention (x right, y down, z
    forward), vertical field of view `fov` in radians.
    """
    from workcell.workcell import quat_to_mat

    cam = client.camera
    rot = quat_to_mat(cam.wxyz)
    p = rot.T @ (np.asarray(point_m, dtype=float) - cam.position)
    h, w = cam.image_height, cam.image_width
    f = 0.5 * h / np.tan(0.5 * cam.fov)
    return (w / 2 + f * p[0] / p[2], h / 2 + f * p[1] / p[2])


def in_ci() -> bool:
    return os.environ.get("CI", "").lower() in ("1", "true", "yes")
