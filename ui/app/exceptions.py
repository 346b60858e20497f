"""Errors of the browser app, with messages that say what was wrong and with which value."""

from __future__ import annotations


class UiError(Exception):
    """Base class of the app's errors."""


class RemoteBindError(UiError):
    """A non-loopback bind address was asked for without --allow-remote."""


class CommandRefused(UiError):
    """An operator action that cannot be done now (e.g. reset while recording)."""
