"""Operator arbitration: one page operates, the others watch.

The first page to connect takes the seat; a page can take it only while it is free (released,
or its holder disconnected). Pure bookkeeping, thread-safe; the app turns changes into GUI.
"""

from __future__ import annotations

import threading


class OperatorSeat:
    """Who operates: a client id or nobody."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._holder: int | None = None

    @property
    def holder(self) -> int | None:
        with self._lock:
            return self._holder

    def is_operator(self, client_id: int | None) -> bool:
        with self._lock:
            return client_id is not None and client_id == self._holder

    def take(self, client_id: int) -> bool:
        """Give the seat to `client_id` if it is free (or already theirs); True if they hold it."""
        with self._lock:
            if self._holder is None:
                self._holder = client_id
            return self._holder == client_id

    def release(self, client_id: int) -> bool:
        """Free the seat if `client_id` holds it; True if it did."""
        with self._lock:
            if self._holder != client_id:
                return False
            self._holder = None
            return True
