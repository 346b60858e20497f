"""Wiring: a safe viser server, the physics thread, the scene, the panels and the seat.

Threads: the physics thread owns the simulation (`PhysicsLoop`); a drawing thread sends the
latest frame to the pages at `stream_hz` and refreshes the panels; viser's own threads run the
page callbacks, which only hand work to the physics thread. The operator's gizmo poses are read
by the physics thread before every batch of ticks, so a pose set from Python (tests, scripts) and
a drag in the page take the same path.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeout
from pathlib import Path
from typing import Any, Literal

import mujoco
import numpy as np
import viser

from ui.app.exceptions import CommandRefused
from ui.app.gizmos import OperatorGizmos
from ui.app.panels import ClientControls, SharedPanels
from ui.app.physics_loop import PhysicsLoop
from ui.app.safety import DEFAULT_HOST, SafeViserServer
from ui.app.scene import SceneDrawer
from ui.app.seat import OperatorSeat
from ui.app.stylus import StylusProblem
from workcell.model import ARMS

STREAM_HZ = 45.0  # scene frames sent per second (the bar is 30)
PANEL_HZ = 5.0  # readout and plot refreshes per second
NOTICE_EVERY_S = 2.0  # at most one notification per arm and kind of problem in this time
COMMAND_TIMEOUT_S = 5.0
VISER_WAKE_RACE = "deque mutated during iteration"  # what viser's buffer raises (`_stream`)


class WorkcellApp:
    """The browser app: `start()`, open `url`, `close()`.

    Args:
        recordings: folder the page's recordings go to.
        host, port: where to listen (port 0 picks a free one; a busy port moves up by one).
        stream_hz: scene frames per second sent to the pages.
        realtime: pace physics to the wall clock.
    """

    def __init__(
        self,
        recordings: Path,
        *,
        host: str = DEFAULT_HOST,
        port: int = 8080,
        stream_hz: float = STREAM_HZ,
        realtime: bool = True,
    ) -> None:
        self.server = SafeViserServer(host, port, label="skill-workcell", verbose=False)
        self.seat = OperatorSeat()
        self.gizmos = OperatorGizmos(lambda arm: self.loop.sources[arm].pose)
        self._problems: deque[StylusProblem] = deque(maxlen=256)
        self.loop = PhysicsLoop(
            Path(recordings),
            read_pose=self.gizmos.pose,
            on_problem=self._problems.append,
            frame_hz=max(60.0, stream_hz),
            realtime=realtime,
        )
        self.stream_hz = stream_hz
        self.frames_sent = 0
        self.draw_races = 0  # frames whose drawing raised viser's wake-up race (`_stream`)
        self._configure_scene()
        wc = self.loop.workcell
        self.drawer = SceneDrawer(self.server.scene, wc.model, wc.data, self.loop.layout)
        self.panels = SharedPanels(self.server.gui)
        self.controls: dict[int, ClientControls] = {}
        self.clients: dict[int, viser.ClientHandle] = {}
        self._last_notice: dict[tuple[str, str], float] = {}
        self._edge: dict[str, bool] = dict.fromkeys(ARMS, False)
        self._stop = threading.Event()
        # the recorder state the pages' Record/Stop buttons were last set for (the drawing
        # thread sets them again when the recorder's state differs, e.g. after a command the
        # physics thread ran later than its page waited for)
        self._shown_recording: bool | None = None
        self._draw_thread = threading.Thread(target=self._stream, name="draw", daemon=True)
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    # -- lifecycle -----------------------------------------------------------------------------
    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    def start(self) -> None:
        self.loop.start()
        self._draw_thread.start()

    def close(self) -> None:
        """Stop drawing and physics (saving a recording in progress), then the server."""
        self._stop.set()
        if self._draw_thread.is_alive():
            self._draw_thread.join(timeout=5.0)
        self.loop.close()
        self.server.stop()

    def _configure_scene(self) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        # no environment map, no shadows: the first frame renders 2-3x sooner in software WebGL
        scene.configure_environment_map(None)
        scene.configure_default_lights(True, cast_shadow=False)
        model, data = self.loop.workcell.model, self.loop.workcell.data
        cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "overview")
        if cam >= 0:
            pos = data.cam_xpos[cam].copy()
            forward = -data.cam_xmat[cam].reshape(3, 3)[:, 2]
            target_z = float(model.stat.center[2])
            t = (pos[2] - target_z) / max(-forward[2], 1e-6)
            self.server.initial_camera.position = pos
            self.server.initial_camera.look_at = pos + t * forward
            self.server.initial_camera.fov = float(np.radians(model.cam_fovy[cam]))
        self.server.initial_camera.near = 0.005

    # -- clients and the seat ------------------------------------------------------------------
    def _connect(self, client: viser.ClientHandle) -> None:
        cid = client.client_id
        controls = self.controls[cid] = ClientControls(client.gui, cid, self)
        frame = self.loop.frame
        if frame is not None:  # a page that (re)connects shows the current state
            controls.show_state(frame)
            if frame.recording is not None:
                controls.task.value = frame.recording.task  # type: ignore[misc]
                controls.operator.value = frame.recording.operator  # type: ignore[misc]
        if self.seat.take(cid):
            self._give_gizmos(client)
        self.clients[cid] = client  # last: a page counts as connected once it is set up
        self._refresh_roles()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        cid = client.client_id
        self.controls.pop(cid, None)
        self.clients.pop(cid, None)
        if self.seat.release(cid):
            self.gizmos.take_back(page_gone=True)  # the styluses stay where they were
        self._refresh_roles()

    def _refresh_roles(self) -> None:
        holder = self.seat.holder
        recording = self.loop.recorder.active
        self._shown_recording = recording
        for cid, controls in list(self.controls.items()):
            controls.show_role(operating=cid == holder, holder=holder, recording=recording)

    def gizmo(self, arm: str) -> viser.TransformControlsHandle | None:
        """The operator's gizmo of `arm` (None when nobody operates)."""
        return self.gizmos.get(arm)

    def _give_gizmos(self, client: viser.ClientHandle) -> None:
        self.gizmos.give(client)
        frame, controls = self.loop.frame, self.controls.get(client.client_id)
        if frame is not None and controls is not None:
            controls.show_state(frame)

    # -- actions from the pages (viser threads) -------------------------------------------------
    def _notify(
        self,
        client_id: int,
        title: str,
        body: str,
        *,
        color: Literal["yellow", "red", "green"] = "yellow",
    ) -> None:
        client = self.clients.get(client_id)
        if client is not None:
            client.add_notification(title, body, color=color, auto_close_seconds=6.0)

    def _as_operator(self, client_id: int) -> bool:
        if self.seat.is_operator(client_id):
            return True
        self._notify(client_id, "View only", "Another page operates; take control when it is free.")
        self._refresh_roles()
        return False

    def _run(self, client_id: int, fn: Any) -> Any:
        """Run `fn` on the physics thread; a refusal is shown to the page and returns None."""
        future: Future[Any] = self.loop.submit(fn)
        try:
            return future.result(timeout=COMMAND_TIMEOUT_S)
        except CommandRefused as err:
            self._notify(client_id, "Refused", str(err), color="red")
            return None
        except FutureTimeout:
            # the command stays queued and runs when the physics thread gets to it; the
            # buttons follow the recorder's state then (`_stream`)
            self._notify(
                client_id, "Busy", f"the simulation did not answer within {COMMAND_TIMEOUT_S} s"
            )
            return None

    def take_control(self, client_id: int) -> None:
        client = self.clients.get(client_id)
        if client is not None and self.seat.take(client_id):
            self._give_gizmos(client)
        self._refresh_roles()

    def release_control(self, client_id: int) -> None:
        if self.seat.release(client_id):
            self.gizmos.take_back()
        self._refresh_roles()

    def set_buttons(self, client_id: int, arm: str, *, grip: bool, clutch: bool) -> None:
        if self._as_operator(client_id):
            self.loop.set_buttons(arm, grip_closed=grip, clutch=clutch)

    def toggle_grip(self, client_id: int, arm: str) -> None:
        controls = self.controls.get(client_id)
        if controls is not None and self._as_operator(client_id):
            source = self.loop.sources[arm]
            self.loop.set_buttons(arm, grip_closed=not source.grip_closed, clutch=source.clutch)
            controls.grip[arm].value = source.grip_closed  # type: ignore[misc]

    def set_scale(self, client_id: int, scale: float) -> None:
        if not self._as_operator(client_id):
            return
        used = self._run(client_id, lambda: self.loop.set_scale(scale))
        controls = self.controls.get(client_id)
        if controls is not None:
            controls.scale.value = round(self.loop.session.settings.scale, 2)  # type: ignore[misc]
        if used is not None and used != scale:
            self._notify(client_id, "Scale clamped", f"motion scale {scale} -> {used}")

    def record(self, client_id: int, task: str, operator: str) -> None:
        if self._as_operator(client_id):
            self._run(client_id, lambda: self.loop.start_recording(task, operator))
            self._refresh_roles()

    def stop(self, client_id: int) -> None:
        if not self._as_operator(client_id):
            return
        saved = self._run(client_id, self.loop.stop_recording)
        self._refresh_roles()
        if saved is not None:
            self.panels.show_recordings(self.loop.recorder.saved)
            self._notify(
                client_id, "Saved", f"{saved.path} ({saved.duration_s:.1f} s)", color="green"
            )

    def reset(self, client_id: int) -> None:
        if not self._as_operator(client_id):
            return
        homes = self._run(client_id, self.loop.reset)
        if homes is None:
            return
        for arm, (position, wxyz) in homes.items():
            self.gizmos.put(arm, position, wxyz)
        self.drawer.clear_trails()

    # -- drawing thread ------------------------------------------------------------------------
    def _stream(self) -> None:
        period = 1.0 / self.stream_hz
        next_draw = next_panel = time.perf_counter()
        last = None
        while not self._stop.is_set():
            now = time.perf_counter()
            if now < next_draw:
                time.sleep(min(next_draw - now, 0.01))
                continue
            next_draw = max(next_draw + period, now)
            frame = self.loop.frame
            if frame is None or frame is last:
                continue
            last = frame
            panels_due = now >= next_panel
            if panels_due:
                next_panel = now + 1.0 / PANEL_HZ
            try:
                self._send(frame, panels_due)
            except RuntimeError as error:
                if VISER_WAKE_RACE not in str(error):
                    raise
                # viser (1.1.1) pulses the asyncio.Event of its message buffer from the
                # calling thread as well as through call_soon_threadsafe; when that races the
                # event loop's own iteration of the Event's waiters, `set` raises after the
                # message was buffered. Only that wake-up is lost (the next message's wakes
                # the loop; `atomic` ends in a `finally`), so drawing goes on with the next
                # frame, which sets every pose again, and the panels are shown then if they
                # were due. Unhandled, it ended this thread (seen in CI with a bench on the
                # other core), and a page opened later never saw the recorder's state.
                self.draw_races += 1
                if panels_due:
                    next_panel = now

    def _send(self, frame: Any, panels_due: bool) -> None:
        """One frame to the pages: the scene, the force plot and notices, and (when due) the
        shared panels and the Record/Stop buttons."""
        with self.server.atomic():
            self.drawer.draw(frame)
        self.frames_sent += 1
        self.panels.add_force_sample(frame)
        self._report_problems(frame)
        if panels_due:
            if self.loop.recorder.active != self._shown_recording:
                self._refresh_roles()
            holder = self.seat.holder
            self.panels.show(frame, "nobody" if holder is None else f"page {holder}")

    def _report_problems(self, frame: Any) -> None:
        holder = self.seat.holder
        while self._problems:
            problem = self._problems.popleft()
            # show the pose in use, not the one refused
            self.gizmos.put(problem.arm, *self.loop.sources[problem.arm].pose)
            self._notice_once(holder, problem.arm, problem.kind, problem.detail)
        for arm, readout in frame.arms.items():
            if readout.workspace_clamped and not self._edge[arm]:
                self._notice_once(
                    holder, arm, "edge", f"{arm} tip held at the instrument workspace edge"
                )
            self._edge[arm] = readout.workspace_clamped

    def _notice_once(self, client_id: int | None, arm: str, kind: str, detail: str) -> None:
        now = time.monotonic()
        if client_id is None or now - self._last_notice.get((arm, kind), -1e9) < NOTICE_EVERY_S:
            return
        self._last_notice[(arm, kind)] = now
        title = {"refused": "Input refused", "clamped": "Input clamped"}.get(kind, "Workspace")
        self._notify(client_id, f"{title} ({arm})", detail, color="red")
