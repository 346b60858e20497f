"""Errors of the learning side; each message says what was wrong and with which value."""

from __future__ import annotations


class LearningError(ValueError):
    """Base class of the errors raised by learning/."""


class TrajectoryError(LearningError):
    """A trajectory array is unusable: wrong shape, too short, not finite or of zero length."""


class ChainCodeError(LearningError):
    """A chain code or lattice path is invalid (unknown symbol, gap, reversal)."""
