"""Rigid (optionally similarity) registration of matched point sets: the paper's nonlinear
program with casadi, and the closed-form optimum (Kabsch / Umeyama) as reference and start.

The NLP (docs/learning-alignment.md): decision variables a homogeneous transform
T = [[c R, t], [0, 1]] (R 3x3, t 3, scale c fixed to 1 unless `scale=True`); the residual of
matched pair i is the homogeneous vector T [a_i; 1] - [b_i; 1] (its last entry is 0); minimize
the sum of squared residuals subject to R^T R = I (the 6 upper-triangle equalities). The sum
expands exactly into the point sets' moments (sum a a^T, sum a b^T, ...), which enter as NLP
parameters, so one NLP serves any number of points and is built once per process.

Reflections: R^T R = I also holds for det R = -1, and for planar point sets a reflection fits as
well as the rotation. The solver starts at the closed-form rotation (det +1, the determinant-
corrected SVD) and stays on that component; a result with det R < 0 or a failed solve falls back
to the closed form, so a reflection is never returned.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import numpy.typing as npt

from learning.exceptions import LearningError
from learning.preprocess import as_samples

IPOPT_TOL = 1e-12  # ipopt convergence tolerance, normalized units (points scaled to unit RMS)
# ipopt outcomes accepted; "search direction too small" is convergence to rounding level (it is
# what ipopt reports when started at the optimum).
CONVERGED = {"Solve_Succeeded", "Solved_To_Acceptable_Level", "Search_Direction_Becomes_Too_Small"}


class RegistrationError(LearningError):
    """Registration inputs are unusable: mismatched or too few points."""


@dataclass(frozen=True)
class Registration:
    """Transform mapping points A onto B: b ~ scale * rotation @ a + translation.

    Attributes:
        rotation: (3, 3) proper rotation (det +1), B's frame from A's frame.
        translation: (3,) in B's unit (m).
        scale: uniform scale (1 unless estimated).
        rmsd: root mean square distance of the mapped A to B, B's unit (m).
        solver: "ipopt" or "closed_form" (the fallback; also the reference).
    """

    rotation: np.ndarray
    translation: np.ndarray
    scale: float
    rmsd: float
    solver: str

    def apply(self, points: npt.ArrayLike) -> np.ndarray:
        """(N, 3) points of A mapped into B."""
        return (
            self.scale * np.asarray(points, dtype=np.float64) @ self.rotation.T + self.translation
        )


def _pairs(a: npt.ArrayLike, b: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    pa = as_samples(a, min_samples=3, name="points a")
    pb = as_samples(b, min_samples=3, name="points b")
    if pa.shape != pb.shape or pa.shape[1] != 3:
        raise RegistrationError(
            f"need two (N, 3) arrays of matched points, got {pa.shape}, {pb.shape}"
        )
    return pa, pb


def _rmsd(pa: np.ndarray, pb: np.ndarray, r: np.ndarray, t: np.ndarray, c: float) -> float:
    return float(np.sqrt(np.mean(np.sum((c * pa @ r.T + t - pb) ** 2, axis=1))))


def closed_form(a: npt.ArrayLike, b: npt.ArrayLike, *, scale: bool = False) -> Registration:
    """Kabsch (rigid) or Umeyama (with uniform scale) least-squares transform of A onto B.

    The SVD's determinant correction makes R a rotation even where a reflection fits better.
    """
    pa, pb = _pairs(a, b)
    ma, mb = pa.mean(axis=0), pb.mean(axis=0)
    qa, qb = pa - ma, pb - mb
    u, sv, vt = np.linalg.svd(qa.T @ qb)
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    corr = np.array([1.0, 1.0, d])
    r = vt.T @ np.diag(corr) @ u.T
    c = float(np.sum(sv * corr) / np.sum(qa**2)) if scale else 1.0
    t = mb - c * r @ ma
    return Registration(r, t, c, _rmsd(pa, pb, r, t, c), "closed_form")


@functools.cache
def _solver() -> ca.Function:
    """The NLP, built once (60-150 ms); parameters are the moments of the matched points."""
    rot = ca.SX.sym("R", 3, 3)
    t = ca.SX.sym("t", 3)
    c = ca.SX.sym("c")
    saa = ca.SX.sym("Saa", 3, 3)  # sum a a^T
    sab = ca.SX.sym("Sab", 3, 3)  # sum a b^T
    sa = ca.SX.sym("Sa", 3)
    sb = ca.SX.sym("Sb", 3)
    sbb = ca.SX.sym("Sbb")
    n = ca.SX.sym("N")
    rtr = rot.T @ rot
    # sum |c R a_i + t - b_i|^2 expanded (exact for any R, orthonormal or not)
    f = (
        c**2 * ca.trace(rtr @ saa)
        + n * ca.dot(t, t)
        + sbb
        + 2 * c * ca.dot(t, rot @ sa)
        - 2 * c * ca.trace(rot @ sab)
        - 2 * ca.dot(t, sb)
    )
    g = ca.vertcat(*[rtr[i, j] - (1.0 if i == j else 0.0) for i in range(3) for j in range(i, 3)])
    x = ca.vertcat(ca.reshape(rot, 9, 1), t, c)
    p = ca.vertcat(ca.reshape(saa, 9, 1), ca.reshape(sab, 9, 1), sa, sb, sbb, n)
    opts: dict[str, Any] = {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "ipopt.tol": IPOPT_TOL,
        "ipopt.max_iter": 200,
    }
    return ca.nlpsol("registration", "ipopt", {"x": x, "f": f, "g": g, "p": p}, opts)


def register(
    a: npt.ArrayLike,
    b: npt.ArrayLike,
    *,
    scale: bool = False,
    initial: Registration | None = None,
) -> Registration:
    """The paper's NLP: least-squares transform of matched points A (N, 3) onto B (N, 3).

    Args:
        a, b: matched points, same unit (m).
        scale: also estimate a uniform scale (the paper's future work).
        initial: start of the solver; default the closed form (see the module docstring).

    Returns:
        The transform; never a reflection.
    """
    pa, pb = _pairs(a, b)
    ref = closed_form(pa, pb, scale=scale)
    start = ref if initial is None else initial
    # Centre on A's and B's means and scale by A's RMS radius: moments of order 1.
    ma, mb = pa.mean(axis=0), pb.mean(axis=0)
    size = float(np.sqrt(np.mean(np.sum((pa - ma) ** 2, axis=1)))) or 1.0
    qa, qb = (pa - ma) / size, (pb - mb) / size
    params = np.concatenate(
        [
            (qa.T @ qa).ravel(order="F"),
            (qa.T @ qb).ravel(order="F"),
            qa.sum(axis=0),
            qb.sum(axis=0),
            [np.sum(qb**2), pa.shape[0]],
        ]
    )
    # Initial transform in the normalized frame: b' = c R a' + (c R ma + t - mb) / size.
    t0 = (start.scale * start.rotation @ ma + start.translation - mb) / size
    x0 = np.concatenate([start.rotation.ravel(order="F"), t0, [start.scale]])
    lo_c, hi_c = (1e-9, np.inf) if scale else (1.0, 1.0)
    lbx = np.concatenate([np.full(12, -np.inf), [lo_c]])
    ubx = np.concatenate([np.full(12, np.inf), [hi_c]])
    solver = _solver()
    sol = solver(x0=x0, p=params, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
    x = np.asarray(sol["x"]).ravel()
    r = x[:9].reshape(3, 3, order="F")
    c = float(x[12])
    if solver.stats()["return_status"] not in CONVERGED or np.linalg.det(r) <= 0:
        return ref
    t = size * x[9:12] + mb - c * r @ ma
    return Registration(r, t, c, _rmsd(pa, pb, r, t, c), "ipopt")
