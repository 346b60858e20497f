"""A seed gives the same demonstration whichever kernels BLAS and numpy pick for the CPU."""

from __future__ import annotations

import os
import platform
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from workcell.exact import dot, norm
from workcell.recording import load_recording

# Another CPU, as the libraries see it: OpenBLAS's SSE3 kernels (no FMA; this machine's own are
# AVX2 or AVX-512) and numpy without its AVX-512 loops. Both run on any x86-64 CPU.
OTHER_CPU = {"OPENBLAS_CORETYPE": "Prescott", "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL"}

# numpy calls whose result can depend on the CPU's kernels (BLAS, or numpy's own SIMD loops)
CPU_DEPENDENT = re.compile(
    r"np\.(sin|cos|tan|arcsin|arccos|arctan2?|exp|expm1|log|log1p|power|angle|hypot|dot|vdot"
    r"|inner|matmul|einsum|tensordot)\(|np\.linalg\.(?!det\()| @ "
)
# The simulation and everything that steers it; recording/ only reads and writes files.
PHYSICS_PATH = [
    p
    for p in sorted((Path(__file__).parents[1] / "workcell").rglob("*.py"))
    if "recording" not in p.parts and p.name not in ("exact.py", "exact_kernels.py")
]


def test_products_and_lengths_equal_numpys() -> None:
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    v, rows = rng.normal(size=3), rng.normal(size=(7, 3))
    for exact, reference in [
        (dot(a, b), a @ b),
        (dot(a, v), a @ v),
        (dot(v, a), v @ a),
        (dot(v, v), v @ v),
        (dot(rows, a), rows @ a),
        (dot(rows, v), rows @ v),
        (norm(v), np.linalg.norm(v)),
        (norm(rows, axis=1), np.linalg.norm(rows, axis=1)),
        (norm(rows.T, axis=0), np.linalg.norm(rows, axis=1)),
    ]:
        assert np.shape(exact) == np.shape(reference)
        np.testing.assert_allclose(exact, reference, rtol=1e-14, atol=1e-15)


def test_the_physics_path_calls_no_cpu_dependent_numpy() -> None:
    # np.linalg.det stays in knot_check: it counts crossings, rounded to a whole number.
    found = [
        f"{path.name}:{k}: {line.strip()}"
        for path in PHYSICS_PATH
        for k, line in enumerate(path.read_text().splitlines(), 1)
        if CPU_DEPENDENT.search(line.split("#")[0])
    ]
    assert len(PHYSICS_PATH) > 20 and not found, found


@pytest.mark.skipif(platform.machine() != "x86_64", reason="the kernel names are x86-64 ones")
def test_a_demo_is_bit_identical_with_other_cpu_kernels(tmp_path: Path) -> None:
    runs = []
    for name, extra in (("native", {}), ("other", OTHER_CPU)):
        out = tmp_path / name
        cmd = [sys.executable, "-m", "workcell.cli", "demo", "handover", "--n", "1"]
        cmd += ["--seed", "3", "--out", str(out)]
        runs.append((out, subprocess.Popen(cmd, env={**os.environ, **extra})))
    for _, proc in runs:
        assert proc.wait(timeout=600) == 0
    native, other = (load_recording(next(out.glob("*.mcap"))) for out, _ in runs)
    assert native.samples.rows.shape == other.samples.rows.shape
    assert np.array_equal(native.samples.rows, other.samples.rows, equal_nan=True)
    assert np.array_equal(native.inputs.rows, other.inputs.rows, equal_nan=True)
