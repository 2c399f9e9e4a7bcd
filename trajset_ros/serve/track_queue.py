"""The node's input queue of track states: the latest state per track wins, drops counted.

A node that answers more slowly than track states arrive (a burst, a map swap) must not answer
stale states nor drop input silently. :class:`LatestPerTrack` keeps at most one waiting state
per track id:

- :meth:`~LatestPerTrack.put` of a track that already waits replaces its state in place (the
  older state is counted ``superseded``); the track keeps its place in line, so a track that
  publishes fast is not starved nor served ahead of the others;
- tracks are taken in the order they started waiting (:meth:`~LatestPerTrack.get`);
- at most ``max_tracks`` tracks wait: a new track beyond that pushes out the track that has
  waited longest (counted ``overflowed``), so memory stays bounded whatever arrives.

A producer that may answer the state itself (the node's direct path: answer in the subscription
callback when nobody is answering) puts with ``notify=False``, so no consumer thread is woken to
race for it, and calls :meth:`~LatestPerTrack.notify` when it leaves states for the consumer.

Every state put is accounted for: ``received == taken + superseded + overflowed + waiting``.
Validate the track id (``serve.query.track_id_problem``) before putting a state, so a
hostile id is rejected at once and never held. Thread-safe.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Final, Generic, TypeVar

from trajset_ros.core.errors import ArgumentError

T = TypeVar("T")

DEFAULT_MAX_TRACKS: Final[int] = 1024
"""Tracks that may wait at once by default."""


@dataclass(frozen=True)
class TrackQueueCounts:
    """Counts since the queue was made.

    Attributes:
        received: states put.
        taken: states handed out by :meth:`LatestPerTrack.get`.
        superseded: states replaced by a newer state of the same track before being taken.
        overflowed: states pushed out because ``max_tracks`` tracks were waiting.
        waiting: states waiting now (one per track).
    """

    received: int
    taken: int
    superseded: int
    overflowed: int
    waiting: int

    @property
    def dropped(self) -> int:
        """States never answered: superseded plus overflowed."""
        return self.superseded + self.overflowed


class LatestPerTrack(Generic[T]):
    """A queue holding the latest waiting state of each track (module docstring).

    Args:
        max_tracks: tracks that may wait at once (>= 1).

    Raises:
        ValueError: ``max_tracks`` below 1.
    """

    def __init__(self, max_tracks: int = DEFAULT_MAX_TRACKS) -> None:
        if max_tracks < 1:
            raise ArgumentError("max_tracks", f"expected >= 1, got {max_tracks}")
        self.max_tracks = max_tracks
        self._items: OrderedDict[str, T] = OrderedDict()
        self._cond = threading.Condition()
        self._closed = False
        self._received = 0
        self._taken = 0
        self._superseded = 0
        self._overflowed = 0

    def put(self, track_id: str, state: T, notify: bool = True) -> bool:
        """Add a track's state; True when it replaced a waiting state of that track.

        Args:
            track_id: the (validated) track id.
            state: the state, e.g. the message or its ``TrackQuery``.
            notify: wake a waiting :meth:`get` (False: the caller may take the state itself
                and calls :meth:`notify` if it leaves any).

        Returns:
            Whether an older state of the track was superseded.
        """
        with self._cond:
            self._received += 1
            replaced = track_id in self._items
            if replaced:
                self._superseded += 1
            elif len(self._items) >= self.max_tracks:
                self._items.popitem(last=False)
                self._overflowed += 1
            self._items[track_id] = state  # an existing key keeps its place
            if notify:
                self._cond.notify()
        return replaced

    def notify(self) -> None:
        """Wake a waiting :meth:`get` (after puts with ``notify=False``)."""
        with self._cond:
            self._cond.notify()

    def get(self, timeout: float | None = None) -> tuple[str, T] | None:
        """Take the state of the track that has waited longest.

        Args:
            timeout: seconds to wait for one (None: until one comes or the queue closes;
                0: do not wait).

        Returns:
            (track id, state), or None on timeout or when closed and empty.
        """
        with self._cond:
            if not self._cond.wait_for(lambda: bool(self._items) or self._closed, timeout):
                return None
            if not self._items:
                return None
            self._taken += 1
            return self._items.popitem(last=False)

    def wait(self, timeout: float | None = None) -> bool:
        """Wait until a state waits or the queue closes, without taking it.

        A consumer that must take states under a lock of its own (so that the order of its
        answers is the order of its takes) waits here, then takes the lock, then :meth:`get`.

        Args:
            timeout: seconds to wait (None: until a state comes or the queue closes).

        Returns:
            True when a state waits; False on timeout or when closed and empty.
        """
        with self._cond:
            self._cond.wait_for(lambda: bool(self._items) or self._closed, timeout)
            return bool(self._items)

    def close(self) -> None:
        """Wake every waiting :meth:`get` (states still waiting can be taken)."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def __len__(self) -> int:
        """Tracks waiting now."""
        with self._cond:
            return len(self._items)

    @property
    def counts(self) -> TrackQueueCounts:
        """A consistent snapshot of the counts."""
        with self._cond:
            return TrackQueueCounts(
                received=self._received,
                taken=self._taken,
                superseded=self._superseded,
                overflowed=self._overflowed,
                waiting=len(self._items),
            )
