"""Where scripted knots are lost: the threading proxy at the end of each step of the tie.

For every knot recording in the given directories (`knot1_*.mcap`, `knot2_*.mcap`), restores
the simulation at the end of each step from the tail grasp on (`workcell.tie_stages`) and
prints a row per demonstration: the proxy per step (3 or more threaded, 1 not, 0 no tail
held), the bead the wound jaws took and how far along them (mm from their pivot; the ends are
at 10 mm), and whether it tied. Then, per task, how many were threaded at each step's end,
how many had the thread itself knotted there (`k` after a row's proxy: the measure once the
loops are off the jaws, where the proxy reads 0 if the wound jaws drop the tail), and how
many tails were taken within 1 mm of the jaw ends (`END_ZONE_M`), where a single loop's strip
sweeps them out (docs/demonstrations.md). Ends with one line of JSON.

Make first takes with `workcell demo knot1 --n 20 --seed 0 --takes 1 --out DIR`: with takes,
a recording holds only the take that stands.
Usage: python bench/tie_stages.py DIR [DIR ...]
"""

from __future__ import annotations

import argparse
import glob
import json
import os
from collections import defaultdict

from workcell.recording import load_recording
from workcell.thread_monitor import JAW_LENGTH
from workcell.tie_stages import TIE_STEPS, read_tie_stages

END_ZONE_M = 0.001  # m from the jaw ends within which a taken tail counts as at the ends


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dirs", nargs="+", help="directories of knot recordings")
    dirs = parser.parse_args().dirs
    files = sorted(
        f for d in dirs for task in ("knot1", "knot2") for f in glob.glob(f"{d}/{task}_*.mcap")
    )
    if not files:
        parser.error(f"no knot1_*.mcap or knot2_*.mcap recordings in {', '.join(dirs)}")
    short = [s.split(".")[-1] for s in TIE_STEPS]
    print(f"{'recording':26s} " + " ".join(f"{s[:8]:>8s}" for s in short) + "  tail   tied")
    threaded: dict[str, dict[str, int]] = defaultdict(lambda: dict.fromkeys(TIE_STEPS, 0))
    knotted: dict[str, dict[str, int]] = defaultdict(lambda: dict.fromkeys(TIE_STEPS, 0))
    counts: dict[str, dict[str, int]] = defaultdict(lambda: {"demos": 0, "tied": 0, "ends": 0})
    for f in files:
        rec = load_recording(f)
        task = rec.metadata.labels["skill"]
        readings = {r.step: r for r in read_tie_stages(rec)}
        cells = []
        for step in TIE_STEPS:
            r = readings.get(step)
            if r is None:
                cells.append("-")
                continue
            cells.append(f"{r.threaded_determinant}{'k' if r.knotted else ''}")
            threaded[task][step] += r.threaded_determinant >= 3
            knotted[task][step] += r.knotted
        grasp = readings.get(TIE_STEPS[0])
        tail = "-"
        if grasp is not None and grasp.tail_depth_m is not None:
            tail = f"{max(grasp.wound_beads)}@{grasp.tail_depth_m * 1e3:.1f}"
            counts[task]["ends"] += grasp.tail_depth_m > JAW_LENGTH - END_ZONE_M
        tied = bool(rec.metadata.labels.get("success", {}).get("success"))
        counts[task]["demos"] += 1
        counts[task]["tied"] += tied
        print(
            f"{os.path.basename(f):26s} "
            + " ".join(f"{c:>8s}" for c in cells)
            + f"  {tail:>7s} {'TIED' if tied else ''}"
        )
    figures: dict[str, object] = {}
    for task in sorted(counts):
        c = counts[task]
        row = ", ".join(f"{s} {threaded[task][step]}" for s, step in zip(short, TIE_STEPS))
        knots = ", ".join(f"{s} {knotted[task][step]}" for s, step in zip(short, TIE_STEPS))
        print(
            f"{task}: of {c['demos']}, threaded at the end of {row}; knotted at the end of "
            f"{knots}; tied {c['tied']}; tail taken within {END_ZONE_M * 1e3:.0f} mm of the "
            f"jaw ends {c['ends']}"
        )
        figures[f"{task}_demos"] = c["demos"]
        figures[f"{task}_tied"] = c["tied"]
        figures[f"{task}_tail_at_jaw_ends"] = c["ends"]
        for s, step in zip(short, TIE_STEPS):
            figures[f"{task}_threaded_after_{s}"] = threaded[task][step]
            figures[f"{task}_knotted_after_{s}"] = knotted[task][step]
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
