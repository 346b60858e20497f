"""Deterministic channel rows: every row is a pure function of its tick, so tests can check them."""

from __future__ import annotations

import numpy as np

from workcell.recording import ChannelSpec, input_channel, sample_channel, state_channel

STATE_WIDTH = 23  # MuJoCo-like integration state length used in the tests
CONTROLLER_WIDTH = 5


def specs() -> list[ChannelSpec]:
    """The three standard channels at their default rates."""
    return [sample_channel(), input_channel(), state_channel(STATE_WIDTH, CONTROLLER_WIDTH)]


def row(spec: ChannelSpec, tick: int) -> np.ndarray:
    """Returns row ``tick`` of a channel: t = tick / rate, then smooth, distinct columns."""
    k = np.arange(1, spec.width, dtype=np.float64)
    values = np.sin(0.013 * tick * k + k) * (0.1 + 0.01 * k)
    return np.concatenate(([tick / spec.rate_hz], values))


def rows(spec: ChannelSpec, start: int, stop: int) -> np.ndarray:
    """Rows ``start`` .. ``stop - 1`` of a channel: (stop - start, spec.width)."""
    block = [row(spec, tick) for tick in range(start, stop)]
    return np.stack(block) if block else np.empty((0, spec.width))


def random_rows(spec: ChannelSpec, n: int, seed: int) -> np.ndarray:
    """(n, width) random rows with t = tick / rate, some NaN and extreme values in other columns."""
    rng = np.random.default_rng(seed)
    block = rng.standard_normal((n, spec.width)) * rng.choice([1e-300, 1.0, 1e300], (n, spec.width))
    block[rng.random((n, spec.width)) < 0.01] = np.nan
    block[:, 0] = np.arange(n) / spec.rate_hz
    return block
