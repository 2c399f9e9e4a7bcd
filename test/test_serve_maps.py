"""Hostile map messages: refused with MapRejectedError (nothing else), the old map in force."""

from __future__ import annotations

import gc
import resource
import time
import weakref
from pathlib import Path

import numpy as np
import orjson
import pytest
from support.fixture_map import FOCAL_XY, FOCAL_YAW
from support.hostile_maps import (
    fixture_doc,
    many_lanes_map_json,
    mutated_map_json,
    overlapping_squares_map_json,
    square_map_json,
    star_map_json,
)
from support.sets import write_fixture_sets

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.dac.boundary import CLEARANCE_CAP, STATE_ON, make_skip_code
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.causes import (
    MAP_REJECT_CAUSES,
    MAP_REJECT_INVALID,
    MAP_REJECT_MALFORMED_JSON,
    MAP_REJECT_TOO_LARGE,
    REJECT_CAUSES,
    REJECT_OFF_MAP,
    MapRejectedError,
)
from trajset_ros.serve.query import TrackQuery
from trajset_ros.serve.settings import ServiceSettings


@pytest.fixture(scope="module")
def fixture_map(fixture_map_path: Path) -> VectorMap:
    return VectorMap.from_file(fixture_map_path)


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory, fixture_map: VectorMap) -> AnchorService:
    manifest = write_fixture_sets(tmp_path_factory.mktemp("sets"), 50)
    svc = AnchorService.from_manifest(manifest, ServiceSettings())
    svc.install_map(svc.build_map_state(fixture_map))
    return svc


def _refused(svc: AnchorService, data: bytes | str) -> MapRejectedError:
    kept = svc.map_state
    with pytest.raises(MapRejectedError) as info:
        svc.load_map_json(data, source="/m")
    assert svc.map_state is kept  # the old map stays in force
    assert info.value.cause in MAP_REJECT_CAUSES
    return info.value


def test_a_2km_drivable_square_is_refused_at_once_by_the_memory_bound(
    service: AnchorService, fixture_map: VectorMap
) -> None:
    t0 = time.perf_counter()
    err = _refused(service, square_map_json(fixture_map, 2000.0))
    assert time.perf_counter() - t0 < 1.0  # refused before anything is rasterized
    assert err.cause == MAP_REJECT_TOO_LARGE and "256 MiB" in str(err)
    assert service.answer(TrackQuery("a", "map", 1, *FOCAL_XY, FOCAL_YAW)).valid


@pytest.mark.parametrize("which", ["star", "squares"])
def test_costly_polygons_are_refused_before_any_raster_work(
    service: AnchorService, fixture_map: VectorMap, which: str
) -> None:
    """Issue 27: a 2,000-spike star (880 m box) and 500 overlapping 800 m squares pass the
    raster bound; the map cost bound refuses them from their vertices, the old map answering."""
    data = (
        star_map_json(fixture_map) if which == "star" else overlapping_squares_map_json(fixture_map)
    )
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    err = _refused(service, data)
    assert time.perf_counter() - t0 < 1.0
    assert (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024 < 50  # MiB
    assert err.cause == MAP_REJECT_TOO_LARGE and "map cost bound" in str(err)
    assert service.answer(TrackQuery("a", "map", 1, *FOCAL_XY, FOCAL_YAW)).valid


def test_deep_json_is_malformed_not_a_recursion_error(service: AnchorService) -> None:
    err = _refused(service, b'{"a":' * 100_000 + b"1" + b"}" * 100_000)
    assert err.cause == MAP_REJECT_MALFORMED_JSON
    assert _refused(service, b"[" * 100_000 + b"]" * 100_000).cause == MAP_REJECT_MALFORMED_JSON


def test_an_absurd_point_is_refused_and_a_pose_at_1e300_stays_off_map(
    service: AnchorService, fixture_map: VectorMap
) -> None:
    doc = fixture_doc(fixture_map)
    lane = next(iter(doc["lane_segments"].values()))
    lane["left_lane_boundary"][0]["x"] = 1e308
    err = _refused(service, orjson.dumps(doc))
    # refused by the map layer, naming the lane and field
    assert err.cause == MAP_REJECT_INVALID and "left_lane_boundary[0]" in str(err)
    far = service.answer(TrackQuery("a", "map", 1, 1e300, FOCAL_XY[1], 0.0))
    assert not far.valid and far.reason == REJECT_OFF_MAP


def test_a_zero_area_drivable_area_is_refused(
    service: AnchorService, fixture_map: VectorMap
) -> None:
    doc = fixture_doc(fixture_map)
    for area in doc["drivable_areas"].values():
        p = area["area_boundary"][0]
        area["area_boundary"] = [p, {**p, "x": p["x"] + 1.0}, {**p, "x": p["x"] + 2.0}]
    err = _refused(service, orjson.dumps(doc))
    assert err.cause == MAP_REJECT_INVALID and "m^2" in str(err)


def test_fuzzed_map_json_raises_only_map_rejected_error(
    service: AnchorService, fixture_map: VectorMap
) -> None:
    """A corrupted map is refused (the fixture map stays in force and still answers at the focal
    pose) or accepted (then it is the map in force, and the answer at the focal pose is valid
    with finite anchors or a documented reject): both branches are taken."""
    doc = fixture_doc(fixture_map)
    rng = np.random.default_rng(16)
    fixture_state = service.map_state
    assert fixture_state is not None
    on_map = TrackQuery("a", "map", 1, *FOCAL_XY, FOCAL_YAW)
    assert service.answer(on_map).valid  # the query is on the fixture map
    refused = accepted = 0
    try:
        for _ in range(60):  # bench/serve_probes.py runs thousands
            data = mutated_map_json(doc, rng)
            try:
                state = service.load_map_json(data, source="/fuzz")
            except MapRejectedError as exc:
                assert exc.cause in MAP_REJECT_CAUSES
                assert service.map_state is fixture_state
                assert service.answer(on_map).valid
                refused += 1
                continue
            accepted += 1
            assert service.map_state is state
            res = service.answer(on_map)
            if res.valid:
                got = np.frombuffer(res.xy, dtype=np.float32)
                assert res.k_kept >= 1 and got.size == res.k_kept * 120
                assert np.isfinite(got).all()
            else:
                assert res.reason in REJECT_CAUSES
            service.install_map(fixture_state)
    finally:
        service.install_map(fixture_state)
    assert refused > 0 and accepted > 0, (refused, accepted)


def test_replaced_maps_are_not_kept_alive_by_the_lane_graph_cache(
    tmp_path: Path, fixture_map: VectorMap
) -> None:
    svc = AnchorService.from_manifest(
        write_fixture_sets(tmp_path, 20), ServiceSettings(dac_enabled=False)
    )
    graphs = []
    for tag in range(3):
        state = svc.load_map_json(many_lanes_map_json(fixture_map, 2, tag + 1), source="/m")
        graphs.append(weakref.ref(state.lane_graph))
        del state
    gc.collect()
    assert [g() is not None for g in graphs] == [False, False, True]  # only the map in force


def test_the_skip_code_scratch_in_one_byte_matches_the_chessboard_distance() -> None:
    rng = np.random.default_rng(3)
    state = (rng.random((40, 600)) > 0.002).astype(np.uint8)  # long runs: the cap is reached
    code = make_skip_code(state)
    rows, cols = np.indices(state.shape)
    off = np.argwhere(state != STATE_ON)
    h, w = state.shape
    for r, c in [(20, 300), (0, 0), (39, 599), (5, 17), *map(tuple, rng.integers(0, 40, (5, 2)))]:
        if state[r, c] != STATE_ON:
            assert code[r, c] == 0
            continue
        edge = min(r, c, h - 1 - r, w - 1 - c) + 1
        near = np.abs(off - (r, c)).max(axis=1).min() if len(off) else edge
        assert code[r, c] == min(edge, near, CLEARANCE_CAP) + 1
    assert rows.shape == cols.shape
