"""Success rate and generation speed of the scripted demonstrations, 20 seeds per task.

For each task, runs seeds 0..N-1 (with variation) in parallel processes and prints one line per
demo, then per task the success rate, the mean simulated duration, and the wall time per demo
normalized to 30 s of recorded demonstration on one core (the issue's bar: 10 s or less; the
wall time includes the takes performed again, `workcell/tasks/rehearsal.py`). Beside the
success rate, the rate without a retake (every checked stretch passed at its first take: the
demonstrations that tie as they would with `--takes 1`, the checks being ones every tie passes)
and the retakes per demo; and the rate's exact (Clopper-Pearson) 95 % interval, since the
knots' outcomes are chaotic in the last bits of the arithmetic and 20 seeds leave about +-20
points of doubt. Per task also where the failures ended: the checked stretch of phases whose
last take failed (`Rehearsal.failed_check`, e.g. `grasp_tail..grasp_tail`), or `end` when
every check made passed and the task's own success measure did not. Ends with one line of
JSON. Usage: python bench/demo_success.py [--seeds 20] [--workers 2] [--tasks knot2,...]
[--takes 6] [--keep DIR] (`--keep` writes the recordings there, for the learning benches,
instead of a temporary directory).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import tempfile
from collections import Counter
from pathlib import Path

import mujoco
import numpy as np
from scipy.stats import binomtest

from workcell.demo import DemoResult, run_demos
from workcell.tasks.library import TASKS
from workcell.tasks.rehearsal import MAX_TAKES


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--tasks", default=",".join(TASKS))
    parser.add_argument("--keep", type=Path, help="keep the recordings in this directory")
    parser.add_argument("--takes", type=int, default=MAX_TAKES, help="takes at most (1: none)")
    args = parser.parse_args()
    print(f"MuJoCo {mujoco.__version__} (docs/workcell.md, 'The engine')", flush=True)
    figures: dict[str, float] = {}
    with contextlib.ExitStack() as stack:
        out = str(args.keep) if args.keep else stack.enter_context(tempfile.TemporaryDirectory())
        if args.keep:
            args.keep.mkdir(parents=True, exist_ok=True)
        for task in args.tasks.split(","):
            results: list[DemoResult] = run_demos(
                task,
                list(range(args.seeds)),
                out,
                workers=args.workers,
                max_takes=args.takes,
                on_result=lambda r: print(r.summary(), flush=True),
            )
            rate = float(np.mean([r.success for r in results]))
            # exact (Clopper-Pearson) 95 % interval: 20 seeds leave +-20 points of doubt
            ci = binomtest(sum(r.success for r in results), len(results)).proportion_ci()
            first = float(np.mean([r.success and not r.metrics["retakes"] for r in results]))
            retakes = float(np.mean([r.metrics["retakes"] for r in results]))
            sim = float(np.mean([r.duration_s for r in results]))
            # each worker has a core of its own: wall per demo is per core
            wall_per_30s = float(np.mean([r.wall_s / r.duration_s for r in results])) * 30.0
            figures[f"{task}_success_rate"] = rate
            figures[f"{task}_success_rate_ci95_low"] = ci.low
            figures[f"{task}_success_rate_ci95_high"] = ci.high
            figures[f"{task}_success_rate_without_retake"] = first
            figures[f"{task}_retakes_per_demo"] = retakes
            figures[f"{task}_sim_s_mean"] = sim
            figures[f"{task}_wall_s_per_30s_demo"] = wall_per_30s
            # where the failures ended: the checked stretch whose last take failed, or "end"
            # (every check made passed, the task's success measure did not)
            ends = Counter(r.failed_check or "end" for r in results if not r.success)
            for where, count in sorted(ends.items()):
                figures[f"{task}_failed_at_{where.replace('..', '_to_')}"] = count
            print(
                f"{task}: success {rate:.0%} over {len(results)} seeds (95 % interval "
                f"{ci.low:.0%}-{ci.high:.0%}; {first:.0%} without a "
                f"retake, {retakes:.2f} retakes per demo), {sim:.1f} s recorded on "
                f"average, {wall_per_30s:.1f} s wall per 30 s demo per core",
                flush=True,
            )
            if ends:
                listed = ", ".join(f"{where} {count}" for where, count in ends.most_common())
                print(f"{task}: failures end at {listed}", flush=True)
    rounded = {k: round(v, 4) for k, v in figures.items()}
    print(json.dumps({"mujoco_version": mujoco.__version__, **rounded}))


if __name__ == "__main__":
    main()
