"""The node's answer loop without ROS: the input queue, the direct path, the answering thread.

A track state enters through :meth:`AnswerLoop.submit` (the subscription callback). It goes
into the input queue (:class:`~trajset_ros.serve.track_queue.LatestPerTrack`: the latest state
per track wins, drops counted), together with the states the transport still holds
(``drain``: the ROS side takes what waits in the subscription), so a burst is never left to the
DDS reader queue. When no answer is in progress the oldest waiting state is answered on the
caller's thread at once (the direct path, ``answered_direct``); otherwise the answering thread
takes the waiting states in turn (``answered_queued``). One answer runs at a time: every answer
holds the answer lock, which the services share, and a state is taken under that lock, so
answers leave in the order states are taken (never a track's older state after its newer one).

What an answer is (classify, place, prune, publish) is the ``publish`` callback's business; the
loop counts what it decides itself (how each state was answered, the states refused while
inactive, the answers that raised) in :class:`AnswerCounts`. A state whose track id is refused
waits under one shared key, so a hostile id never takes more than one place in the queue.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Final, Generic, TypeVar

from trajset_ros.serve.causes import REJECT_CAUSES
from trajset_ros.serve.query import track_id_problem
from trajset_ros.serve.result import AnchorResult
from trajset_ros.serve.track_queue import LatestPerTrack

M = TypeVar("M")

REJECT_INTERNAL: Final[str] = "internal_error"
"""An unexpected error while answering (a bug): counted, nothing published."""
REJECT_INACTIVE: Final[str] = "inactive"
"""A state that reached the lifecycle node while configured but not active: counted only."""
BAD_ID_KEY: Final[str] = "\x00refused track id"
"""The one queue key of every state whose track id is refused (no valid id contains NUL)."""


def not_answered(result: AnchorResult) -> str:
    """The log line of a rejected answer: the track, its pose and the cause."""
    x, y, yaw = result.pose
    return (
        f"track {result.track_id[:80]!r} (pose {x:.2f}, {y:.2f}, yaw {yaw:.3f}) not answered: "
        f"{result.reason or REJECT_INTERNAL}"
    )


def _zeros() -> dict[str, int]:
    return dict.fromkeys((*REJECT_CAUSES, REJECT_INTERNAL), 0)


@dataclass(kw_only=True)
class AnswerCounts:
    """How the track states were answered (the node's ``/diagnostics`` reports them).

    Attributes:
        answered_direct: states answered on the submitting thread (valid or not).
        answered_queued: states answered by the answering thread (valid or not).
        rejected: rejected states per cause (the service's causes, ``internal_error``,
            ``inactive``).
    """

    answered_direct: int = 0
    answered_queued: int = 0
    rejected: dict[str, int] = field(default_factory=_zeros)

    def reject(self, cause: str) -> None:
        """Count one rejected track state."""
        self.rejected[cause] = self.rejected.get(cause, 0) + 1


class AnswerLoop(Generic[M]):
    """Input queue, direct path and answering thread of one node (see the module docstring).

    Args:
        publish: answers one state and publishes it, ``publish(state, t_received)`` (called
            with the answer lock held; may count its own rejections in ``counts``).
        track_id: the track id of a state (``child_frame_id`` of an Odometry).
        lock: the answer lock (shared with the services and the live settings).
        counts: where the loop counts (the node's counters).
        max_tracks: tracks that may wait at once (``input_depth``).
        drain: the states waiting in the transport, taken now (default: none).
        active: whether states are answered (False: counted ``inactive``, not published).
        warn: ``warn(cause, text)``, called for a superseded state and a failed answer (the
            node logs each cause once).
        clock: the receipt clock (seconds).
    """

    def __init__(
        self,
        publish: Callable[[M, float], None],
        track_id: Callable[[M], str],
        lock: threading.Lock,
        counts: AnswerCounts,
        max_tracks: int,
        drain: Callable[[], Iterable[M]] | None = None,
        active: Callable[[], bool] = lambda: True,
        warn: Callable[[str, str], None] = lambda cause, text: None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self._publish = publish
        self._track_id = track_id
        self.lock = lock
        self.counts = counts
        self.inbox: LatestPerTrack[tuple[M, float]] = LatestPerTrack(max_tracks=max_tracks)
        self._drain = drain
        self._active = active
        self._warn = warn
        self._clock = clock
        self._worker = threading.Thread(target=self._work, name="trajset_answer", daemon=True)
        self._worker.start()

    def submit(self, state: M) -> None:
        """Take one state in; answer here when nobody is answering, else leave it waiting."""
        self._queue(state, self._clock())
        if self._drain is not None:
            for waiting in self._drain():
                self._queue(waiting, self._clock())
        if not self.lock.acquire(blocking=False):
            self.inbox.notify()  # the worker or a service is answering: the worker takes it
            return
        try:
            item = self.inbox.get(0)
            if item is not None:
                self.counts.answered_direct += 1
                self._answer_safely(*item[1])
        finally:
            self.lock.release()
        if len(self.inbox):
            self.inbox.notify()

    def close(self, timeout: float | None = 5.0) -> None:
        """Stop the answering thread (states still waiting are answered first)."""
        self.inbox.close()
        self._worker.join(timeout=timeout)

    def _queue(self, state: M, t_received: float) -> None:
        tid = self._track_id(state)
        key = tid if track_id_problem(tid) is None else BAD_ID_KEY
        if self.inbox.put(key, (state, t_received), notify=False):
            self._warn(
                "dropped:superseded",
                f"a waiting state of track {tid!r} was superseded (the node is busy; the "
                "latest state per track wins; counted in /diagnostics)",
            )

    def _work(self) -> None:
        """The answering thread: the states the direct path left (bursts, a busy node)."""
        while self.inbox.wait():  # False: closed and empty
            with self.lock:
                item = self.inbox.get(0)  # None: the direct path took it meanwhile
                if item is not None:
                    self.counts.answered_queued += 1
                    self._answer_safely(*item[1])

    def _answer_safely(self, state: M, t_received: float) -> None:
        """Answer one state (the lock held); never raises, nothing presented as valid."""
        if not self._active():  # the lifecycle node, configured but not active: counted only
            self.counts.reject(REJECT_INACTIVE)
            return
        try:
            self._publish(state, t_received)
        except Exception as exc:  # never crash on input; nothing presented as valid
            self.counts.reject(REJECT_INTERNAL)
            self._warn(REJECT_INTERNAL, f"could not answer a track state: {exc!r}")
