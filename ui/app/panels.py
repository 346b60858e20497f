"""The GUI: shared readouts every page sees, and each page's own controls.

Shared (`server.gui`): status (simulated time, real-time factor, operator, grippers, clutches,
recording), shaft-force plots over the last seconds, and the recordings of this session.
Per page (`client.gui`): take or release control, gripper, clutch and motion scale, Record/Stop
with task and operator names, Reset. A watching page gets the same controls, disabled; their
callbacks also check the seat, so a forged event from a viewer does nothing either.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Protocol

import numpy as np
import viser
import viser.uplot
from viser._messages import HotkeyKey

from ui.app.frame import Frame
from ui.app.recorder import SavedRecording
from workcell.model import ARMS

FORCE_WINDOW_S = 5.0  # seconds of shaft force shown
FORCE_PLOT_MAX_N = 1.0  # top of the force plot, newtons (the joint servos saturate at 1 N)
FORCE_RGB = {"left": "#3cc85a", "right": "#e68c1e"}
HOTKEYS: dict[str, HotkeyKey] = {"left": "G", "right": "H"}  # toggle each gripper from the keyboard


class OperatorActions(Protocol):
    """What a page's controls ask the app to do, with the asking client's id."""

    def take_control(self, client_id: int) -> None: ...
    def release_control(self, client_id: int) -> None: ...
    def set_buttons(self, client_id: int, arm: str, *, grip: bool, clutch: bool) -> None: ...
    def toggle_grip(self, client_id: int, arm: str) -> None: ...
    def set_scale(self, client_id: int, scale: float) -> None: ...
    def record(self, client_id: int, task: str, operator: str) -> None: ...
    def stop(self, client_id: int) -> None: ...
    def reset(self, client_id: int) -> None: ...


def status_markdown(frame: Frame, operator: str) -> str:
    """The shared status block."""
    lines = [
        f"**sim time** {frame.sim_time_s:8.2f} s &nbsp; **real-time factor** {frame.rtf:4.2f}",
        f"**operator** {operator} &nbsp; **motion scale** {frame.scale:.2f}",
    ]
    for arm, r in frame.arms.items():
        grip = "closed" if r.grip_closed else "open"
        edge = " &nbsp; *at workspace edge*" if r.workspace_clamped else ""
        lines.append(
            f"**{arm}** gripper {grip} ({r.grip_opening * 100:3.0f}% open), clutch "
            f"{'held' if r.clutch else 'free'}, |F| {np.linalg.norm(r.force_n):5.3f} N{edge}"
        )
    rec = frame.recording
    lines.append(
        f"**recording** {rec.task} by {rec.operator or '-'}: {rec.duration_s:6.1f} s"
        if rec is not None
        else "**recording** none"
    )
    refused = {k: v for k, v in frame.events.items() if v}
    if refused:
        counts = ", ".join(f"{k} {v}" for k, v in refused.items())
        lines.append(f"**inputs refused or clamped** {counts}")
    return "  \n".join(lines)


class SharedPanels:
    """Readouts on every page."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self.status = gui.add_markdown("starting...", order=1)
        self._forces: deque[tuple[float, float, float]] = deque()
        with gui.add_folder("Shaft forces", order=3):
            self.plot = gui.add_uplot(
                (np.zeros(2), np.zeros(2), np.zeros(2)),
                (
                    viser.uplot.Series(label="t (s)"),
                    viser.uplot.Series(label="left |F| (N)", stroke=FORCE_RGB["left"], width=2),
                    viser.uplot.Series(label="right |F| (N)", stroke=FORCE_RGB["right"], width=2),
                ),
                scales={
                    "x": viser.uplot.Scale(time=False, auto=True),
                    # fixed, so that gauge noise of a few mN does not fill the plot
                    "y": viser.uplot.Scale(auto=False, range=(0.0, FORCE_PLOT_MAX_N)),
                },
                aspect=2.0,
            )
        with gui.add_folder("Recordings of this session", order=5):
            self.recordings = gui.add_markdown("none yet")

    def add_force_sample(self, frame: Frame) -> None:
        forces = self._forces
        if forces and frame.sim_time_s < forces[-1][0]:
            forces.clear()  # the scene was reset
        f = [float(np.linalg.norm(frame.arms[a].force_n)) for a in ARMS]
        forces.append((frame.sim_time_s, f[0], f[1]))
        while forces and forces[0][0] < frame.sim_time_s - FORCE_WINDOW_S:
            forces.popleft()

    def show(self, frame: Frame, operator: str) -> None:
        self.status.content = status_markdown(frame, operator)
        if len(self._forces) >= 2:
            data = np.array(self._forces).T
            self.plot.data = (data[0], data[1], data[2])

    def show_recordings(self, saved: list[SavedRecording]) -> None:
        self.recordings.content = (
            "  \n".join(
                f"`{r.path.name}`: {r.task}, {r.operator or '-'}, {r.duration_s:.1f} s"
                for r in reversed(saved)
            )
            or "none yet"
        )


class ClientControls:
    """One page's controls; enabled only while that page operates."""

    def __init__(self, gui: viser.GuiApi, client_id: int, actions: OperatorActions) -> None:
        self.client_id = client_id
        cid = client_id
        with gui.add_folder("Control", order=0):
            self.role = gui.add_markdown("")
            self.take = gui.add_button("Take control")
            self.release = gui.add_button("Release control")

        def from_page(action: Callable[[], None]) -> Callable[[viser.GuiEvent], None]:
            """A callback for page events only: server-side value changes also fire them."""

            def callback(event: viser.GuiEvent) -> None:
                if event.client_id is not None:
                    action()

            return callback

        self.take.on_click(from_page(lambda: actions.take_control(cid)))
        self.release.on_click(from_page(lambda: actions.release_control(cid)))
        self.grip: dict[str, viser.GuiCheckboxHandle] = {}
        self.clutch: dict[str, viser.GuiCheckboxHandle] = {}
        with gui.add_folder("Instruments", order=2):
            for arm in ARMS:
                self.grip[arm] = gui.add_checkbox(
                    f"{arm.capitalize()} gripper closed",
                    False,
                    hint=f"close or open the {arm} jaws (key {HOTKEYS[arm]} toggles)",
                )
                self.clutch[arm] = gui.add_checkbox(
                    f"{arm.capitalize()} clutch",
                    False,
                    hint="held: the instrument stays put while you move the gizmo",
                )
            self.scale = gui.add_slider(
                "Motion scale", 0.05, 1.0, 0.05, 0.4, hint="tip metres per gizmo metre"
            )
        for arm in ARMS:

            def buttons(arm: str = arm) -> None:
                actions.set_buttons(
                    cid, arm, grip=self.grip[arm].value, clutch=self.clutch[arm].value
                )

            self.grip[arm].on_update(from_page(buttons))
            self.clutch[arm].on_update(from_page(buttons))
            command = gui.add_command(f"Toggle {arm} gripper", hotkey=HOTKEYS[arm])

            def toggle(event: viser.CommandEvent, arm: str = arm) -> None:
                actions.toggle_grip(cid, arm)

            command.on_trigger(toggle)
        self.scale.on_update(from_page(lambda: actions.set_scale(cid, float(self.scale.value))))
        with gui.add_folder("Record", order=4):
            self.task = gui.add_text("Task", "demo", hint="task name, e.g. knot2")
            self.operator = gui.add_text("Operator", "", hint="your name")
            self.record = gui.add_button("Record", color="red")
            self.stop = gui.add_button("Stop")
            self.reset = gui.add_button("Reset scene")
        self.record.on_click(
            from_page(lambda: actions.record(cid, self.task.value, self.operator.value))
        )
        self.stop.on_click(from_page(lambda: actions.stop(cid)))
        self.reset.on_click(from_page(lambda: actions.reset(cid)))
        self._inputs = [
            *self.grip.values(),
            *self.clutch.values(),
            self.scale,
            self.task,
            self.operator,
            self.record,
            self.stop,
            self.reset,
        ]

    def show_role(self, *, operating: bool, holder: int | None, recording: bool) -> None:
        """Enable the controls for the operator, disable them for a watching page."""
        if operating:
            self.role.content = "**You are the operator.** Drag the gizmos to move the tips."
        elif holder is None:
            self.role.content = "**Watching.** Nobody operates: take control to operate."
        else:
            self.role.content = f"**Watching (view only).** Page {holder} operates."
        self.take.disabled = operating or holder is not None
        self.release.disabled = not operating
        for handle in self._inputs:
            handle.disabled = not operating
        if operating:
            self.record.disabled = recording
            self.stop.disabled = not recording
            self.scale.disabled = recording
            self.reset.disabled = recording

    def show_state(self, frame: Frame) -> None:
        """Make a page's gripper, clutch and scale controls show the simulation's values."""
        for arm, r in frame.arms.items():
            self.grip[arm].value = r.grip_closed  # type: ignore[misc]
            self.clutch[arm].value = r.clutch  # type: ignore[misc]
        self.scale.value = round(frame.scale, 2)  # type: ignore[misc]
