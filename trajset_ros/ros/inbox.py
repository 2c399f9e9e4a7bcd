"""The node's input queue: the latest state per track wins, every drop counted.

The subscription callback only puts a track state here (microseconds), so the executor keeps
taking messages off DDS while the answering thread works; DDS never overflows its reader
history unseen. At most one state per track waits: a newer state of the same track replaces
the waiting one (``superseded``: the older one is dropped and counted) and keeps its place in
line; tracks are answered in the order their waiting state first arrived. When ``capacity``
tracks are already waiting, a state of yet another track is dropped (``overflow``).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Final, Generic, TypeVar

DROP_SUPERSEDED: Final[str] = "superseded"
DROP_OVERFLOW: Final[str] = "overflow"
DROP_CAUSES: Final[tuple[str, str]] = (DROP_SUPERSEDED, DROP_OVERFLOW)

T = TypeVar("T")


class LatestPerTrack(Generic[T]):
    """Waiting track states, one per track (thread-safe; one consumer, any producers).

    Args:
        capacity: tracks that may wait at once (>= 1).

    Raises:
        ValueError: capacity < 1.
    """

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity: must be >= 1, got {capacity}")
        self.capacity = capacity
        self._pending: OrderedDict[str, T] = OrderedDict()
        self._cond = threading.Condition()
        self._closed = False
        self.dropped: dict[str, int] = dict.fromkeys(DROP_CAUSES, 0)

    def put(self, track_id: str, item: T) -> str | None:
        """Queue a track's state; the drop cause when a state was dropped (None: none was)."""
        with self._cond:
            if track_id in self._pending:
                self._pending[track_id] = item  # same place in line, newer state
                self.dropped[DROP_SUPERSEDED] += 1
                return DROP_SUPERSEDED
            if len(self._pending) >= self.capacity:
                self.dropped[DROP_OVERFLOW] += 1
                return DROP_OVERFLOW
            self._pending[track_id] = item
            self._cond.notify()
            return None

    def get(self, timeout: float | None = None) -> T | None:
        """The state waiting longest (None on timeout, or once closed and empty)."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._pending or self._closed, timeout):
                return None
            if not self._pending:
                return None
            return self._pending.popitem(last=False)[1]

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._closed

    def __len__(self) -> int:
        with self._cond:
            return len(self._pending)

    def close(self) -> None:
        """Wake the consumer; :meth:`get` returns what waits, then None."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()
