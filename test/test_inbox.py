"""The node's input queue: the latest state per track wins, every drop counted."""

from __future__ import annotations

import threading

import pytest

from trajset_ros.ros.inbox import DROP_OVERFLOW, DROP_SUPERSEDED, LatestPerTrack


def test_latest_state_per_track_wins_and_keeps_its_place() -> None:
    q: LatestPerTrack[int] = LatestPerTrack(capacity=3)
    assert q.put("a", 1) is None and q.put("b", 2) is None
    assert q.put("a", 3) == DROP_SUPERSEDED  # a's 1 is dropped, a stays first in line
    assert q.put("c", 4) is None
    assert q.put("d", 5) == DROP_OVERFLOW  # three tracks wait already
    assert q.dropped == {DROP_SUPERSEDED: 1, DROP_OVERFLOW: 1}
    assert [q.get(0.0), q.get(0.0), q.get(0.0), q.get(0.0)] == [3, 2, 4, None]
    assert q.put("d", 6) is None and len(q) == 1


def test_close_wakes_a_waiting_consumer() -> None:
    q: LatestPerTrack[int] = LatestPerTrack(capacity=1)
    got: list[int | None] = []
    t = threading.Thread(target=lambda: got.append(q.get(10.0)))
    t.start()
    q.close()
    t.join(2.0)
    assert got == [None] and q.closed


def test_capacity_must_be_positive() -> None:
    with pytest.raises(ValueError, match="capacity"):
        LatestPerTrack(0)
