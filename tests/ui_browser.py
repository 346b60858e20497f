"""Helpers of the browser tests and bench/ui_stream.py: Debian's chromium through playwright,
with the flags measured in ../shared/notes/viser-browser-testing.md, and the maths to find a
world point on the page."""

from __future__ import annotations

import io
import os
import tempfile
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
def browser(*, nice: int = 0) -> Iterator[Any]:
    """A headless chromium (playwright Browser); `nice` > 0 runs it at a lower CPU priority."""
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        executable = CHROMIUM
        if nice > 0:
            executable = Path(tmp) / "chromium-nice"
            executable.write_text(f'#!/bin/sh\nexec nice -n {int(nice)} {CHROMIUM} "$@"\n')
            executable.chmod(0o755)
        b = pw.chromium.launch(executable_path=str(executable), headless=True, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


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
