"""Boundary F1 within 150 ms of learning.segmentation beside ruptures, on scripted demos.

Reads every recording in the given directories (default recordings/samples), strips the labels,
detects primitive boundaries from both arms' tip positions, jaw openings and forces, and scores
them against the scripted boundaries (every start and end of the steps, or of the phases in
recordings without steps) with one-to-one matching within
BOUNDARY_TOLERANCE_S. The reference, in the same run, is ruptures' PELT with the RBF kernel on
the same signals: per arm the low-passed tip speed, the jaw opening and the force magnitude,
downsampled to REFERENCE_RATE_HZ and standardized per channel; penalty by a fixed rule stated
here, not tuned per demo: BIC-like, `log(n)` per change (n samples after downsampling; the RBF
cost is bounded by 1 per sample, so channels do not scale it).
Prints one line per demo, one per task and overall, then one JSON line.
Usage: python bench/segmentation.py [DIR ...]
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import time
from collections import defaultdict
from collections.abc import Mapping
from typing import Any

import numpy as np
import ruptures
from scipy.signal import butter, sosfiltfilt

from learning.boundary_metrics import BOUNDARY_TOLERANCE_S, BoundaryScore, score_boundaries
from learning.segmentation import SPEED_CUTOFF_HZ, detect_boundaries
from workcell.demo import scripted_primitives
from workcell.recording import load_recording

ARMS = ("left", "right")
REFERENCE_RATE_HZ = 25.0  # Hz, ruptures' input rate (PELT-RBF is quadratic in samples)
REFERENCE_MIN_SIZE_S = 0.1  # s, shortest segment ruptures may return


def true_boundaries(labels: Mapping[str, Any]) -> np.ndarray:
    """Every scripted primitive's start and end, s (evaluation only): the steps of the phases
    where the recording has them, else the phases."""
    return np.unique(
        [p[k] for p in scripted_primitives(dict(labels)) for k in ("start_s", "end_s")]
    )


def ours(rec) -> np.ndarray:  # noqa: ANN001 - a workcell Recording
    s = rec.samples
    seg = detect_boundaries(
        s.t,
        [s.field(f"{a}/tip_pos") for a in ARMS],
        grips=[s.field(f"{a}/grip") for a in ARMS],
        forces=[s.field(f"{a}/force") for a in ARMS],
    )
    return seg.boundaries


def reference(rec) -> np.ndarray:  # noqa: ANN001
    s = rec.samples
    t = s.t
    rate = (len(t) - 1) / (t[-1] - t[0])
    sos = butter(4, SPEED_CUTOFF_HZ, fs=rate, output="sos")
    channels = []
    for a in ARMS:
        pos = sosfiltfilt(sos, s.field(f"{a}/tip_pos"), axis=0)
        channels.append(np.linalg.norm(np.gradient(pos, t, axis=0), axis=1))
        channels.append(s.field(f"{a}/grip"))
        channels.append(np.linalg.norm(s.field(f"{a}/force"), axis=1))
    step = max(1, int(round(rate / REFERENCE_RATE_HZ)))
    signal = np.stack(channels, axis=1)[::step]
    std = signal.std(axis=0)
    signal = (signal - signal.mean(axis=0)) / np.where(std > 0, std, 1.0)
    n = len(signal)
    min_size = max(2, int(round(REFERENCE_MIN_SIZE_S * REFERENCE_RATE_HZ)))
    algo = ruptures.Pelt(model="rbf", min_size=min_size, jump=1).fit(signal)
    bkps = algo.predict(pen=float(np.log(n)))[:-1]  # the last is the end of the signal
    return t[::step][np.asarray(bkps, dtype=int)] if bkps else np.empty(0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "dirs", nargs="*", default=["recordings/samples"], help="directories of recordings"
    )
    dirs = parser.parse_args().dirs
    files = sorted(f for d in dirs for f in glob.glob(os.path.join(d, "*.mcap")))
    if not files:  # no data is no score, not a perfect one
        parser.error(f"no .mcap recordings in {', '.join(dirs)}")
    per_task: dict[str, list[BoundaryScore]] = defaultdict(lambda: [BoundaryScore(0, 0, 0)] * 2)
    times = [0.0, 0.0]
    for f in files:
        rec = load_recording(f)
        truth = true_boundaries(rec.metadata.labels)
        task = rec.metadata.labels["skill"]
        bare = rec.without_labels()
        scores = []
        for k, method in enumerate((ours, reference)):
            t0 = time.perf_counter()
            found = method(bare)
            times[k] += time.perf_counter() - t0
            scores.append(score_boundaries(found, truth, tolerance_s=BOUNDARY_TOLERANCE_S))
        a, b = per_task[task]
        per_task[task] = [a + scores[0], b + scores[1]]
        print(
            f"{os.path.basename(f):28s} true {scores[0].actual:2d}  ours {scores[0].detected:2d} "
            f"F1 {scores[0].f1:.3f}  ruptures {scores[1].detected:2d} F1 {scores[1].f1:.3f}"
        )
    total = [BoundaryScore(0, 0, 0), BoundaryScore(0, 0, 0)]
    figures: dict[str, object] = {"tolerance_s": BOUNDARY_TOLERANCE_S, "demos": len(files)}
    for task, (a, b) in sorted(per_task.items()):
        total = [total[0] + a, total[1] + b]
        print(
            f"task {task:14s} ours P {a.precision:.3f} R {a.recall:.3f} F1 {a.f1:.3f} | "
            f"ruptures P {b.precision:.3f} R {b.recall:.3f} F1 {b.f1:.3f}"
        )
        figures[f"{task}_f1_ours"] = round(a.f1, 3)
        figures[f"{task}_f1_ruptures"] = round(b.f1, 3)
    a, b = total
    print(
        f"overall             ours P {a.precision:.3f} R {a.recall:.3f} F1 {a.f1:.3f} | "
        f"ruptures P {b.precision:.3f} R {b.recall:.3f} F1 {b.f1:.3f}"
    )
    figures.update(
        f1_ours=round(a.f1, 3),
        precision_ours=round(a.precision, 3),
        recall_ours=round(a.recall, 3),
        f1_ruptures=round(b.f1, 3),
        precision_ruptures=round(b.precision, 3),
        recall_ruptures=round(b.recall, 3),
        seconds_ours=round(times[0], 3),
        seconds_ruptures=round(times[1], 3),
    )
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
