"""numba kernels of the streaming recognizer's per-sample path (`learning/hmm/streaming.py`).

At 500 Hz the recognizer has 2 ms per sample, and completion needs most of it. Written as
Python floats and small numpy calls, one arm's causal features cost about 55 us per sample,
the still test 130 us per observation and a forward step tens of microseconds, most of it
interpreter and call overhead on arrays of a few hundred entries. These kernels do the same
arithmetic in the same order (no fastmath), so they agree with the batch features
(`sample_features`) and with hmmlearn to rounding.

- `causal_push`: one sample into the causal features' filter state (`CausalFeatures`);
- `still_window`: whether a window of samples held still (`learning/hmm/streaming._still`);
- `column_logsumexp`, `add_and_max`: the sparse part of one forward step and the emissions
  added to it (`ForwardFilter.step`).

Kernels take positional arguments only (numba), hence the PLR0917 exemptions.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from learning.hmm.features import (  # features.py imports this module lazily
    C0,
    FORCE_RATE_SCALE,
    GRIP_RATE_SCALE,
    KAPPA_SCALE,
    V0,
    W0,
)

# Layout of the causal features' state vector (`causal_push`): the low-passed position,
# velocity, acceleration, jerk and force (3 each), then scalars.
PF, VF, AF, JF, FF = 0, 3, 6, 9, 12
FM, FRF, GF, GRF, WF = 15, 16, 17, 18, 19
Q = 20  # the last sample's quaternion, wxyz (4)
VOX = 24  # the chain code's current lattice cell (3)
LAST_DIR = 27  # the last chain step (3)
HAS_DIR, N_SAMPLES, TURN_VALUE, N_TURNS = 30, 31, 32, 33
STATE_SIZE = 34


def new_causal_state() -> np.ndarray:
    """A state vector for `causal_push` before the first sample."""
    st = np.zeros(STATE_SIZE)
    st[Q] = 1.0
    return st


@njit(cache=True)
def causal_push(  # noqa: PLR0917
    st, ring, sums, pos, quat, force, grip, a, dt, cell_m
):
    """Take one sample into the state st (`STATE_SIZE`,), the chain-turn ring (M,) and the
    feature sums (11,) of the block so far, as `CausalFeatures.push` describes: pos (3,) m,
    quat (4,) wxyz, force (3,) N, grip the jaw opening; a the low-pass coefficient, dt s,
    cell_m the chain-code lattice cell, m. Returns the number of samples taken so far."""
    b = 1.0 - a
    px, py, pz = pos[0], pos[1], pos[2]
    qw, qx, qy, qz = quat[0], quat[1], quat[2], quat[3]
    n = st[N_SAMPLES]
    if n == 0.0:  # the filters start at the first sample, as lfilter's initial state does
        st[PF] = a * px + b * px
        st[PF + 1] = a * py + b * py
        st[PF + 2] = a * pz + b * pz
        # velocity, acceleration, jerk and the rates stay at 0 (`new_causal_state`)
        st[FF] = a * force[0] + b * force[0]
        st[FF + 1] = a * force[1] + b * force[1]
        st[FF + 2] = a * force[2] + b * force[2]
        st[FM] = math.sqrt(st[FF] * st[FF] + st[FF + 1] * st[FF + 1] + st[FF + 2] * st[FF + 2])
        st[GF] = a * grip + b * grip
        for i in range(3):
            st[VOX + i] = math.floor(st[PF + i] / cell_m)
    else:
        p_new = (px, py, pz)
        for i in range(3):
            pf = a * p_new[i] + b * st[PF + i]
            vf = a * ((pf - st[PF + i]) / dt) + b * st[VF + i]
            af = a * ((vf - st[VF + i]) / dt) + b * st[AF + i]
            st[JF + i] = a * ((af - st[AF + i]) / dt) + b * st[JF + i]
            st[PF + i] = pf
            st[VF + i] = vf
            st[AF + i] = af
        f_new = (force[0], force[1], force[2])
        for i in range(3):
            st[FF + i] = a * f_new[i] + b * st[FF + i]
        fm = math.sqrt(st[FF] * st[FF] + st[FF + 1] * st[FF + 1] + st[FF + 2] * st[FF + 2])
        st[FRF] = a * ((fm - st[FM]) / dt) + b * st[FRF]
        st[FM] = fm
        gf = a * grip + b * st[GF]
        st[GRF] = a * ((gf - st[GF]) / dt) + b * st[GRF]
        st[GF] = gf
        pw, px0, py0, pz0 = st[Q], st[Q + 1], st[Q + 2], st[Q + 3]
        dot = abs(pw * qw + px0 * qx + py0 * qy + pz0 * qz)
        # vector part of conj(q0) q1: w0 v1 - w1 v0 - v0 x v1
        ux = pw * qx - qw * px0 - (py0 * qz - pz0 * qy)
        uy = pw * qy - qw * py0 - (pz0 * qx - px0 * qz)
        uz = pw * qz - qw * pz0 - (px0 * qy - py0 * qx)
        angle = 2.0 * math.atan2(math.sqrt(ux * ux + uy * uy + uz * uz), dot)
        st[WF] = a * (angle / dt) + b * st[WF]
        moved = False
        vox = np.empty(3)
        for i in range(3):
            vox[i] = math.floor(st[PF + i] / cell_m)
            if vox[i] != st[VOX + i]:
                moved = True
        if moved:
            turned = False
            for i in range(3):
                d = 0.0
                if vox[i] > st[VOX + i]:
                    d = 1.0
                elif vox[i] < st[VOX + i]:
                    d = -1.0
                if d != st[LAST_DIR + i]:
                    turned = True
                st[LAST_DIR + i] = d
                st[VOX + i] = vox[i]
            if st[HAS_DIR] != 0.0:
                m = ring.size
                ring[int(st[N_TURNS]) % m] = 1.0 if turned else 0.0
                st[N_TURNS] += 1.0
                total = 0.0
                for k in range(min(int(st[N_TURNS]), m)):
                    total += ring[k]
                st[TURN_VALUE] = total / m
            st[HAS_DIR] = 1.0
    st[Q], st[Q + 1], st[Q + 2], st[Q + 3] = qw, qx, qy, qz
    zz = 1.0 - 2.0 * (qx * qx + qy * qy) / (qw * qw + qx * qx + qy * qy + qz * qz)
    tilt = math.acos(min(1.0, max(-1.0, -zz)))
    st[N_SAMPLES] = n + 1.0
    _add_features(st, tilt, sums)
    return n + 1.0


@njit(cache=True)
def _add_features(st, tilt, sums):
    """Add the 11 per-sample features (`FEATURE_NAMES` order) of a state after its sample to
    sums (11,)."""
    vx, vy, vz = st[VF], st[VF + 1], st[VF + 2]
    ax, ay, az = st[AF], st[AF + 1], st[AF + 2]
    jx, jy, jz = st[JF], st[JF + 1], st[JF + 2]
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    cx, cy, cz = vy * az - vz * ay, vz * ax - vx * az, vx * ay - vy * ax
    c2 = cx * cx + cy * cy + cz * cz
    kappa = math.sqrt(c2) / (speed * speed + V0 * V0) ** 1.5
    tau = (cx * jx + cy * jy + cz * jz) / (c2 + C0)
    sums[0] += math.log(speed + V0)
    sums[1] += math.log1p(kappa / KAPPA_SCALE)
    sums[2] += math.log1p(abs(tau) / KAPPA_SCALE)
    sums[3] += math.log1p(st[FM])
    sums[4] += math.asinh(st[FRF] / FORCE_RATE_SCALE)
    sums[5] += st[GF]
    sums[6] += vz
    sums[7] += st[TURN_VALUE]
    sums[8] += math.asinh(st[GRF] / GRIP_RATE_SCALE)
    sums[9] += math.log(st[WF] + W0)
    sums[10] += tilt


@njit(cache=True)
def still_window(pos, quat, oldest, extent_m, max_turn_rad):  # noqa: PLR0917
    """True when the samples pos (K, 3) m and quat (K, 4) wxyz (any norm) held still: the
    diagonal of the positions' bounding box under extent_m, and every rotation less than
    max_turn_rad from the one at index `oldest`."""
    k = pos.shape[0]
    diag2 = 0.0
    for j in range(3):
        lo = pos[0, j]
        hi = pos[0, j]
        for i in range(1, k):
            v = pos[i, j]
            lo = min(lo, v)
            hi = max(hi, v)
        diag2 += (hi - lo) * (hi - lo)
    if math.sqrt(diag2) >= extent_m:
        return False
    r = quat[oldest]
    rn = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3])
    bw, bx, by, bz = r[0] / rn, r[1] / rn, r[2] / rn, r[3] / rn
    for i in range(k):
        q = quat[i]
        qn = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        aw, ax, ay, az = q[0] / qn, q[1] / qn, q[2] / qn, q[3] / qn
        w = aw * bw + ax * bx + ay * by + az * bz
        vx = aw * bx - bw * ax - (ay * bz - az * by)
        vy = aw * by - bw * ay - (az * bx - ax * bz)
        vz = aw * bz - bw * az - (ax * by - ay * bx)
        if 2.0 * math.atan2(math.sqrt(vx * vx + vy * vy + vz * vz), abs(w)) >= max_turn_rad:
            return False
    return True


@njit(cache=True)
def column_logsumexp(la, rows, log_a, starts, out):  # noqa: PLR0917
    """out[c] = log sum_k exp(la[rows[k]] + log_a[k]) over segment c of the nonzero
    transitions (k from starts[c] to the next start), each about its own largest term; -inf
    for a segment whose terms are all -inf. (A first pass with one maximum shared by all
    states, falling back to this for columns whose sum underflows, was slower on the entry
    models: most of their states lie hundreds of nats below the best one.)"""
    n_seg = starts.size
    nnz = rows.size
    for c in range(n_seg):
        lo = starts[c]
        hi = starts[c + 1] if c + 1 < n_seg else nnz
        top = -np.inf
        for k in range(lo, hi):
            top = max(top, la[rows[k]] + log_a[k])
        if top == -np.inf:
            out[c] = -np.inf
            continue
        acc = 0.0
        for k in range(lo, hi):
            acc += math.exp(la[rows[k]] + log_a[k] - top)
        out[c] = top + math.log(acc)


@njit(cache=True)
def add_and_max(out, x):
    """out += x in place; returns the largest entry of the result (-inf if none is larger)."""
    top = -np.inf
    for i in range(out.size):
        v = out[i] + x[i]
        out[i] = v
        top = max(top, v)
    return top


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel for the argument types the recognizer
    passes, so that its first samples do not pay for it (0.3-1.5 s on first use)."""
    st, ring, sums = new_causal_state(), np.zeros(8), np.zeros(11)
    three, four = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    causal_push(st, ring, sums, three, four, three, 0.0, 0.5, 0.002, 0.002)
    still_window(np.zeros((2, 3)), np.tile(four, (2, 1)), 0, 1.0, 1.0)
    column_logsumexp(np.zeros(1), np.zeros(1, np.int64), np.zeros(1), np.zeros(1, np.int64), st)
    add_and_max(np.zeros(1), np.zeros(1))
