"""Checking rows against a channel layout before they are written."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from workcell.recording.channels import ChannelSpec
from workcell.recording.exceptions import RecordingWriteError


def checked_rows(
    rows: npt.ArrayLike, spec: ChannelSpec, *, ndim: int, last_t: float, origin: str
) -> np.ndarray:
    """Returns ``rows`` as a new (k, spec.width) float64 array after checking shape and time.

    Args:
        rows: one row (``ndim=1``, shape (width,)) or a block (``ndim=2``, shape (k, width)).
        spec: the channel layout; column 0 is ``t``, seconds.
        ndim: 1 for a single row, 2 for a block.
        last_t: ``t`` of the channel's previous row, seconds (-inf for none).
        origin: the file being written, named in errors.

    Raises:
        RecordingWriteError: not numeric, wrong shape, non-finite ``t`` or ``t`` going backwards;
            the message names the file, channel and field.
    """
    if ndim == 1 and isinstance(rows, np.ndarray) and rows.shape == (spec.width,):
        # the common case, one well-formed row per tick: checked without temporary arrays
        t0 = float(rows[0])
        if math.isfinite(t0) and t0 >= last_t:
            return np.array(rows, dtype=np.float64).reshape(1, spec.width)  # a copy
    try:
        block = np.array(rows, dtype=np.float64, ndmin=1)  # a copy: callers reuse their buffers
    except (TypeError, ValueError) as exc:
        raise RecordingWriteError(
            f"{origin}: channel {spec.name!r}: rows are not numeric: {exc}"
        ) from exc
    if block.ndim != ndim or block.shape[-1] != spec.width:
        expected = (spec.width,) if ndim == 1 else ("k", spec.width)
        layout = ", ".join(f"{f.name}:{f.width}" for f in spec.fields)
        raise RecordingWriteError(
            f"{origin}: channel {spec.name!r}: got shape {block.shape}, expected {expected} "
            f"with fields ({layout})"
        )
    block = block.reshape(-1, spec.width)
    t = block[:, 0]
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise RecordingWriteError(
            f"{origin}: channel {spec.name!r} field 't': row {bad[0]} has t={float(t[bad[0]])!r}; "
            "t must be finite seconds"
        )
    previous = np.concatenate(([last_t], t[:-1]))
    back = np.flatnonzero(t < previous)
    if back.size:
        i = back[0]
        raise RecordingWriteError(
            f"{origin}: channel {spec.name!r} field 't': row {i} has t={float(t[i])!r} s, before "
            f"the previous row's t={float(previous[i])!r} s; t must be non-decreasing"
        )
    return block
