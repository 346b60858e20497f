"""Real-time factor of the full workcell scene: resting, winding, and fork() plus rollouts.

Prints figures as it goes and ends with one line of JSON. RTF = simulated seconds per wall
second on one core; the rollout figures are simulated seconds of 5 s rollouts (from a fork of
the resting scene) per wall second, summed over 1 or 2 Python threads (mj_step releases the GIL).
The baseline for the winding and rollout figures is the resting scene, measured in the same run.
"""

from __future__ import annotations

import json
import threading
import time

from workcell import thread_scenarios as ts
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

    for threads in (1, 2):
        fork_cost, rate = _rollouts(w, threads)
        figures[f"fork_s_{threads}thread"] = fork_cost
        figures[f"fork_rollout_sim_s_per_wall_s_{threads}thread"] = rate
        print(
            f"fork {fork_cost * 1e3:.2f} ms, {threads} thread(s) of 5 s rollouts: "
            f"{rate:.2f} sim-s per wall-s",
            flush=True,
        )

    figures["fork_ms"] = figures.pop("fork_s_1thread") * 1e3
    figures.pop("fork_s_2thread")
    print(json.dumps({k: round(float(v), 4) for k, v in figures.items()}))


if __name__ == "__main__":
    main()
