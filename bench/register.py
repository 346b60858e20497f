"""Time of the registration NLP (casadi + ipopt, built once) beside the closed form (Kabsch and
Umeyama) on 500 matched points, and the largest RMSD difference between the two.

Seeded random point sets (a tenth of them planar, where a reflection fits as well as the
rotation), random rotations, translations, scales and 2 mm of noise. Figures: building the NLP
(once per process), the median solve from the closed-form start and from a start perturbed by
0.3 rad, 1 cm and 10 % of scale, the median closed form. Ends with one JSON line.
"""

from __future__ import annotations

import json
import statistics
import time

import numpy as np
from scipy.spatial.transform import Rotation

from learning import registration
from learning.registration import Registration, closed_form, register

POINTS = 500
CASES = 40


def main() -> None:
    start = time.perf_counter()
    registration._solver()
    build_s = time.perf_counter() - start
    print(f"NLP build (once): {build_s * 1e3:.1f} ms")
    rng = np.random.default_rng(0)
    times: dict[str, list[float]] = {"closed_form": [], "nlp": [], "nlp_far_start": []}
    worst = 0.0
    reflections = 0
    fallbacks = 0
    for k in range(CASES):
        a = rng.normal(0.0, 0.05, (POINTS, 3))
        if k % 10 == 0:
            a[:, 2] = 0.0
        scale = k % 2 == 1
        c = rng.uniform(0.5, 2.0) if scale else 1.0
        rot = Rotation.random(random_state=k).as_matrix()
        b = c * a @ rot.T + rng.normal(0.0, 0.5, 3) + rng.normal(0.0, 0.002, a.shape)
        t0 = time.perf_counter()
        ref = closed_form(a, b, scale=scale)
        times["closed_form"].append(time.perf_counter() - t0)
        off = Rotation.from_rotvec(rng.normal(0.0, 0.3, 3)).as_matrix()
        far = Registration(off @ ref.rotation, ref.translation + 0.01, 1.1 * ref.scale, 0.0, "")
        for key, initial in (("nlp", None), ("nlp_far_start", far)):
            t0 = time.perf_counter()
            got = register(a, b, scale=scale, initial=initial)
            times[key].append(time.perf_counter() - t0)
            worst = max(worst, abs(got.rmsd - ref.rmsd))
            reflections += int(np.linalg.det(got.rotation) < 0)
            fallbacks += int(got.solver != "ipopt")
    med = {k: statistics.median(v) for k, v in times.items()}
    for key, value in med.items():
        print(f"{key}: {value * 1e3:.3f} ms median of {CASES}")
    print(f"largest |RMSD(nlp) - RMSD(closed form)|: {worst:.2e} m")
    print(f"reflections returned: {reflections}, closed-form fallbacks: {fallbacks}")
    print(
        json.dumps(
            {
                "points": POINTS,
                "cases": CASES,
                "units": "ms",
                "nlp_build_ms": round(build_s * 1e3, 2),
                "median_ms": {k: round(v * 1e3, 4) for k, v in med.items()},
                "nlp_vs_closed_form": round(med["nlp"] / med["closed_form"], 1),
                "nlp_far_start_vs_closed_form": round(med["nlp_far_start"] / med["closed_form"], 1),
                "max_rmsd_difference_m": worst,
                "reflections": reflections,
                "fallbacks": fallbacks,
            }
        )
    )


if __name__ == "__main__":
    main()
