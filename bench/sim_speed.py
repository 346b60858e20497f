"""Real-time factor of the full workcell scene: resting, winding, and fork() plus rollouts.

Prints figures as it goes and ends with one line of JSON. RTF = simulated seconds per wall
second on one core. Figures:
- resting: the home scene, thread lying on the pad (the baseline of the ratios below);
- winding scenario: grasp, circle twice around the other jaws, settle, with the thread monitor
  and the scripted targets in Python; wound physics: the scene with the loops on the jaws,
  bare `Workcell.step` (what a forked completion pays mid-knot);
- session: the headless scripted session through Phantom devices, teleop and the recorder;
- rollouts: fork() plus 5 s rollouts in 1 or 2 Python threads (mj_step releases the GIL),
  summed simulated seconds per wall second, from the resting and from the wound state.
"""

from __future__ import annotations

import json
import tempfile
import threading
import time

import mujoco

from workcell import thread_scenarios as ts
from workcell.headless import run_headless_session
from workcell.workcell import Workcell

RESTING_S = 3.0  # s simulated for the resting figure
ROLLOUT_S = 5.0  # s simulated per rollout


def _rtf(workcell: Workcell, seconds: float) -> float:
    start = time.perf_counter()
    workcell.step(round(seconds * 1000))
    return seconds / (time.perf_counter() - start)


def _rollouts(source: Workcell, threads: int) -> tuple[float, float]:
    """(fork cost in s, summed sim-s per wall-s) of `threads` parallel 5 s rollouts."""
    start = time.perf_counter()
    forks = [source.fork() for _ in range(threads)]
    fork_cost = (time.perf_counter() - start) / threads
    workers = [threading.Thread(target=f.step, args=(round(ROLLOUT_S * 1000),)) for f in forks]
    start = time.perf_counter()
    for t in workers:
        t.start()
    for t in workers:
        t.join()
    return fork_cost, threads * ROLLOUT_S / (time.perf_counter() - start)


def main() -> None:
    print(f"MuJoCo {mujoco.__version__} (docs/workcell.md, 'The engine')", flush=True)
    figures: dict[str, float] = {}
    w = Workcell()
    w.step(200)  # let the thread settle on the pad
    figures["rtf_resting"] = _rtf(w, RESTING_S)
    print(f"resting full scene: RTF {figures['rtf_resting']:.2f}", flush=True)

    monitor = ts.ThreadMonitor(Workcell())
    start = time.perf_counter()
    result = ts.wind_around(monitor, "left", "right", 1.85)
    wall = time.perf_counter() - start
    figures["rtf_winding_scenario"] = result.sim_time / wall
    print(
        f"winding scenario (grasp, circle, settle; monitor on): RTF "
        f"{figures['rtf_winding_scenario']:.2f}, peak {result.peak_turns:.2f} turns, final "
        f"{result.final_turns:.2f}, pass-through {result.passed_through_jaw}",
        flush=True,
    )
    figures["winding_peak_turns"] = result.peak_turns
    figures["winding_final_turns"] = result.final_turns
    wound = monitor.workcell
    figures["rtf_wound_physics"] = _rtf(wound.fork(), 1.0)
    print(f"wound state, bare physics: RTF {figures['rtf_wound_physics']:.2f}", flush=True)

    with tempfile.TemporaryDirectory() as out:
        session = run_headless_session(out, seed=0, duration_s=3.0)
    figures["rtf_session"] = session.duration_s / session.wall_s
    print(f"headless session (devices, teleop, recorder): RTF {figures['rtf_session']:.2f}")

    for label, source in (("resting", w), ("wound", wound)):
        for threads in (1, 2):
            fork_cost, rate = _rollouts(source, threads)
            figures[f"fork_ms_{label}"] = fork_cost * 1e3
            figures[f"fork_rollout_sim_s_per_wall_s_{label}_{threads}thread"] = rate
            print(
                f"{label}: fork {fork_cost * 1e3:.2f} ms, {threads} thread(s) of 5 s rollouts: "
                f"{rate:.2f} sim-s per wall-s",
                flush=True,
            )
    base = figures["rtf_resting"]
    for key in ("rtf_winding_scenario", "rtf_wound_physics", "rtf_session"):
        figures[f"{key}_over_resting"] = figures[key] / base
    rounded = {k: round(float(v), 4) for k, v in figures.items()}
    print(json.dumps({"mujoco_version": mujoco.__version__, **rounded}))


if __name__ == "__main__":
    main()
