"""The browser UI in a real headless chromium (Debian's, through playwright): the scene renders,
Record/Stop writes recordings that follow the gizmos (moved from Python and by a mouse drag),
bad input is refused and reported in the page, a second page only watches, and a page closed
during a recording leaves a complete file. One server and one browser for the whole module."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.ui_browser import (
    browser,
    chromium_missing_reason,
    in_ci,
    open_page,
    project,
    screenshot_rgb,
    wait_for,
)
from workcell.recording import load_recording
from workcell.workcell import quat_to_mat

pytestmark = pytest.mark.slow

SCALE = 0.4  # default motion scale: tip metres per gizmo metre
PAGE_TIMEOUT_MS = 20_000


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    reason = chromium_missing_reason()
    if reason is not None:
        if in_ci():
            pytest.fail(reason)  # CI installs chromium (.ci/run): a missing one is a failure
        pytest.skip(reason)
    from ui.app.app import WorkcellApp

    app = WorkcellApp(tmp_path_factory.mktemp("ui_recordings"), port=0)
    app.start()
    yield app
    app.close()


@pytest.fixture(scope="module")
def chromium(app: Any) -> Iterator[Any]:
    with browser() as b:
        yield b


@pytest.fixture(scope="module")
def operator(app: Any, chromium: Any) -> tuple[Any, Any]:
    """The first page: it operates. (page, viser client handle)"""
    page, client = open_page(chromium, app)
    page.set_default_timeout(PAGE_TIMEOUT_MS)
    assert app.seat.holder == client.client_id
    return page, client


def record(page: Any, app: Any, task: str, who: str) -> None:
    boxes = page.get_by_role("textbox")  # the slider's value, task, operator
    assert boxes.nth(0).input_value() == "0.4"
    boxes.nth(1).fill(task)
    boxes.nth(2).fill(who)
    boxes.nth(2).press("Enter")
    time.sleep(0.3)  # text values reach the server before the click
    page.get_by_role("button", name="Record").click()
    wait_for(lambda: app.loop.frame.recording is not None, 10, "the recording to start")


def stop(page: Any, app: Any) -> Path:
    n = len(app.loop.recorder.saved)
    page.get_by_role("button", name="Stop").click()
    wait_for(lambda: len(app.loop.recorder.saved) > n, 10, "the recording to be saved")
    return app.loop.recorder.saved[-1].path


def sim_wait(app: Any, seconds: float) -> None:
    t_end = app.loop.workcell.time + seconds
    wait_for(lambda: app.loop.workcell.time >= t_end, 30 * seconds + 10, "simulated time")


def pixel(img: np.ndarray, xy: tuple[float, float], r: int = 2) -> np.ndarray:
    """Median colour (3,) of the (2r+1)^2 pixels around xy."""
    x, y = round(xy[0]), round(xy[1])
    patch = img[y - r : y + r + 1, x - r : x + r + 1].reshape(-1, 3)
    return np.median(patch, axis=0)


def test_page_renders_pad_instruments_and_thread(app: Any, operator: tuple[Any, Any]) -> None:
    page, client = operator
    wc = app.loop.workcell
    pad_front = np.array([0.0, -0.05, 0.0])  # on the pad, clear of gizmos and thread
    shaft = {
        arm: wc.data.geom_xpos[wc.model.geom(f"{arm}/shaft").id] + 0.0 for arm in ("left", "right")
    }
    thread_mid = wc.data.flexvert_xpos[60].copy()

    def pad_is_pink() -> np.ndarray | None:
        img = screenshot_rgb(page)
        r, g, b = pixel(img, project(client, pad_front)).astype(int)
        return img if (r > 150 and r - g > 50 and r - b > 40) else None

    img = wait_for(pad_is_pink, 40, "the pad to render pink", poll_s=0.5)
    background = pixel(img, (30, 680)).astype(int)  # floor, bottom-left corner
    assert background.max() < 90, f"floor {background}"
    pink = (img[..., 0].astype(int) - img[..., 1] > 50) & (img[..., 0] > 150)
    assert pink.mean() > 0.10, f"pad covers {pink.mean():.1%} of the page"
    for arm, point in shaft.items():
        rgb = pixel(img, project(client, point), r=1).astype(int)
        assert rgb.min() > 100 and rgb.max() - rgb.min() < 40, f"{arm} shaft pixel {rgb}"
    thread = pixel(img, project(client, thread_mid), r=1).astype(int)
    assert thread[2] - thread[0] > 60, f"thread pixel {thread}"
    assert app.frames_sent > 10


def test_record_follows_gizmo_moved_from_python(app: Any, operator: tuple[Any, Any]) -> None:
    page, _ = operator
    gizmo = app.gizmo("left")
    home = np.array(gizmo.position)
    tip0 = app.loop.frame.arms["left"].tip_m.copy()
    record(page, app, "probe", "pytest")
    sim_wait(app, 0.2)
    steps = [np.array([0.03, 0.0, 0.0]), np.array([0.03, 0.025, 0.0]), np.array([0.0, 0.0, 0.02])]
    marks = []
    for step in steps:
        gizmo.position = home + step
        sim_wait(app, 0.7)
        marks.append(app.loop.workcell.time)
    path = stop(page, app)
    rec = load_recording(path)
    assert (rec.metadata.task, rec.metadata.operator) == ("probe", "pytest")
    assert rec.samples is not None
    t = np.asarray(rec.samples.t)
    tip = np.asarray(rec.samples.field("left/tip_pos"))
    np.testing.assert_allclose(tip[0], tip0, atol=1e-3)
    for step, mark in zip(steps, marks, strict=True):
        k = int(np.searchsorted(t, mark - 0.05))
        np.testing.assert_allclose(tip[k] - tip0, SCALE * step, atol=1.5e-3)
    page.get_by_text(path.name, exact=True).wait_for()  # listed in the page
    gizmo.position = home
    sim_wait(app, 0.5)


def test_record_follows_a_mouse_drag_of_the_gizmo(app: Any, operator: tuple[Any, Any]) -> None:
    page, client = operator
    gizmo = app.gizmo("left")
    start = np.array(gizmo.position)
    axes = quat_to_mat(gizmo.wxyz)
    tip0 = app.loop.frame.arms["left"].tip_m.copy()
    record(page, app, "drag", "pytest")
    sim_wait(app, 0.2)
    # Projected after the recording has started, not before: run alone, this test projected
    # with the camera the page had not reported yet and grabbed beside the arrow (3 of 3 runs).
    # Up to three drags, each projecting with the camera as reported then, for a page that is
    # slow to draw on a loaded machine (one failure in a full run).
    for attempt in range(3):
        origin = np.array(project(client, start))
        ends = [np.array(project(client, start + 0.8 * 0.03 * axes[:, k])) for k in range(3)]
        k = int(np.argmax([np.linalg.norm(e - origin) for e in ends]))  # longest arrow on screen
        grab = origin + 0.8 * (ends[k] - origin)
        direction = (ends[k] - origin) / np.linalg.norm(ends[k] - origin)
        page.mouse.move(*grab)
        time.sleep(0.2)
        page.mouse.down()
        for s in range(1, 13):
            page.mouse.move(*(grab + direction * 6 * s))
            time.sleep(0.03)
        page.mouse.up()
        try:
            moved = wait_for(
                lambda: (
                    np.array(gizmo.position)
                    if np.linalg.norm(gizmo.position - start) > 5e-3
                    else None
                ),
                3,
                "the drag to move the gizmo",
            )
            break
        except AssertionError:
            if attempt == 2:
                raise
            time.sleep(1.0)
    sim_wait(app, 0.8)
    end = np.array(gizmo.position)
    path = stop(page, app)
    d = end - start
    print(f"drag {attempt + 1} moved the gizmo {np.round(d * 1e3, 2)} mm along axis {k}")
    assert np.linalg.norm(d) > 5e-3 and np.array_equal(end, moved)
    along = float(d @ axes[:, k])
    assert along > 0.8 * np.linalg.norm(d), f"drag moved {d} m, not along axis {k}"
    rec = load_recording(path)
    assert rec.samples is not None
    tip = np.asarray(rec.samples.field("left/tip_pos"))
    np.testing.assert_allclose(tip[-1] - tip0, SCALE * d, atol=1.5e-3)
    gizmo.position = start
    sim_wait(app, 0.5)


def test_nan_from_the_page_is_refused_reported_and_physics_runs_on(
    app: Any, operator: tuple[Any, Any]
) -> None:
    page, _ = operator
    gizmo = app.gizmo("right")
    good = np.array(gizmo.position)
    t0 = app.loop.workcell.time
    gizmo.position = (float("nan"), 0.0, 0.0)
    page.get_by_text("Input refused (right)").wait_for()
    sim_wait(app, 0.5)
    assert app.loop.workcell.time > t0 + 0.5
    np.testing.assert_array_equal(app.loop.sources["right"].pose[0], good)
    wait_for(lambda: np.array_equal(gizmo.position, good), 5, "the gizmo put back")
    gizmo.position = good + [5.0, 0.0, 0.0]  # far outside the stylus workspace: clamped
    page.get_by_text("Input clamped (right)").wait_for()
    gizmo.position = good


def test_gripper_from_keyboard_and_checkbox_closes_the_jaws(
    app: Any, operator: tuple[Any, Any]
) -> None:
    page, _ = operator
    page.mouse.click(300, 650)  # focus on the scene, not a text input
    page.keyboard.press("g")
    wait_for(lambda: app.loop.sources["left"].grip_closed, 5, "key G to close the left gripper")
    sim_wait(app, 0.5)
    assert app.loop.frame.arms["left"].grip_opening < 0.1
    box = page.get_by_label("Left gripper closed")
    wait_for(box.is_checked, 5, "the checkbox to show the closed gripper")
    box.uncheck()
    wait_for(lambda: not app.loop.sources["left"].grip_closed, 5, "the checkbox to open it")
    sim_wait(app, 0.5)
    assert app.loop.frame.arms["left"].grip_opening > 0.2


def test_second_page_only_watches_until_given_control(
    app: Any, chromium: Any, operator: tuple[Any, Any]
) -> None:
    page1, client1 = operator
    page2, client2 = open_page(chromium, app)
    page2.set_default_timeout(PAGE_TIMEOUT_MS)
    try:
        assert app.seat.holder == client1.client_id
        page2.get_by_text("Watching (view only)").wait_for()
        for name in ("Take control", "Record", "Reset scene", "Release control"):
            assert page2.get_by_role("button", name=name).is_disabled(), name
        # a drag where the operator's gizmo is does nothing on the watching page
        gizmo = app.gizmo("left")
        before = np.array(gizmo.position)
        xy = np.array(project(client2, before + 0.024 * quat_to_mat(gizmo.wxyz)[:, 0]))
        page2.mouse.move(*xy)
        page2.mouse.down()
        page2.mouse.move(*(xy + [40, 40]), steps=3)
        page2.mouse.up()
        time.sleep(0.5)
        np.testing.assert_array_equal(gizmo.position, before)
        np.testing.assert_array_equal(app.loop.sources["left"].pose[0], before)
        # forged events from the watching page (its controls are disabled) change nothing either
        app.record(client2.client_id, "forged", "x")
        app.set_buttons(client2.client_id, "left", grip=True, clutch=True)
        app.reset(client2.client_id)
        assert not app.loop.recorder.active
        assert not app.loop.sources["left"].grip_closed and not app.loop.sources["left"].clutch
        # the operator releases, the watcher takes control
        page1.get_by_role("button", name="Release control").click()
        wait_for(lambda: app.seat.holder is None, 5, "the seat to be free")
        take = page2.get_by_role("button", name="Take control")
        wait_for(take.is_enabled, 5, "Take control to be enabled")
        take.click()
        wait_for(lambda: app.seat.holder == client2.client_id, 5, "page 2 to operate")
        page1.get_by_text("Watching (view only)").wait_for()
        assert page1.get_by_role("button", name="Record").is_disabled()
        assert app.gizmo("left") is not None  # the gizmos moved to page 2
        page2.get_by_role("button", name="Release control").click()
        wait_for(lambda: app.seat.holder is None, 5, "page 2 to release")
        page1.get_by_role("button", name="Take control").click()
        wait_for(lambda: app.seat.holder == client1.client_id, 5, "page 1 to operate again")
    finally:
        page2.close()


def test_page_closed_during_recording_leaves_a_complete_file(
    app: Any, chromium: Any, operator: tuple[Any, Any]
) -> None:
    page1, client1 = operator
    record(page1, app, "orphan", "pytest")
    sim_wait(app, 0.3)
    page1.close()
    wait_for(lambda: client1.client_id not in app.clients, 15, "the page to disconnect")
    t_closed = app.loop.workcell.time
    sim_wait(app, 0.5)
    assert app.loop.frame.recording is not None  # the recording went on
    page3, _ = open_page(chromium, app)
    page3.set_default_timeout(PAGE_TIMEOUT_MS)
    page3.get_by_text("You are the operator").wait_for()  # the free seat goes to the new page
    page3.get_by_text("recording orphan by pytest", exact=False).wait_for()
    path = stop(page3, app)
    rec = load_recording(path)  # complete: loads without recovery
    assert not rec.recovered
    assert rec.samples is not None
    t = np.asarray(rec.samples.t)
    assert t[-1] > t_closed + 0.5
    np.testing.assert_allclose(np.diff(t), 0.002, atol=1e-9)  # no gap at the disconnect
    page3.close()
