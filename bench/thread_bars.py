"""The suture thread's bars, as figures: stretch and slip under a held pull on both grippers,
and the winding around the other instrument's jaws, for a few winding radii and periods.

Prints each figure as it is measured and ends with one line of JSON (the tests assert the same
bars; this prints the numbers behind them).
"""

from __future__ import annotations

import json

import mujoco

from workcell import thread_scenarios as ts
from workcell.workcell import Workcell

PULL_BEAD = 40  # mid-thread, 75 mm from the stitch
PULL_FORCE = 2.05  # N held
WINDINGS = ((0.008, 2.0), (0.007, 2.5), (0.010, 2.0), (0.010, 2.5))  # (radius m, s per turn)


def main() -> None:
    print(f"MuJoCo {mujoco.__version__} (docs/workcell.md, 'The engine')", flush=True)
    figures: dict[str, float] = {}
    for arm in ("left", "right"):
        monitor = ts.ThreadMonitor(Workcell())
        grasp = ts.grasp_thread(monitor, arm, PULL_BEAD)
        pull = ts.pull_until(monitor, grasp, PULL_FORCE, hold_time=1.0)
        figures[f"{arm}_pull_mean_n"] = pull.mean_force
        figures[f"{arm}_slip_mm_per_s"] = pull.slip_speed * 1e3
        figures[f"{arm}_stretch_pct"] = pull.max_stretch * 100
        print(
            f"{arm}: {pull.mean_force:.2f} N held 1 s (min {pull.min_force:.2f}), slip "
            f"{pull.slip_speed * 1e3:.2f} mm/s, stretch {pull.max_stretch * 100:.3f} %",
            flush=True,
        )
    reached = 0
    for radius, period in WINDINGS:
        result = ts.wind_around(
            ts.ThreadMonitor(Workcell()), "left", "right", 1.85, radius=radius, period=period
        )
        ok = result.final_turns >= 1.5 and not result.passed_through_jaw
        reached += ok
        key = f"winding_r{radius * 1e3:.0f}mm_p{period:.1f}s_final_turns"
        figures[key] = result.final_turns
        print(
            f"winding radius {radius * 1e3:.0f} mm, {period:.1f} s/turn: final "
            f"{result.final_turns:.2f} turns, pass-through {result.passed_through_jaw}",
            flush=True,
        )
    figures["windings_meeting_bar"] = reached
    figures["windings_run"] = len(WINDINGS)
    rounded = {k: round(float(v), 4) for k, v in figures.items()}
    print(json.dumps({"mujoco_version": mujoco.__version__, **rounded}))


if __name__ == "__main__":
    main()
