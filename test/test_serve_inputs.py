"""Track inputs: id limits, huge quaternions, the per-track queue and the background map builder."""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from support.fixture_map import FOCAL_XY, FOCAL_YAW
from support.hostile_maps import square_map_json
from support.sets import write_fixture_sets

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.geometry import quaternion_from_yaw
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.causes import (
    MAP_REJECT_TOO_LARGE,
    REJECT_BAD_TRACK_ID,
    REJECT_CAUSES,
    REJECT_NO_TRACK_ID,
)
from trajset_ros.serve.map_builder import MapBuilder
from trajset_ros.serve.query import TRACK_ID_MAX_CHARS, TrackQuery
from trajset_ros.serve.settings import ServiceSettings
from trajset_ros.serve.track_queue import LatestPerTrack


@pytest.fixture(scope="module")
def fixture_map(fixture_map_path: Path) -> VectorMap:
    return VectorMap.from_file(fixture_map_path)


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory, fixture_map: VectorMap) -> AnchorService:
    manifest = write_fixture_sets(tmp_path_factory.mktemp("sets"), 200)
    svc = AnchorService.from_manifest(manifest, ServiceSettings())
    svc.install_map(svc.build_map_state(fixture_map))
    return svc


def _q(track: str) -> TrackQuery:
    return TrackQuery(track, "map", 1, *FOCAL_XY, FOCAL_YAW)


@pytest.mark.parametrize(
    ("track", "reason"),
    [
        (" ", REJECT_NO_TRACK_ID),
        ("\t \n", REJECT_NO_TRACK_ID),
        ("a" * (TRACK_ID_MAX_CHARS + 1), REJECT_BAD_TRACK_ID),
        ("x" * 2**20, REJECT_BAD_TRACK_ID),
        ("car\n7", REJECT_BAD_TRACK_ID),
        ("id\x00", REJECT_BAD_TRACK_ID),
    ],
)
def test_blank_huge_or_control_track_ids_are_rejected(
    service: AnchorService, track: str, reason: str
) -> None:
    r = service.answer(_q(track))
    assert not r.valid and r.reason == reason and reason in REJECT_CAUSES
    assert r.k_kept == 0 and len(r.track_id) <= TRACK_ID_MAX_CHARS  # a 1 MB id is not echoed


@pytest.mark.parametrize("track", ["138951", "a" * TRACK_ID_MAX_CHARS, "Fußgänger/3"])
def test_ids_within_the_limit_are_answered(service: AnchorService, track: str) -> None:
    r = service.answer(_q(track))
    assert r.valid and r.track_id == track


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e10, 1e200, 1e300])
def test_a_huge_finite_quaternion_keeps_its_heading_through_answer(
    service: AnchorService, scale: float
) -> None:
    want = service.answer(_q("q"))
    q = tuple(scale * v for v in quaternion_from_yaw(FOCAL_YAW))
    got = service.answer(TrackQuery.from_pose("q", "map", 1, FOCAL_XY, q))  # type: ignore[arg-type]
    assert got.valid and abs(math.remainder(got.pose[2] - FOCAL_YAW, 2 * math.pi)) < 1e-12
    assert got.scene_type == want.scene_type
    np.testing.assert_array_equal(got.anchor_ids, want.anchor_ids)


def test_queue_latest_state_per_track_wins_and_every_drop_is_counted() -> None:
    q: LatestPerTrack[int] = LatestPerTrack(max_tracks=3)
    for i, track in enumerate(["a", "b", "a", "c", "a", "d"]):  # d pushes out a (first in line)
        q.put(track, i)
    assert [q.get(0), q.get(0), q.get(0), q.get(0)] == [("b", 1), ("c", 3), ("d", 5), None]
    c = q.counts
    assert (c.received, c.taken, c.superseded, c.overflowed, c.waiting) == (6, 3, 2, 1, 0)
    assert c.received == c.taken + c.dropped + c.waiting


def test_queue_wakes_a_waiting_consumer_and_close_releases_it() -> None:
    q: LatestPerTrack[str] = LatestPerTrack()
    got: list[tuple[str, str] | None] = []
    t = threading.Thread(target=lambda: got.extend([q.get(5.0), q.get(5.0)]))
    t.start()
    q.put("a", "s1")
    q.close()
    t.join(5.0)
    assert got == [("a", "s1"), None]


def test_builder_answers_from_the_old_map_while_building_and_refuses_a_huge_one(
    service: AnchorService, fixture_map: VectorMap
) -> None:
    old = service.map_state
    assert old is not None
    builder = MapBuilder(service)
    try:
        seq = builder.submit(square_map_json(fixture_map, 2000.0), source="/m")
        assert builder.wait_idle(10.0)
        (out,) = builder.poll()
        assert out.seq == seq and out.error is not None and out.error.cause == MAP_REJECT_TOO_LARGE
        assert service.map_state is old
        builder.submit(square_map_json(fixture_map, 250.0), source="/m")
        maps_seen = set()
        while builder.busy:  # answers flow during the build, from the old map
            maps_seen.add(service.answer(_q("t")).map_id)
        assert builder.wait_idle(30.0)
        (out,) = builder.poll()
        assert out.installed and service.map_state is out.state and old.map_id in maps_seen
        assert service.answer(_q("t")).map_id == out.state.map_id
    finally:
        assert builder.close(10.0)
        service.install_map(old)


def test_a_newer_submission_supersedes_the_waiting_and_the_building_ones(
    service: AnchorService, fixture_map: VectorMap
) -> None:
    old = service.map_state
    assert old is not None
    builder = MapBuilder(service)
    try:
        datas = [square_map_json(fixture_map, 200.0 + 10.0 * k) for k in range(3)]
        seqs = [builder.submit(d, source="/m") for d in datas]
        assert builder.wait_idle(30.0)
        outs = {o.seq: o for o in builder.poll()}
        assert sorted(outs) == seqs
        assert [outs[s].installed for s in seqs] == [False, False, True]
        assert outs[seqs[0]].superseded and outs[seqs[1]].superseded
        assert builder.counts.installed == 1 and builder.counts.superseded == 2
        assert service.map_state is outs[seqs[2]].state
    finally:
        builder.close(10.0)
        service.install_map(old)


def test_queue_put_without_notify_leaves_the_state_to_the_caller_until_notify() -> None:
    q: LatestPerTrack[str] = LatestPerTrack()
    got: list[tuple[str, str] | None] = []
    t = threading.Thread(target=lambda: got.append(q.get(5.0)))
    t.start()
    time.sleep(0.05)  # the consumer waits
    q.put("a", "s1", notify=False)
    time.sleep(0.2)
    assert got == [] and len(q) == 1  # not woken: the producer may still take it itself
    q.notify()
    t.join(5.0)
    assert got == [("a", "s1")] and q.counts.taken == 1


def test_queue_wait_does_not_take_and_is_false_once_closed_and_empty() -> None:
    q: LatestPerTrack[str] = LatestPerTrack()
    assert q.wait(0.01) is False
    q.put("a", "s1")
    assert q.wait(0.01) is True and len(q) == 1  # nothing taken
    q.close()
    assert q.wait() is True  # closed, a state still waits: it can be taken
    assert q.get(0) == ("a", "s1")
    assert q.wait() is False  # closed and empty: returns at once
