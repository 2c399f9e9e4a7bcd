"""The answer loop's scheduling policy, without rclpy (serve/answer_loop.py).

Plain threads and a recording ``publish``: the direct path, the hand-off to the answering
thread while an answer runs, the latest state per track during a burst, the states a transport
still holds (``drain``), inactive and failing answers, refused track ids under one key.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

from trajset_ros.serve.answer_loop import (
    BAD_ID_KEY,
    REJECT_INACTIVE,
    REJECT_INTERNAL,
    AnswerCounts,
    AnswerLoop,
)


@dataclass(frozen=True)
class State:
    track: str
    stamp: int


class Recorder:
    """A ``publish`` that records (thread, state) and can be held inside an answer."""

    def __init__(self) -> None:
        self.answered: list[tuple[str, State]] = []
        self.hold = threading.Event()
        self.hold.set()
        self.inside = threading.Event()
        self.fail_on: set[int] = set()

    def __call__(self, state: State, t_received: float) -> None:
        self.inside.set()
        self.hold.wait(10.0)
        if state.stamp in self.fail_on:
            raise RuntimeError("boom")
        self.answered.append((threading.current_thread().name, state))


def _loop(rec: Recorder, **kw: object) -> AnswerLoop[State]:
    return AnswerLoop(
        rec,
        lambda s: s.track,
        threading.Lock(),
        AnswerCounts(),
        max_tracks=8,
        **kw,  # type: ignore[arg-type]
    )


def _held(loop: AnswerLoop[State], rec: Recorder, state: State) -> threading.Thread:
    """Submit ``state`` on a thread of its own and hold it inside its (direct) answer."""
    rec.hold.clear()
    thread = threading.Thread(target=loop.submit, args=(state,), name="executor")
    thread.start()
    assert rec.inside.wait(5.0)
    return thread


def _wait(cond: object, timeout: float = 5.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():  # type: ignore[operator]
            return True
        time.sleep(0.005)
    return False


def test_an_isolated_state_is_answered_on_the_submitting_thread() -> None:
    rec = Recorder()
    loop = _loop(rec)
    try:
        loop.submit(State("a", 1))
        assert rec.answered == [(threading.current_thread().name, State("a", 1))]
        assert (loop.counts.answered_direct, loop.counts.answered_queued) == (1, 0)
        c = loop.inbox.counts
        assert (c.received, c.taken, c.dropped, c.waiting) == (1, 1, 0, 0)
    finally:
        loop.close()


def test_a_burst_during_an_answer_goes_to_the_worker_latest_per_track() -> None:
    rec = Recorder()
    loop = _loop(rec)
    first = _held(loop, rec, State("a", 1))  # a1 is being answered on the "executor" thread
    for stamp in range(2, 7):  # a2..a6 and b7 arrive meanwhile
        loop.submit(State("a", stamp))
    loop.submit(State("b", 7))
    rec.hold.set()
    first.join(5.0)
    try:
        assert _wait(lambda: len(rec.answered) == 3)
        assert [s for _, s in rec.answered] == [State("a", 1), State("a", 6), State("b", 7)]
        assert rec.answered[0][0] == "executor"
        assert {name for name, _ in rec.answered[1:]} == {"trajset_answer"}
        c = loop.inbox.counts
        assert c.received == 7 == c.taken + c.dropped and c.superseded == 4
        assert (loop.counts.answered_direct, loop.counts.answered_queued) == (1, 2)
    finally:
        loop.close()


def test_states_held_by_the_transport_are_taken_in_with_each_submit() -> None:
    rec = Recorder()
    held = [State("a", 2), State("a", 3), State("b", 4)]
    loop = _loop(rec, drain=lambda: [held.pop(0) for _ in range(len(held))])
    try:
        loop.submit(State("a", 1))  # a1 superseded by a2, a3 before any answer
        assert _wait(lambda: len(rec.answered) == 2)
        assert [s for _, s in rec.answered] == [State("a", 3), State("b", 4)]
        assert loop.inbox.counts.superseded == 2
    finally:
        loop.close()


def test_one_answer_at_a_time_with_the_shared_lock() -> None:
    rec = Recorder()
    loop = _loop(rec)
    try:
        with loop.lock:  # a service answering
            loop.submit(State("a", 1))
            assert rec.answered == []  # left for the worker, not answered beside the service
        assert _wait(lambda: len(rec.answered) == 1)
        assert rec.answered[0][0] == "trajset_answer" and loop.counts.answered_queued == 1
    finally:
        loop.close()


def test_inactive_states_are_counted_not_published_and_errors_never_escape() -> None:
    rec = Recorder()
    active = [False]
    warnings: list[str] = []
    loop = _loop(rec, active=lambda: active[0], warn=lambda cause, text: warnings.append(cause))
    try:
        loop.submit(State("a", 1))
        assert rec.answered == [] and loop.counts.rejected[REJECT_INACTIVE] == 1
        active[0] = True
        rec.fail_on.add(2)
        loop.submit(State("a", 2))  # publish raises: counted, logged, the loop goes on
        assert loop.counts.rejected[REJECT_INTERNAL] == 1 and warnings == [REJECT_INTERNAL]
        loop.submit(State("a", 3))
        assert [s for _, s in rec.answered] == [State("a", 3)]
    finally:
        loop.close()


def test_refused_track_ids_share_one_place_in_the_queue() -> None:
    rec = Recorder()
    loop = _loop(rec)
    first = _held(loop, rec, State("ok", 0))
    for i, bad in enumerate(("", " ", "\t", "x" * 300, "y" * 300), start=1):
        loop.submit(State(bad, i))  # five different refused ids
    try:
        assert len(loop.inbox) == 1  # five hostile ids, one key
        assert loop.inbox.counts.superseded == 4
        assert BAD_ID_KEY not in {s.track for _, s in rec.answered}
    finally:
        rec.hold.set()
        first.join(5.0)
        loop.close()


def test_close_answers_what_waits_then_stops_the_worker() -> None:
    rec = Recorder()
    loop = _loop(rec)
    with loop.lock:
        loop.submit(State("a", 1))
        loop.submit(State("b", 2))
        loop.close(timeout=0.05)  # the worker waits for the lock meanwhile
    assert _wait(lambda: len(rec.answered) == 2)
    loop.close()
    assert not loop._worker.is_alive()
