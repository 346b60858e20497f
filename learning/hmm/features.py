"""Causal per-sample features of one arm, and their block means as HMM observations.

Every quantity depends on the current and past samples only, so the streaming recognizer
(`CausalFeatures.push`, one 500 Hz sample at a time) and the batch version used for training
(`arm_observations`, vectorized with `scipy.signal.lfilter`) give the same observations.

Per sample, from one-pole low-passed (time constant `SMOOTH_TAU_S`) position, velocity,
acceleration and jerk (backward differences):

- `log_speed`: log(|v| + V0) with v in m/s;
- `log_curvature`: log1p(kappa / KAPPA_SCALE), kappa = |v x a| / (|v|^2 + V0^2)^1.5, 1/m
  (the V0 floor keeps it finite when the arm stops);
- `log_torsion`: log1p(|tau| / KAPPA_SCALE), tau = (v x a) . j / (|v x a|^2 + C0), 1/m;
- `log_force`: log1p(|f|), f the low-passed tip force, N;
- `force_rate`: asinh(d|f|/dt / FORCE_RATE_SCALE), N/s;
- `grip`: the low-passed jaw opening; `grip_rate`: asinh(its rate / GRIP_RATE_SCALE), 1/s;
- `log_angular_speed`: log(omega + W0), omega the low-passed rotation rate of the tip, rad/s;
- `tool_tilt_rad`: the angle between the tool axis (along the jaws) and straight down, rad, of
  the sample itself (turning about the vertical leaves it, as the task frame's variation does);
- `vertical_speed`: v_z, m/s (world frame: up and down are the same in every demonstration);
- `chain_turns`: the fraction of direction changes among the last `CHAIN_MEMORY` steps of the
  position's 26-connected chain code on a lattice of `CHAIN_CELL_M` (the causal chain-code
  feature: 0 on a straight run, near 1 on a tight coil).

An observation is the mean of `OBS_STEP` consecutive samples (50 Hz at 500 Hz), stamped with the
time of the block's last sample, standardized with fixed constants.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter

from learning.hmm.exceptions import HMMError

SAMPLE_DT_S = 0.002  # s, the recordings' 500 Hz sample period
SMOOTH_TAU_S = 0.04  # s, low-pass time constant (4 Hz: below the 8-12 Hz tremor band)
OBS_STEP = 10  # samples per observation (50 Hz)
V0 = 0.005  # m/s, speed floor of the curvature and the log speed
KAPPA_SCALE = 100.0  # 1/m, curvature and torsion scale (a 1 cm radius)
C0 = (V0**3 * 10.0) ** 2  # floor of |v x a|^2 in the torsion, (m^2/s^3)^2
FORCE_RATE_SCALE = 10.0  # N/s
GRIP_RATE_SCALE = 0.5  # jaw opening per second
W0 = 0.05  # rad/s, angular speed floor
CHAIN_CELL_M = 0.002  # m, chain-code lattice cell
CHAIN_MEMORY = 8  # chain steps in the turn fraction
FEATURE_NAMES = (
    "log_speed",
    "log_curvature",
    "log_torsion",
    "log_force",
    "force_rate",
    "grip",
    "vertical_speed_m_per_s",
    "chain_turns",
    "grip_rate",
    "log_angular_speed",
    "tool_tilt_rad",
)
N_FEATURES = len(FEATURE_NAMES)
# Fixed standardization (typical centre and spread of each feature on the sample recordings):
# fixed rather than refitted so that the character models stay valid as demonstrations arrive.
FEATURE_CENTER = np.array([-4.5, 0.5, 2.4, 0.4, 0.0, 0.2, 0.0, 0.7, 0.0, -2.2, 0.3])
FEATURE_SCALE = np.array([1.0, 0.5, 1.6, 0.5, 0.3, 0.2, 0.01, 0.25, 0.5, 1.2, 0.5])


def standardize(x: npt.ArrayLike) -> np.ndarray:
    """Features (..., F) centred and scaled with `FEATURE_CENTER` and `FEATURE_SCALE`."""
    return (np.asarray(x, dtype=np.float64) - FEATURE_CENTER) / FEATURE_SCALE


@dataclass(frozen=True)
class Observations:
    """HMM observations of one arm: t (T,) s, block-end times; x (T, F) standardized features."""

    t: np.ndarray
    x: np.ndarray


def _alpha(dt: float) -> float:
    return dt / (SMOOTH_TAU_S + dt)


def _lowpass(x: np.ndarray, a: float, first: np.ndarray) -> np.ndarray:
    """y_k = y_{k-1} + a (x_k - y_{k-1}) along axis 0, with y_0 = a x_0 + (1 - a) first."""
    zi = ((1.0 - a) * np.reshape(first, x.shape[1:]))[None, ...]
    y, _ = lfilter([a], [1.0, -(1.0 - a)], x, axis=0, zi=zi)
    return np.asarray(y)


def _diff(x: np.ndarray, dt: float) -> np.ndarray:
    """Backward difference / dt, 0 at the first sample."""
    return np.concatenate([np.zeros_like(x[:1]), np.diff(x, axis=0)]) / dt


def chain_turns(pos: np.ndarray) -> np.ndarray:
    """(N,) turn fraction of the causal chain code of low-passed positions (N, 3), m."""
    vox = np.floor(pos / CHAIN_CELL_M).astype(np.int64)
    out = np.zeros(len(pos))
    moves = np.flatnonzero(np.any(vox[1:] != vox[:-1], axis=1)) + 1
    turns: deque[float] = deque(maxlen=CHAIN_MEMORY)
    last: tuple[int, ...] | None = None
    value, prev = 0.0, 0
    for k in moves:
        out[prev:k] = value
        d = tuple(np.sign(vox[k] - vox[k - 1]).tolist())
        if last is not None:
            turns.append(float(d != last))
            value = sum(turns) / CHAIN_MEMORY
        last, prev = d, int(k)
    out[prev:] = value
    return out


def rotation_angles(quat: np.ndarray) -> np.ndarray:
    """(N,) angle between consecutive unit quaternions (N, 4) wxyz, rad (0 first)."""
    q0, q1 = quat[:-1], quat[1:]
    dot = np.abs(np.einsum("ij,ij->i", q0, q1))
    vec = q0[:, :1] * q1[:, 1:] - q1[:, :1] * q0[:, 1:] - np.cross(q0[:, 1:], q1[:, 1:])
    return np.concatenate([[0.0], 2.0 * np.arctan2(np.linalg.norm(vec, axis=1), dot)])


def tool_tilt(quat: np.ndarray) -> np.ndarray:
    """(N,) angle between the tool axis (the tip frame's z, along the jaws) and straight down,
    rad, of orientations (N, 4) wxyz (any norm): 0 with the jaws pointing down."""
    q = np.asarray(quat, dtype=np.float64)
    zz = 1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2) / np.sum(q**2, axis=1)
    return np.arccos(np.clip(-zz, -1.0, 1.0))


def sample_features(
    pos: npt.ArrayLike,
    quat: npt.ArrayLike,
    force: npt.ArrayLike,
    grip: npt.ArrayLike,
    *,
    dt: float = SAMPLE_DT_S,
) -> np.ndarray:
    """(N, F) causal per-sample features (module docstring) of one arm.

    Args:
        pos: (N, 3) tip positions, m.
        quat: (N, 4) tip orientations, wxyz.
        force: (N, 3) tip forces, N.
        grip: (N,) jaw opening.
        dt: sample period, s.
    """
    p = np.asarray(pos, dtype=np.float64)
    f = np.asarray(force, dtype=np.float64)
    q = np.asarray(quat, dtype=np.float64)
    g = np.asarray(grip, dtype=np.float64).reshape(-1)
    n = len(p)
    if p.shape != (n, 3) or f.shape != (n, 3) or q.shape != (n, 4) or g.shape != (n,) or n < 1:
        raise HMMError(
            f"pos {p.shape} and force {f.shape} must be (N, 3), quat {q.shape} (N, 4), "
            f"grip {g.shape} (N,)"
        )
    a = _alpha(dt)
    pf = _lowpass(p, a, p[0])
    vf = _lowpass(_diff(pf, dt), a, np.zeros(3))
    af = _lowpass(_diff(vf, dt), a, np.zeros(3))
    jf = _lowpass(_diff(af, dt), a, np.zeros(3))
    ff = _lowpass(f, a, f[0])
    fm = np.linalg.norm(ff, axis=1)
    frf = _lowpass(_diff(fm, dt), a, np.zeros(()))
    gf = _lowpass(g, a, g[0])
    grf = _lowpass(_diff(gf, dt), a, np.zeros(()))
    wf = _lowpass(rotation_angles(q) / dt, a, np.zeros(()))
    speed = np.linalg.norm(vf, axis=1)
    cross = np.cross(vf, af)
    kappa = np.linalg.norm(cross, axis=1) / (speed**2 + V0**2) ** 1.5
    tau = np.einsum("ij,ij->i", cross, jf) / (np.einsum("ij,ij->i", cross, cross) + C0)
    return np.column_stack(
        [
            np.log(speed + V0),
            np.log1p(kappa / KAPPA_SCALE),
            np.log1p(np.abs(tau) / KAPPA_SCALE),
            np.log1p(fm),
            np.arcsinh(frf / FORCE_RATE_SCALE),
            gf,
            vf[:, 2],
            chain_turns(pf),
            np.arcsinh(grf / GRIP_RATE_SCALE),
            np.log(wf + W0),
            tool_tilt(q),
        ]
    )


def arm_observations(
    t: npt.ArrayLike,
    pos: npt.ArrayLike,
    quat: npt.ArrayLike,
    force: npt.ArrayLike,
    grip: npt.ArrayLike,
    *,
    dt: float = SAMPLE_DT_S,
) -> Observations:
    """Block means of `sample_features` over `OBS_STEP` samples (an incomplete last block is
    dropped), stamped with the time (s) of each block's last sample."""
    tt = np.asarray(t, dtype=np.float64)
    x = sample_features(pos, quat, force, grip, dt=dt)
    if tt.shape != (len(x),):
        raise HMMError(f"t {tt.shape} must have one time per sample ({len(x)})")
    m = len(x) // OBS_STEP
    blocks = x[: m * OBS_STEP].reshape(m, OBS_STEP, -1).mean(axis=1)
    return Observations(tt[OBS_STEP - 1 : m * OBS_STEP : OBS_STEP], standardize(blocks))


class CausalFeatures:
    """The same features, one sample at a time: `push` returns an observation every
    `OBS_STEP` samples and None in between. The filters run in a compiled kernel
    (`learning/hmm/stream_kernels.causal_push`), the same arithmetic as `sample_features`."""

    def __init__(self, *, dt: float = SAMPLE_DT_S) -> None:
        from learning.hmm import stream_kernels  # it reads this module's constants

        self._kernels = stream_kernels
        self.dt = dt
        self.a = _alpha(dt)
        self._state = stream_kernels.new_causal_state()
        self._turns = np.zeros(CHAIN_MEMORY)
        self._sum = np.zeros(N_FEATURES)

    @property
    def n(self) -> int:
        """Samples taken so far."""
        return int(self._state[self._kernels.N_SAMPLES])

    def push(
        self, pos: npt.ArrayLike, quat: npt.ArrayLike, force: npt.ArrayLike, grip: float
    ) -> np.ndarray | None:
        """Take one sample (pos (3,) m, quat (4,) wxyz, force (3,) N, jaw opening); every
        `OBS_STEP` samples returns an observation (F,)."""
        n = self._kernels.causal_push(
            self._state,
            self._turns,
            self._sum,
            np.asarray(pos, dtype=np.float64).reshape(3),
            np.asarray(quat, dtype=np.float64).reshape(4),
            np.asarray(force, dtype=np.float64).reshape(3),
            float(grip),
            self.a,
            self.dt,
            CHAIN_CELL_M,
        )
        if int(n) % OBS_STEP:
            return None
        out = (self._sum / OBS_STEP - FEATURE_CENTER) / FEATURE_SCALE
        self._sum[:] = 0.0
        return out
