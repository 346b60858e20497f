"""The physics thread: a `TeleopSession` ticked at 1 kHz of simulated time, paced to the wall
clock, with the two styluses read before every batch of ticks.

Everything that touches the simulation runs here: page actions arrive as functions through
`submit` and run between ticks, so the workcell is never used from two threads. The thread
publishes a `Frame` at `frame_hz` for the drawing thread. When physics cannot keep up (a thread
wound tight costs more than real time on this machine), it runs as fast as it can and the
measured real-time factor says so; the lag is not made up later.
"""

from __future__ import annotations

import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from pathlib import Path
from queue import Empty, SimpleQueue
from typing import TypeVar

import numpy as np

from ui.app.exceptions import CommandRefused
from ui.app.frame import ArmReadout, Frame, SceneLayout
from ui.app.recorder import Recorder, SavedRecording
from ui.app.stylus import StylusProblem, StylusSource
from workcell.model import ARMS
from workcell.phantom import PhantomDevice
from workcell.session import TeleopSession
from workcell.teleop import TeleopSettings
from workcell.workcell import Workcell

T = TypeVar("T")
TICK_S = 0.001  # physics step, seconds
MAX_BATCH = 20  # ticks run between two reads of the styluses (20 ms of simulation at most)
MAX_LAG_S = 0.1  # behind the wall clock by more than this: drop the debt, report RTF < 1
RTF_WINDOW_S = 1.0  # wall seconds over which the real-time factor is measured
SCALE_RANGE = (0.05, 1.0)  # tip metres per stylus metre accepted from the page

PoseReader = Callable[[str], tuple[np.ndarray, np.ndarray] | None]


class PhysicsLoop:
    """Runs the workcell in real time on its own thread.

    Args:
        recordings: folder for the recordings made from the page.
        read_pose: arm -> the operator's gizmo pose (position (3,) m, wxyz), or None when no one
            operates; called from the physics thread before every batch of ticks.
        on_problem: called (physics thread) with each refused or clamped input.
        frame_hz: snapshots published per second.
        realtime: pace to the wall clock (False: as fast as possible, for tests).
    """

    def __init__(
        self,
        recordings: Path,
        *,
        read_pose: PoseReader,
        on_problem: Callable[[StylusProblem], None] = lambda p: None,
        frame_hz: float = 60.0,
        realtime: bool = True,
        workcell: Workcell | None = None,
    ) -> None:
        self.workcell = workcell if workcell is not None else Workcell()
        self.layout = SceneLayout.of(self.workcell.model)
        self.sources: dict[str, StylusSource] = {}
        for arm in ARMS:
            pos, quat = self.workcell.tip_pose(arm)
            self.sources[arm] = StylusSource(arm, pos, quat)
        self.devices = {arm: PhantomDevice(self.sources[arm]) for arm in ARMS}
        self.session = TeleopSession(self.workcell, self.devices, settings=TeleopSettings())
        self.recorder = Recorder(recordings)
        self.read_pose = read_pose
        self.on_problem = on_problem
        self.frame_hz = frame_hz
        self.realtime = realtime
        self.frames_published = 0
        self.errors: list[str] = []
        self._commands: SimpleQueue[Callable[[], None]] = SimpleQueue()
        self._stop = threading.Event()
        self._frame_lock = threading.Lock()
        self._frame: Frame | None = None
        self._rtf_samples: deque[tuple[float, float]] = deque()
        self._rtf = 0.0
        self._thread = threading.Thread(target=self._run, name="physics", daemon=True)
        self._publish()

    # -- control from other threads ------------------------------------------------------------
    def start(self) -> None:
        self._thread.start()

    def close(self) -> SavedRecording | None:
        """Stop the thread; a recording in progress is closed and saved."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=10.0)
        return self.recorder.stop(self.session)

    def submit(self, fn: Callable[[], T]) -> Future[T]:
        """Run `fn` on the physics thread between two ticks; its result or error in the future."""
        future: Future[T] = Future()

        def run() -> None:
            if not future.set_running_or_notify_cancel():
                return
            try:
                future.set_result(fn())
            except Exception as err:  # handed to the caller through the future
                future.set_exception(err)

        if not self._thread.is_alive():
            run()  # not started (tests) or stopped: nothing else touches the workcell
        else:
            self._commands.put(run)
        return future

    @property
    def frame(self) -> Frame | None:
        """The latest snapshot."""
        with self._frame_lock:
            return self._frame

    @property
    def rtf(self) -> float:
        """Simulated seconds per wall second over the last RTF_WINDOW_S."""
        return self._rtf

    # -- actions (physics thread, through submit) -----------------------------------------------
    def start_recording(self, task: str, operator: str) -> None:
        self.recorder.request_start(task, operator)

    def stop_recording(self) -> SavedRecording | None:
        return self.recorder.stop(self.session)

    def set_scale(self, scale: float) -> float:
        """Change the motion scale of both arms; returns the value used (clamped to range).

        Raises:
            CommandRefused: while recording (the file's settings hold one scale) or not finite.
        """
        if self.recorder.active:
            raise CommandRefused("the motion scale cannot change during a recording")
        if not np.isfinite(scale):
            raise CommandRefused(f"motion scale {scale} is not a number")
        value = float(min(max(scale, SCALE_RANGE[0]), SCALE_RANGE[1]))
        settings = TeleopSettings(
            scale=value,
            workspace_min=self.session.settings.workspace_min,
            workspace_max=self.session.settings.workspace_max,
        )
        self.session.settings = settings
        for arm, teleop in self.session.teleops.items():
            teleop.settings = settings
            self.sources[arm].reanchor()
        return value

    def reset(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Back to the `home` keyframe; returns each arm's home tip pose (the new gizmo pose).

        Raises:
            CommandRefused: while recording.
        """
        if self.recorder.active:
            raise CommandRefused("stop the recording before resetting the scene")
        self.workcell.reset()
        homes = {}
        for arm in ARMS:
            pos, quat = self.workcell.tip_pose(arm)
            self.sources[arm].reset(pos, quat)
            homes[arm] = (pos, quat)
        self.session = TeleopSession(self.workcell, self.devices, settings=self.session.settings)
        self._rebase()
        return homes

    def set_buttons(self, arm: str, *, grip_closed: bool, clutch: bool) -> None:
        source = self.sources[arm]
        source.grip_closed, source.clutch = bool(grip_closed), bool(clutch)

    # -- the loop ------------------------------------------------------------------------------
    def _rebase(self) -> None:
        self._wall0 = time.perf_counter()
        self._sim0 = self.workcell.time

    def _read_styluses(self) -> None:
        for arm, source in self.sources.items():
            pose = self.read_pose(arm)
            if pose is None:
                continue
            problem = source.offer(*pose)
            if problem is not None:
                self.on_problem(problem)

    def _run(self) -> None:
        self._rebase()
        next_frame = time.perf_counter()
        while not self._stop.is_set():
            self._run_commands()
            self._read_styluses()
            now = time.perf_counter()
            if self.realtime:
                behind = (now - self._wall0) - (self.workcell.time - self._sim0)
                if behind > MAX_LAG_S:
                    self._sim0 -= behind  # give up the debt: run flat out from here
                    behind = 0.0
                ticks = min(int(behind / TICK_S), MAX_BATCH)
            else:
                ticks = MAX_BATCH
            if ticks <= 0:
                time.sleep(0.0005)
            try:
                for _ in range(ticks):
                    self.recorder.before_tick(self.session)
                    self.session.tick()
            except Exception as err:  # keep the simulation alive; say what happened
                self._fail(err)
            now = time.perf_counter()
            self._measure_rtf(now)
            if now >= next_frame:
                self._publish()
                next_frame = max(next_frame + 1.0 / self.frame_hz, now)

    def _fail(self, err: Exception) -> None:
        """A tick failed (e.g. the disk is full): close the recording, report, carry on."""
        print(f"physics: {type(err).__name__}: {err}", file=sys.stderr, flush=True)
        self.errors.append(f"{type(err).__name__}: {err}")
        try:
            self.recorder.stop(self.session)
        except Exception as close_err:  # the file may be beyond saving; the session is not
            self.errors.append(f"closing the recording: {close_err}")
        self.session.sink = None

    def _run_commands(self) -> None:
        while True:
            try:
                self._commands.get_nowait()()
            except Empty:
                return

    def _measure_rtf(self, now: float) -> None:
        samples = self._rtf_samples
        samples.append((now, self.workcell.time))
        while len(samples) > 2 and now - samples[1][0] >= RTF_WINDOW_S:
            samples.popleft()
        wall = now - samples[0][0]
        sim = self.workcell.time - samples[0][1]
        if wall > 0.2 and sim >= 0:
            self._rtf = sim / wall

    def _publish(self) -> None:
        wc, session = self.workcell, self.session
        ids = self.layout.moving_geoms
        arms = {}
        for arm in ARMS:
            source = self.sources[arm]
            teleop = session.teleops[arm]
            lo = np.asarray(session.settings.workspace_min)
            hi = np.asarray(session.settings.workspace_max)
            on_edge = bool(np.any((teleop.tip_position <= lo) | (teleop.tip_position >= hi)))
            arms[arm] = ArmReadout(
                tip_m=wc.tip_pose(arm)[0],
                force_n=wc.tip_force(arm),
                grip_opening=wc.grip_opening(arm),
                grip_closed=source.grip_closed,
                clutch=source.clutch,
                workspace_clamped=on_edge,
            )
        frame = Frame(
            sim_time_s=wc.time,
            rtf=self._rtf,
            geom_pos=wc.data.geom_xpos[ids].copy(),
            geom_mat=wc.data.geom_xmat[ids].copy(),
            threads=tuple(
                wc.data.flexvert_xpos[v0 : v0 + nv].copy()
                for _, v0, nv in self.layout.thread_vertices
            ),
            arms=arms,
            scale=session.settings.scale,
            recording=self.recorder.status(session),
            events=session.events_summary(),
        )
        with self._frame_lock:
            self._frame = frame
            self.frames_published += 1
