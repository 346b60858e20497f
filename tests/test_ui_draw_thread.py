"""The drawing thread of the browser app survives viser's wake-up race (`WorkcellApp._stream`):
viser's message buffer can raise "deque mutated during iteration" from `Event.set` after the
message is buffered, and a page opened later must still be drawn to. The race itself cannot
be timed from a test, so the real drawer is made to raise it on the first frames."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from ui.app.app import VISER_WAKE_RACE, WorkcellApp


def _wait(condition: Any, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def test_drawing_goes_on_after_viser_raises_its_wake_up_race(tmp_path: Path) -> None:
    app = WorkcellApp(tmp_path, port=0)
    draw = app.drawer.draw
    raised = []

    def racing_draw(frame: Any) -> None:
        if len(raised) < 3:  # the first three frames hit the race, after being buffered
            draw(frame)
            raised.append(frame)
            raise RuntimeError(VISER_WAKE_RACE)
        draw(frame)

    app.drawer.draw = racing_draw  # type: ignore[method-assign]
    app.start()
    try:
        _wait(lambda: app.frames_sent >= 10, 20.0, "10 frames after the races")
        assert app.draw_races == 3
        assert app._draw_thread.is_alive()
        # the panels came back too: the Record button reflects the recorder's state
        assert app._shown_recording is False
    finally:
        app.close()
