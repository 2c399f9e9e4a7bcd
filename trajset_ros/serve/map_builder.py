"""Build map states off the answering thread, while the map in force keeps answering.

:class:`MapBuilder` owns one background thread. :meth:`MapBuilder.submit` hands it a map
message and returns at once; the thread parses and builds the state
(``serve.map_state``: the heavy kernels release the GIL) and installs it with one reference
assignment, so an answer sees either the old map or the new one, never a half-built one.

Policy (what the service holds at any time: the map in force, at most one map being built,
and at most one waiting message):

- a submission made while another is waiting replaces it (the waiting one is counted
  ``superseded`` and never built);
- a submission made while another is being built stops that build at its next stage, and a
  build that finishes after a newer submission is discarded: only the newest map is
  installed (counted ``superseded`` too);
- a refused map (:class:`~trajset_ros.serve.causes.MapRejectedError`) leaves the map in force,
  counted per cause.

Each finished submission yields one :class:`MapBuildOutcome`, read with :meth:`MapBuilder.poll`
(from any thread, e.g. a timer of the node) or pushed to ``on_done`` (on the builder thread).
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Final, Protocol

from trajset_ros.serve.causes import MAP_REJECT_CAUSES, MAP_REJECT_INVALID, MapRejectedError
from trajset_ros.serve.map_state import BuildSuperseded, MapState

MAX_OUTCOMES: Final[int] = 64
"""Finished outcomes kept for :meth:`MapBuilder.poll` (older ones are dropped, still counted)."""


class MapTarget(Protocol):
    """What the builder builds for and installs into (``AnchorService``)."""

    def prepare_map(
        self, data: bytes | str, source: str, superseded: Callable[[], bool] | None
    ) -> MapState:
        """Parse and build a map state without installing it."""
        ...

    def install_map(self, state: MapState) -> None:
        """Make a built state the one in force."""
        ...


@dataclass(frozen=True)
class MapBuildOutcome:
    """How one submission ended.

    Attributes:
        seq: the number :meth:`MapBuilder.submit` returned for it.
        source: its origin (the topic name).
        state: the installed state (None unless installed).
        error: why it was refused (None unless refused).
        superseded: a newer submission replaced it before it was installed.
        seconds: from submission to the end.
    """

    seq: int
    source: str
    state: MapState | None
    error: MapRejectedError | None
    superseded: bool
    seconds: float

    @property
    def installed(self) -> bool:
        """Whether this submission's map is now (or was) the one in force."""
        return self.state is not None


@dataclass
class MapBuilderCounts:
    """Counts since the builder started.

    Attributes:
        submitted: map messages submitted.
        installed: maps installed.
        superseded: submissions replaced by a newer one (never installed).
        rejected: refused maps per cause (``MAP_REJECT_CAUSES``).
    """

    submitted: int = 0
    installed: int = 0
    superseded: int = 0
    rejected: dict[str, int] = field(default_factory=lambda: dict.fromkeys(MAP_REJECT_CAUSES, 0))


@dataclass(frozen=True)
class _Submission:
    seq: int
    data: bytes | str
    source: str
    t0: float


class MapBuilder:
    """One background thread that builds and installs submitted maps (module docstring).

    Args:
        target: the service to build for and install into.
        on_done: called on the builder thread with each outcome (exceptions it raises are
            ignored); None to read outcomes with :meth:`poll` only.
        name: the thread's name.
    """

    def __init__(
        self,
        target: MapTarget,
        on_done: Callable[[MapBuildOutcome], None] | None = None,
        name: str = "trajset_map_builder",
    ) -> None:
        self._target = target
        self._on_done = on_done
        self._cond = threading.Condition()
        self._pending: _Submission | None = None
        self._building: _Submission | None = None
        self._latest = 0
        self._closed = False
        self._outcomes: deque[MapBuildOutcome] = deque(maxlen=MAX_OUTCOMES)
        self.counts = MapBuilderCounts()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, data: bytes | str, source: str = "<map message>") -> int:
        """Queue a map message for building; returns its number at once.

        Args:
            data: the map's JSON text.
            source: origin for messages (the topic name).

        Returns:
            The submission's number (increasing from 1).

        Raises:
            RuntimeError: the builder is closed.
        """
        with self._cond:
            if self._closed:
                raise RuntimeError("map builder: closed")
            self._latest += 1
            self.counts.submitted += 1
            replaced, self._pending = (
                self._pending,
                _Submission(self._latest, data, source, time.perf_counter()),
            )
            self._cond.notify_all()
        if replaced is not None:
            self._finish(replaced, None, None, superseded=True)
        return self._latest

    @property
    def busy(self) -> bool:
        """Whether a map is waiting or being built."""
        with self._cond:
            return self._pending is not None or self._building is not None

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Wait until nothing is waiting or being built; True when idle."""
        with self._cond:
            return self._cond.wait_for(
                lambda: self._pending is None and self._building is None, timeout
            )

    def poll(self) -> list[MapBuildOutcome]:
        """The outcomes finished since the last call, oldest first."""
        with self._cond:
            out = list(self._outcomes)
            self._outcomes.clear()
        return out

    def close(self, timeout: float | None = None) -> bool:
        """Stop the thread after its current build stage; True when it has stopped."""
        with self._cond:
            self._closed = True
            pending, self._pending = self._pending, None
            self._cond.notify_all()
        if pending is not None:
            self._finish(pending, None, None, superseded=True)
        self._thread.join(timeout)
        return not self._thread.is_alive()

    # ------------------------------------------------------------------------------ internals
    def _superseded(self, seq: int) -> bool:
        return self._latest > seq or self._closed

    def _run(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._pending is not None or self._closed)
                if self._pending is None:
                    return
                job, self._pending = self._pending, None
                self._building = job
            try:
                self._build(job)
            finally:
                with self._cond:
                    self._building = None
                    self._cond.notify_all()

    def _build(self, job: _Submission) -> None:
        def superseded() -> bool:
            return self._superseded(job.seq)

        try:
            state = self._target.prepare_map(job.data, job.source, superseded)
        except BuildSuperseded:
            self._finish(job, None, None, superseded=True)
            return
        except MapRejectedError as exc:
            self._finish(job, None, exc, superseded=False)
            return
        except Exception as exc:  # never lose the thread: a failure refuses the map
            err = MapRejectedError(
                f"{job.source}: could not build the map: {exc!r}"[:400], MAP_REJECT_INVALID
            )
            self._finish(job, None, err, superseded=False)
            return
        with self._cond:  # install unless a newer map came in meanwhile
            newer = self._superseded(job.seq)
            if not newer:
                self._target.install_map(state)
        self._finish(job, None if newer else state, None, superseded=newer)

    def _finish(
        self,
        job: _Submission,
        state: MapState | None,
        error: MapRejectedError | None,
        superseded: bool,
    ) -> None:
        outcome = MapBuildOutcome(
            seq=job.seq,
            source=job.source,
            state=state,
            error=error,
            superseded=superseded,
            seconds=time.perf_counter() - job.t0,
        )
        with self._cond:
            if superseded:
                self.counts.superseded += 1
            elif error is not None:
                self.counts.rejected[error.cause] = self.counts.rejected.get(error.cause, 0) + 1
            else:
                self.counts.installed += 1
            self._outcomes.append(outcome)
        if self._on_done is not None:
            with contextlib.suppress(Exception):  # the callback's failure is the caller's
                self._on_done(outcome)
