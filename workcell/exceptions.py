"""Errors of the workcell runtime; each message says what was wrong and with which value."""

from __future__ import annotations


class WorkcellError(Exception):
    """Base class of the runtime's errors."""


class ModelLoadError(WorkcellError):
    """The MJCF scene could not be loaded or lacks an element the runtime needs."""


class InputError(WorkcellError):
    """A Phantom input or an instrument target was not usable (NaN, wrong shape)."""


class ReplayError(WorkcellError):
    """A recording cannot be replayed (no input channel, no initial state, other model)."""
