"""Primitive boundaries from anomalies of the motion, the gripper and the forces.

Cues, each found with a threshold taken from the demonstration itself:

- dwell: every arm still (low-passed tip speed below `STILL_FRACTION` of the robust peak speed
  of the demonstration so far, `_running_peak`) for at least `MIN_DWELL_S`; its edges are the
  stop and the restart, the restart walked back to where the speed began to rise (no lower
  than `ONSET_FRACTION` of the still speed: a slow move crosses the still speed late). Two
  dwells are one when what moves between them is a jolt (shorter than `MERGE_GAP_S`) or a
  correction (no arm travels `MIN_MOVE_M`);
- gripper: the jaw opening crossing half-way between its robust closed and open levels (of the
  demonstration so far, `jaw_levels`), with hysteresis; a closing ends a primitive when the
  jaws have closed, an opening starts one;
- force: the force magnitude crossing median + `MAD_K` x MAD (onset) and back (release);
- turn: peaks of the path curvature of moving stretches above median + `MAD_K` x MAD;
- handoff (optional, `handoffs=True`): one arm stops (or starts) while another keeps moving, so
  there is no moment when every arm is still (the weakest cue in the non-maximum suppression).

Fusion (docs/learning-segmentation.md): the dwell edges and the gripper events (and the
handoffs, when asked for) make the boundaries. A jaw closing inside a dwell means the stop
before it belongs to the closing primitive: the stop is dropped and the closed jaws end the
primitive. A jaw closing while moving readies the jaws on the way and is no boundary. A jaw
opening starts the next primitive: inside a dwell, the restart after it is dropped. Force and
turn events are kept as evidence (`Segmentation.cues`); on the scripted demonstrations they
fall inside primitives (a pull tightening the thread, a via point), so they are not boundaries
on their own.
Boundaries closer than `MIN_PRIMITIVE_S` are merged (non-maximum suppression by cue strength).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.ndimage import median_filter
from scipy.signal import butter, sosfiltfilt

from learning.exceptions import LearningError

SPEED_CUTOFF_HZ = 3.0  # Hz, zero-phase low-pass of the tips: below the 8-12 Hz tremor band
STILL_FRACTION = 0.05  # of the robust peak speed: below it an arm is still
PEAK_PERCENTILE = 95.0  # percentile of the speed taken as the demonstration's peak ...
PEAK_WARMUP_S = 2.0  # ... over the samples so far, at least the first this many seconds
PEAK_STEP_S = 0.1  # s between re-readings of that peak
MIN_DWELL_S = 0.03  # s, shortest dwell; the instant zero between two sub-moves is shorter
MIN_PRIMITIVE_S = 0.1  # s, boundaries closer than this are one boundary
GRIP_HYSTERESIS = 0.15  # fraction of the closed-open range around the half-way level
GRIP_SETTLED = 1e-4  # of the closed-open range per sample: the ramp has stopped
GRIP_MIN_RANGE = 0.2  # of the full opening: a smaller closed-open range is no opening yet (jaws
# closed on the thread read 0.02-0.05 as they squeeze it)
GRIP_MEDIAN_S = 0.5  # s, median filter of the opening before its levels: a spike or the ringing
# of a fast opening (0.67-0.8 for about 1 s before it settles at 0.55) is no level
MERGE_GAP_S = (
    0.15  # s, a movement this short between two dwells is a jolt (contact), not a primitive
)
MIN_MOVE_M = 0.005  # m, a movement between two dwells shorter than this (every arm's path) is a
# correction inside a primitive (an aim, a servo step, a nudge), not a primitive: about the
# length of the instrument's jaws
ONSET_FRACTION = 0.25  # of the still speed: a restart is timed where the speed began to rise,
# walking back from the still-speed crossing no lower than this (not into a rest's noise)
MAD_K = 5.0  # robust threshold median + k * MAD for the force and curvature cues
MAD_TO_SIGMA = 1.4826  # MAD of a normal distribution times this is its standard deviation

# Strength of each cue in the non-maximum suppression (a gripper event is sharper than a dwell).
CUE_RANK = {"grip_open": 3, "grip_closed": 3, "restart": 2, "stop": 1, "handoff": 0}


@dataclass(frozen=True)
class Segmentation:
    """Boundaries of one demonstration and the evidence behind them.

    Attributes:
        boundaries: (K,) sorted boundary times, s.
        kinds: the cue that placed each boundary ("stop", "restart", "grip_open", "grip_closed",
            "handoff").
        dwells: (D, 2) start and end times of the dwells, s.
        speed_threshold: the still speed at the end of the demonstration (it is read from the
            demonstration so far), m/s.
        cues: every cue's event times, s, including those not used as boundaries (a dwell's
            stop and restart as the still-speed crossings, before the restart's walk back).
    """

    boundaries: np.ndarray
    kinds: tuple[str, ...]
    dwells: np.ndarray
    speed_threshold: float
    cues: dict[str, np.ndarray] = field(default_factory=dict)


def robust_threshold(x: npt.ArrayLike, k: float = MAD_K) -> float:
    """median + k * (scaled) MAD of `x`: an outlier level that adapts to the signal."""
    v = np.asarray(x, dtype=float)
    med = float(np.median(v))
    return med + k * MAD_TO_SIGMA * float(np.median(np.abs(v - med)))


def _runs(mask: np.ndarray) -> np.ndarray:
    """(R, 2) start and end (exclusive) indices of the True runs of a boolean array."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.stack([np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)], axis=1)


def _lowpass(x: np.ndarray, rate_hz: float, cutoff_hz: float) -> np.ndarray:
    sos = butter(4, cutoff_hz, fs=rate_hz, output="sos")
    return np.asarray(sosfiltfilt(sos, x, axis=0))


def _check_channel(x: npt.ArrayLike, n: int, width: int | None, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    shape_ok = a.shape == (n,) if width is None else a.shape == (n, width)
    if not shape_ok:
        want = f"({n},)" if width is None else f"({n}, {width})"
        raise LearningError(f"{name} should have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise LearningError(f"{name} has non-finite values")
    return a


def grip_events(t: np.ndarray, grip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) when the jaws have settled closed and when they start opening.

    The levels are the closed and open levels of the demonstration so far (`jaw_levels`); a
    closing or opening is a crossing of half-way with `GRIP_HYSTERESIS` either side. A closing
    is timed where the opening stops falling (it settles on the thread or at the stop), an
    opening where it starts rising, both walking from the crossing along the monotone stretch
    of the ramp.
    """
    lo, hi = jaw_levels(t, grip)
    span = hi - lo  # at least GRIP_MIN_RANGE everywhere (jaw_levels)
    mid, band = 0.5 * (lo + hi), GRIP_HYSTERESIS * span
    still = GRIP_SETTLED * span  # per sample: less change than this is no motion
    closings: list[float] = []
    openings: list[float] = []
    n = len(grip)
    state = "open" if grip[0] > mid[0] else "closed"
    for i in range(1, n):
        if state == "open" and grip[i] < mid[i] - band[i]:
            state = "closed"
            j = i
            while j + 1 < n and grip[j] - grip[j + 1] > still[i]:
                j += 1
            closings.append(float(t[j]))
        elif state == "closed" and grip[i] > mid[i] + band[i]:
            state = "open"
            j = i
            while j > 0 and grip[j] - grip[j - 1] > still[i]:
                j -= 1
            openings.append(float(t[j]))
    return np.asarray(closings), np.asarray(openings)


def _curvature_peaks(
    t: np.ndarray, pos: np.ndarray, moving: np.ndarray, min_gap: int
) -> np.ndarray:
    v = np.gradient(pos, t, axis=0)
    a = np.gradient(v, t, axis=0)
    speed = np.linalg.norm(v, axis=1)
    kappa = np.zeros(len(t))
    ok = moving & (speed > 0)
    kappa[ok] = np.linalg.norm(np.cross(v[ok], a[ok]), axis=1) / speed[ok] ** 3
    if not ok.any():
        return np.empty(0)
    thr = robust_threshold(kappa[ok])
    peaks = [int(s + np.argmax(kappa[s:e])) for s, e in _runs(ok & (kappa > thr))]
    return _suppress(np.asarray(peaks, dtype=int), kappa, min_gap)


def _running_peak(speed: np.ndarray, rate: float) -> np.ndarray:
    """(N,) the robust peak speed (`PEAK_PERCENTILE`) of the samples up to each one, at least
    the first `PEAK_WARMUP_S`, re-read every `PEAK_STEP_S`: a prefix of a demonstration is cut
    the same whatever follows it (two demonstrations that start alike are cut alike there,
    and so are read as the same primitives), as an on-line segmentation must."""
    n = len(speed)
    warm = min(n, max(2, int(round(PEAK_WARMUP_S * rate))))
    step = max(1, int(round(PEAK_STEP_S * rate)))
    out = np.empty(n)
    for i in range(0, n, step):
        out[i : i + step] = np.percentile(speed[: max(warm, i + 1)], PEAK_PERCENTILE)
    return out


def jaw_levels(t: npt.ArrayLike, grip: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(N,) closed and open levels of the jaw opening (0 closed ... 1 fully open) at each
    sample: the lowest and highest opening of the demonstration so far, median-filtered over
    `GRIP_MEDIAN_S` so that a spike is no level. A prefix of a demonstration is read the same
    whatever follows it, but for the filter's half-width (0.25 s ahead). Before the range
    reaches `GRIP_MIN_RANGE` (the jaws have not moved yet) the levels are those of the first
    sample at which it does, so a stretch before the first movement is in the state that
    movement leaves; 0 and 1 (the opening's own scale) if the jaws never move that far. The
    range is therefore at least `GRIP_MIN_RANGE` at every sample."""
    g = np.asarray(grip, dtype=np.float64)
    tt = np.asarray(t, dtype=np.float64)
    n = len(g)
    rate = (n - 1) / (tt[-1] - tt[0]) if n > 1 and tt[-1] > tt[0] else 1.0
    size = 2 * max(0, int(round(0.5 * GRIP_MEDIAN_S * rate))) + 1
    smooth = median_filter(g, size=size, mode="nearest")
    lo, hi = np.minimum.accumulate(smooth), np.maximum.accumulate(smooth)
    known = np.flatnonzero(hi - lo >= GRIP_MIN_RANGE)
    if known.size == 0:  # never opened or closed: read against the opening's own scale
        return np.zeros(n), np.ones(n)
    lo[: known[0]], hi[: known[0]] = lo[known[0]], hi[known[0]]
    return lo, hi


def _suppress(idx: np.ndarray, strength: np.ndarray, min_gap: int) -> np.ndarray:
    """Keep the strongest of indices closer than `min_gap` (greedy non-maximum suppression)."""
    kept: list[int] = []
    for i in idx[np.argsort(-strength[idx], kind="stable")]:
        if all(abs(int(i) - k) >= min_gap for k in kept):
            kept.append(int(i))
    return np.asarray(sorted(kept), dtype=int)


def detect_boundaries(
    t: npt.ArrayLike,
    positions: Sequence[npt.ArrayLike],
    *,
    grips: Sequence[npt.ArrayLike] = (),
    forces: Sequence[npt.ArrayLike] = (),
    cutoff_hz: float = SPEED_CUTOFF_HZ,
    still_fraction: float = STILL_FRACTION,
    min_dwell_s: float = MIN_DWELL_S,
    min_primitive_s: float = MIN_PRIMITIVE_S,
    min_move_m: float = MIN_MOVE_M,
    handoffs: bool = False,
) -> Segmentation:
    """Primitive boundaries of a demonstration by one or more arms.

    Args:
        t: (N,) sample times, s, increasing and uniform (resample irregular ones first).
        positions: per arm, (N, 3) tip positions, m.
        grips: per arm (or none), (N,) jaw opening, any unit (0 closed).
        forces: per arm (or none), (N, 3) tip forces, N; evidence only.
        cutoff_hz: low-pass of the positions before the speed, Hz.
        still_fraction: still speed as a fraction of the robust peak speed.
        min_dwell_s: shortest dwell that separates primitives, s.
        min_primitive_s: boundaries closer than this are merged, s.
        min_move_m: a movement between two dwells along which no arm's (low-passed) tip travels
            this far is a correction: the dwells either side are one, m (0 keeps every one).
        handoffs: also cut where one arm stops or starts while another keeps moving (off by
            default: on the step-labelled knot demos it lowered F1 from 0.58 to 0.53, the
            servo loops hand over between the arms inside one primitive).

    Returns:
        The boundaries with their cues (`Segmentation`).

    Raises:
        LearningError: for mismatched shapes, non-finite values or too few samples.
    """
    tt = np.asarray(t, dtype=float).ravel()
    n = len(tt)
    if n < 16 or not np.all(np.diff(tt) > 0):
        raise LearningError(f"t should hold >= 16 increasing times, got {n} samples")
    if not positions:
        raise LearningError("positions should hold at least one arm's (N, 3) tip positions")
    rate = (n - 1) / (tt[-1] - tt[0])
    cutoff = min(cutoff_hz, 0.45 * rate)

    speeds = []
    smoothed = []
    for k, p in enumerate(positions):
        pos = _lowpass(_check_channel(p, n, 3, f"positions[{k}]"), rate, cutoff)
        smoothed.append(pos)
        speeds.append(np.linalg.norm(np.gradient(pos, tt, axis=0), axis=1))
    speed = np.max(speeds, axis=0)  # a demonstration moves while any arm moves
    threshold_at = still_fraction * _running_peak(speed, rate)
    threshold = float(threshold_at[-1])
    # The zero-phase filter rings for about half a period of its cut-off at each end of the
    # record: there the state is the one just inside.
    edge = min(n // 4, int(round(0.5 * rate / cutoff)))
    still = _inside_state_at_ends(speed <= threshold_at, edge)
    min_dwell = max(1, int(round(min_dwell_s * rate)))
    # path length travelled by each arm up to each sample, m
    travelled = np.stack(
        [np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))] for p in smoothed]
    )
    merged: list[list[int]] = []
    for s, e in _runs(still):
        if merged and (
            s - merged[-1][1] < MERGE_GAP_S * rate
            or float(np.max(travelled[:, s] - travelled[:, merged[-1][1]])) < min_move_m
        ):
            merged[-1][1] = int(e)
        else:
            merged.append([int(s), int(e)])
    dwells = np.asarray([d for d in merged if d[1] - d[0] >= min_dwell], dtype=int).reshape(-1, 2)

    closings: list[float] = []
    openings: list[float] = []
    for k, g in enumerate(grips):
        c, o = grip_events(tt, _check_channel(g, n, None, f"grips[{k}]"))
        closings.extend(c)
        openings.extend(o)
    closed_t, opened_t = np.sort(closings), np.sort(openings)

    events: list[tuple[float, str]] = []
    onset_floor = ONSET_FRACTION * threshold_at
    for s, e in dwells:
        end = min(e, n - 1)
        t0, t1 = tt[s], tt[end]
        started = tt[_onset(speed, end, s, onset_floor)]
        inside_closed = closed_t[(closed_t >= t0) & (closed_t <= t1)]
        inside_opened = opened_t[(opened_t >= t0) & (opened_t <= t1)]
        if s > 0 and inside_closed.size == 0:
            events.append((t0, "stop"))
        if e < n and inside_opened.size == 0:
            events.append((started, "restart"))
        # The end of the hold after a closing shows in no signal: half-way between the jaws
        # settling and what comes next (an opening in the same dwell, or the restart).
        for c in inside_closed:
            later = inside_opened[inside_opened > c]
            events.append((0.5 * (c + (later[0] if later.size else started)), "grip_closed"))
    # A closing while moving readies the jaws on the way and ends no primitive (a cue only);
    # every opening is a boundary where it happens.
    events += [(float(o), "grip_open") for o in opened_t]
    if n and not still[0]:
        events.append((tt[0], "restart"))  # moving from the first sample: a primitive starts
    if handoffs and len(speeds) > 1:
        events += _handoffs(tt, speeds, threshold, edge=edge, min_dwell=min_dwell, dwells=dwells)

    boundaries, kinds = _merge(events, min_primitive_s)

    moving = ~still
    min_gap = max(1, int(round(min_primitive_s * rate)))
    cues: dict[str, np.ndarray] = {
        "stop": np.asarray([tt[s] for s, _ in dwells if s > 0]),
        "restart": np.asarray([tt[e] for _, e in dwells if e < n]),
        "grip_closed": closed_t,
        "grip_open": opened_t,
        "turn": np.sort(
            np.concatenate([tt[_curvature_peaks(tt, p, moving, min_gap)] for p in smoothed])
        ),
    }
    force_on: list[float] = []
    force_off: list[float] = []
    for k, f in enumerate(forces):
        mag = np.linalg.norm(
            _lowpass(_check_channel(f, n, 3, f"forces[{k}]"), rate, cutoff), axis=1
        )
        above = mag > robust_threshold(mag)
        for s, e in _runs(above):
            if e - s >= min_dwell:
                force_on.append(float(tt[s]))
                force_off.append(float(tt[min(e, n - 1)]))
    cues["force_onset"] = np.sort(force_on)
    cues["force_release"] = np.sort(force_off)
    return Segmentation(
        boundaries=boundaries,
        kinds=kinds,
        dwells=tt[np.minimum(dwells, n - 1)] if dwells.size else np.empty((0, 2)),
        speed_threshold=threshold,
        cues=cues,
    )


def _onset(speed: np.ndarray, i: int, limit: int, floor: np.ndarray) -> int:
    """From sample `i` walk back towards `limit` while the speed keeps falling and is above
    `floor`: where a move that crossed the still level at `i` started to rise."""
    while i - 1 > limit and speed[i - 1] < speed[i] and speed[i - 1] > floor[i - 1]:
        i -= 1
    return i


def _inside_state_at_ends(mask: np.ndarray, edge: int) -> np.ndarray:
    """`mask` with its first and last `edge` samples set to the state just inside them."""
    n = len(mask)
    mask[:edge] = mask[edge]
    mask[n - edge :] = mask[n - edge - 1]
    return mask


def _handoffs(
    t: np.ndarray,
    speeds: list[np.ndarray],
    threshold: float,
    *,
    edge: int,
    min_dwell: int,
    dwells: np.ndarray,
) -> list[tuple[float, str]]:
    """Handoff events: an arm stops, or starts, while another arm is moving (the work passes
    from one hand to the other without a moment when both are still)."""
    n = len(t)
    out: list[tuple[float, str]] = []
    in_dwell = np.zeros(n, dtype=bool)
    for s, e in dwells:
        in_dwell[s : e + 1] = True
    for k, sp in enumerate(speeds):
        own = _inside_state_at_ends(sp <= threshold, edge)
        others = np.max([x for j, x in enumerate(speeds) if j != k], axis=0) > threshold
        for s, e in _runs(own):
            if e - s < min_dwell:
                continue
            if s > 0 and others[s] and not in_dwell[s]:
                out.append((float(t[s]), "handoff"))
            if e < n and others[min(e, n - 1)] and not in_dwell[min(e, n - 1)]:
                out.append((float(t[min(e, n - 1)]), "handoff"))
    return out


def _merge(events: list[tuple[float, str]], min_gap_s: float) -> tuple[np.ndarray, tuple[str, ...]]:
    """Non-maximum suppression: of events closer than `min_gap_s` keep the strongest cue."""
    order = sorted(events, key=lambda e: (-CUE_RANK[e[1]], e[0]))
    kept: list[tuple[float, str]] = []
    for time_s, kind in order:
        if all(abs(time_s - k) >= min_gap_s for k, _ in kept):
            kept.append((time_s, kind))
    kept.sort()
    return np.asarray([k for k, _ in kept]), tuple(kind for _, kind in kept)
