"""Errors of the hierarchical HMM; each message says what was wrong and with which value."""

from __future__ import annotations

from learning.exceptions import LearningError


class HMMError(LearningError):
    """A model cannot be fitted or used: too little data, wrong shapes, unknown primitive."""


class ModelFormatError(HMMError):
    """A model file is not one, is damaged, or has a version this code cannot read."""
