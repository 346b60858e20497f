"""Running scripted demonstrations: one per seed, recorded with ground-truth labels.

`run_demo` plays one task through the Phantom devices and records it; the recording's labels
hold, for evaluation only, the skill, the scripted phases (name, start and end in seconds), the
variation drawn from the seed, and the success measured in the simulation. `run_demos` runs
several seeds in parallel processes.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from workcell.exceptions import InputError
from workcell.model import ARMS
from workcell.phantom import PhantomDevice, ScriptedSource, Tremor
from workcell.session import TeleopSession
from workcell.session_recording import open_session_recording
from workcell.tasks.library import TASKS, TaskSpec
from workcell.tasks.operator import TICK_S, ScriptedOperator
from workcell.tasks.rehearsal import MAX_TAKES, Rehearsal
from workcell.tasks.variation import Variation
from workcell.teleop import TeleopSettings
from workcell.thread_layout import default_pose
from workcell.workcell import Workcell

SETTLE_S = 0.3  # s recorded after the last phase
MAX_DURATION_S = 90.0  # s, a script that runs longer than this is stopped


@dataclass(frozen=True)
class DemoResult:
    """What one demonstration produced."""

    task: str
    seed: int
    path: Path
    duration_s: float
    wall_s: float
    success: bool
    metrics: dict[str, Any] = field(default_factory=dict)
    failed_check: str | None = None  # the checked stretch whose last take failed
    #   (`Rehearsal.failed_check`); None when every check made passed

    def summary(self) -> str:
        turns = self.metrics.get("winding_turns")
        wound = f", winding {turns:.2f} turns" if turns is not None else ""
        retakes = int(self.metrics.get("retakes", 0))
        again = f", {retakes} retake{'s' * (retakes != 1)}" if retakes else ""
        where = f" at {self.failed_check}" if self.failed_check and not self.success else ""
        return (
            f"{self.task} seed {self.seed}: {self.duration_s:.1f} s in {self.wall_s:.1f} s wall, "
            f"{'success' if self.success else 'FAILED'}{where}{wound}{again} -> {self.path.name}"
        )


def scripted_primitives(labels: dict[str, Any]) -> list[dict[str, Any]]:
    """The finest scripted labels of a recording (evaluation only): its steps (`ctx.step`),
    or its phases in recordings made before steps were recorded."""
    return list(labels.get("steps") or labels["phases"])


def run_demo(
    task: str, seed: int, out_dir: str | Path, *, vary: bool = True, max_takes: int = MAX_TAKES
) -> DemoResult:
    """Perform and record one demonstration of `task`, varied by `seed` (unless not `vary`),
    each checked stretch of phases in at most `max_takes` takes (1: no rehearsal).

    Raises:
        InputError: an unknown task name, or `max_takes` under 1.
    """
    if task not in TASKS:
        raise InputError(f"unknown task '{task}'; the tasks are {', '.join(TASKS)}")
    return perform_demo(TASKS[task], seed, out_dir, vary=vary, max_takes=max_takes)


def perform_demo(
    spec: TaskSpec,
    seed: int,
    out_dir: str | Path,
    *,
    vary: bool = True,
    max_takes: int = MAX_TAKES,
) -> DemoResult:
    """Perform and record one demonstration of a task spec, its checked phases as takes
    (`workcell/tasks/rehearsal.py`), into `out_dir/<name>_seed<NNNN>.mcap`."""
    if max_takes < 1:
        raise InputError(f"max_takes must be at least 1, got {max_takes}")
    variation = Variation.from_seed(seed) if vary else Variation.none(seed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{spec.name}_seed{seed:04d}.mcap"
    wall0 = time.perf_counter()
    workcell = Workcell()
    workcell.lay_thread(variation.thread_pose(default_pose(workcell.model)))
    settings = TeleopSettings()
    operator = ScriptedOperator(workcell, spec.phases(), variation, settings)
    devices = {
        arm: PhantomDevice(
            ScriptedSource(operator.source(arm)),
            tremor=Tremor(variation.tremor_m, seed=seed * 2 + k) if variation.tremor_m else None,
        )
        for k, arm in enumerate(ARMS)
    }
    session = TeleopSession(workcell, devices, settings=settings)
    with open_session_recording(
        path,
        session,
        task=spec.name,
        operator="scripted",
        seed=seed,
        settings={"variation": variation.to_dict()},
        overwrite=True,
    ) as writer:
        settle_ticks = round(SETTLE_S / TICK_S)
        rehearsal = Rehearsal(
            session, operator, spec.checks, max_takes=max_takes, settle_ticks=settle_ticks
        )
        ticks = 0
        while workcell.time < MAX_DURATION_S:
            if rehearsal.done_ticks >= settle_ticks and not rehearsal.rehearsing:
                break
            rehearsal.before_tick()
            session.tick()
            rehearsal.after_tick()
            ticks += 1
        rehearsal.finish()
        metrics = spec.evaluate(operator.ctx)
        metrics["retakes"] = rehearsal.retakes
        metrics["simulated_s_with_retakes"] = ticks * TICK_S
        writer.update_metadata(
            labels={
                "skill": spec.name,
                "phases": [label.to_dict() for label in operator.labels],
                "steps": [label.to_dict() for label in operator.step_labels],
                "takes": [t.to_dict() for t in rehearsal.takes],
                "success": metrics,
                "events": session.events_summary(),
            }
        )
    return DemoResult(
        spec.name,
        seed,
        path,
        workcell.time,
        time.perf_counter() - wall0,
        bool(metrics["success"]),
        metrics,
        rehearsal.failed_check,
    )


def _run_one(args: tuple[str, int, str, bool, int]) -> DemoResult:
    return run_demo(args[0], args[1], args[2], vary=args[3], max_takes=args[4])


def run_demos(
    task: str,
    seeds: list[int],
    out_dir: str | Path,
    *,
    workers: int = 1,
    vary: bool = True,
    max_takes: int = MAX_TAKES,
    on_result: Callable[[DemoResult], None] | None = None,
) -> list[DemoResult]:
    """Run one demonstration per seed, `workers` processes at a time; results in seed order."""
    jobs = [(task, s, str(out_dir), vary, max_takes) for s in seeds]
    results: list[DemoResult] = []

    def collect(stream: Iterator[DemoResult]) -> None:
        for result in stream:
            results.append(result)
            if on_result is not None:
                on_result(result)

    if workers <= 1:
        collect(_run_one(j) for j in jobs)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            collect(pool.map(_run_one, jobs))
    return results
