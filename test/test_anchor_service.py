"""The node's core without ROS: classify, place, prune on the real fixture map."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support.fixture_map import (
    AGAINST_XY,
    AGAINST_YAW,
    FOCAL_SPEED,
    FOCAL_XY,
    FOCAL_YAW,
    STRAIGHT_XY,
    STRAIGHT_YAW,
    drivable_union,
    exact_inside,
)
from support.sets import write_fixture_sets

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.geometry import to_map_frame
from trajset_ros.dac.placement import place_set
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.causes import (
    MAP_REJECT_INVALID,
    MAP_REJECT_MALFORMED_JSON,
    REJECT_NAN_POSE,
    REJECT_NO_MAP,
    REJECT_NO_TRACK_ID,
    REJECT_OFF_MAP,
    REJECT_WRONG_FRAME,
    MapRejectedError,
)
from trajset_ros.serve.query import TrackQuery
from trajset_ros.serve.settings import ServiceSettings
from trajset_ros.sets.artifacts import load_manifest


@pytest.fixture(scope="module")
def manifest(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_fixture_sets(tmp_path_factory.mktemp("sets"))


@pytest.fixture(scope="module")
def fixture_map(fixture_map_path: Path) -> VectorMap:
    return VectorMap.from_file(fixture_map_path)


STRICT = {
    "dac_margin_m": 0.0,
    "dac_min_kept": 0,
    "dac_off_road_unpruned": False,
}  # the paper's rule (SPEC section 4)


def _service(manifest: Path, vector_map: VectorMap | None = None, **kw: object) -> AnchorService:
    svc = AnchorService.from_manifest(manifest, ServiceSettings(**kw))  # type: ignore[arg-type]
    if vector_map is not None:
        svc.install_map(svc.build_map_state(vector_map))
    return svc


def _q(
    xy: tuple[float, float],
    yaw: float,
    track: str = "138951",
    frame: str = "map",
    speed: float = FOCAL_SPEED,
) -> TrackQuery:
    return TrackQuery(
        track_id=track,
        frame_id=frame,
        stamp_ns=49_000_000_000,
        x=xy[0],
        y=xy[1],
        yaw=yaw,
        speed=speed,
    )


@given(
    x=st.floats(-5000, 5000),
    y=st.floats(-5000, 5000),
    yaw=st.floats(-math.pi, math.pi),
    seed=st.integers(0, 100),
)
@settings(max_examples=40, deadline=None)
def test_place_set_matches_the_numpy_reference(x: float, y: float, yaw: float, seed: int) -> None:
    local = np.random.default_rng(seed).normal(scale=30.0, size=(7, 60, 2)).astype(np.float32)
    got = place_set(local, x, y, yaw)
    want = to_map_frame(local, np.array([x, y]), yaw)
    assert got.dtype == np.float32
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-3)


def test_fixture_pose_is_intersection_and_keeps_exactly_the_compliant_anchors(
    manifest: Path, fixture_map: VectorMap
) -> None:
    svc = _service(manifest, fixture_map, **STRICT)
    r = svc.answer(_q(FOCAL_XY, FOCAL_YAW))
    assert r.valid and r.reason is None and not r.dac_fallback
    assert r.scene_type == "intersection"
    assert r.scene is not None and r.scene.source_lane == 205119377
    served = load_manifest(manifest).load_served()["intersection"]
    assert r.set_name == served.name and r.k_total == served.size
    # ids index the served set; the kept anchors are that set placed at the pose.
    assert np.all(np.diff(r.anchor_ids.astype(np.int64)) > 0)
    placed_all = to_map_frame(served.trajectories, np.array(FOCAL_XY), FOCAL_YAW)
    np.testing.assert_allclose(r.anchors, placed_all[r.anchor_ids], atol=1e-3)
    # Exact polygon containment (shapely): kept = exactly the anchors wholly inside.
    union = drivable_union(fixture_map)
    np.testing.assert_array_equal(np.flatnonzero(exact_inside(union, placed_all)), r.anchor_ids)
    assert exact_inside(union, r.anchors).all()
    assert r.dac == pytest.approx(r.k_kept / r.k_total)
    assert 0 < r.k_kept < r.k_total  # some anchors leave this small map crop
    # the reach bound (SPEC 3): standing at the same pose, the intersection ~10 m ahead is
    # beyond the 10 m margin, and so is it when the speed is unknown (NaN)
    for speed in (0.0, math.nan):
        standing = svc.answer(_q(FOCAL_XY, FOCAL_YAW, speed=speed))
        assert standing.valid and standing.scene_type == "non_intersection", speed


@pytest.mark.parametrize(
    ("xy", "yaw"), [(FOCAL_XY, FOCAL_YAW), (STRAIGHT_XY, STRAIGHT_YAW), (AGAINST_XY, AGAINST_YAW)]
)
def test_5k_set_pruning_equals_exact_containment(
    tmp_path: Path, fixture_map: VectorMap, xy: tuple[float, float], yaw: float
) -> None:
    big = write_fixture_sets(
        tmp_path, {"intersection": 5000, "non_intersection": 5000, "all": 5000}
    )
    svc = _service(big, fixture_map, **STRICT)
    r = svc.answer(_q(xy, yaw))
    placed_all = to_map_frame(svc.sets[r.scene_type].trajectories, np.array(xy), yaw)
    want = np.flatnonzero(exact_inside(drivable_union(fixture_map), placed_all))
    np.testing.assert_array_equal(r.anchor_ids, want)


def test_other_scene_types_and_the_fallback(manifest: Path, fixture_map: VectorMap) -> None:
    svc = _service(manifest, fixture_map)
    sets = load_manifest(manifest).load_served()
    straight = svc.answer(_q(STRAIGHT_XY, STRAIGHT_YAW))
    assert straight.valid and straight.scene_type == "non_intersection"
    assert straight.set_name == sets["non_intersection"].name
    against = svc.answer(_q(AGAINST_XY, AGAINST_YAW))
    assert against.valid and against.scene_type == "unknown"  # a real answer: fallback set
    assert against.set_name == sets["unknown"].name
    assert against.scene is not None and against.scene.tag is None


def test_actor_output_frame_returns_the_stored_anchors(
    manifest: Path, fixture_map: VectorMap
) -> None:
    svc = _service(manifest, fixture_map, output_frame="actor")
    r = svc.answer(_q(FOCAL_XY, FOCAL_YAW, track="t7"))
    served = svc.sets["intersection"]
    assert r.frame_id == "t7/actor"
    np.testing.assert_array_equal(r.anchors, served.trajectories[r.anchor_ids])
    in_map = _service(manifest, fixture_map).answer(_q(FOCAL_XY, FOCAL_YAW))
    np.testing.assert_array_equal(r.anchor_ids, in_map.anchor_ids)  # DAC on the placed set


def test_dac_disabled_keeps_every_anchor(manifest: Path, fixture_map: VectorMap) -> None:
    svc = _service(manifest, fixture_map, dac_enabled=False)
    r = svc.answer(_q(FOCAL_XY, FOCAL_YAW))
    assert svc.map_state is not None and svc.map_state.raster is None
    assert r.k_kept == r.k_total and r.dac is None
    np.testing.assert_array_equal(r.anchor_ids, np.arange(r.k_total))


@pytest.mark.parametrize(
    ("query", "cause"),
    [
        (_q(FOCAL_XY, FOCAL_YAW, track=""), REJECT_NO_TRACK_ID),
        (_q(FOCAL_XY, FOCAL_YAW, frame="odom"), REJECT_WRONG_FRAME),
        (_q((math.nan, 1445.0), FOCAL_YAW), REJECT_NAN_POSE),
        (_q(FOCAL_XY, math.nan), REJECT_NAN_POSE),
        (_q((math.inf, 0.0), 0.0), REJECT_NAN_POSE),
        (_q((5000.0, -3000.0), 0.0), REJECT_OFF_MAP),
    ],
)
def test_bad_track_states_are_rejected_without_anchors(
    manifest: Path, fixture_map: VectorMap, query: TrackQuery, cause: str
) -> None:
    r = _service(manifest, fixture_map).answer(query)
    assert not r.valid and r.reason == cause
    assert r.scene_type == "unknown" and r.k_kept == 0 and r.set_name is None


def test_no_map_yet(manifest: Path) -> None:
    r = _service(manifest).answer(_q(FOCAL_XY, FOCAL_YAW))
    assert not r.valid and r.reason == REJECT_NO_MAP and r.k_kept == 0


def test_bad_map_keeps_the_previous_one(manifest: Path, fixture_map_path: Path) -> None:
    svc = _service(manifest)
    good = svc.load_map_json(fixture_map_path.read_bytes(), source="test")
    with pytest.raises(MapRejectedError) as exc:
        svc.load_map_json(b'{"lane_segments": {', source="test")
    assert exc.value.cause == MAP_REJECT_MALFORMED_JSON
    with pytest.raises(MapRejectedError) as exc:
        svc.load_map_json(b'{"lane_segments": {}}', source="test")
    assert exc.value.cause == MAP_REJECT_INVALID and "drivable_areas" in str(exc.value)
    with pytest.raises(MapRejectedError) as exc:
        svc.load_map_json(b'{"lane_segments": {}, "drivable_areas": {}}', source="test")
    assert exc.value.cause == MAP_REJECT_INVALID and "no drivable area" in str(exc.value)
    assert svc.map_state is good
    assert svc.answer(_q(FOCAL_XY, FOCAL_YAW)).valid


def test_service_needs_a_set_per_scene_type(manifest: Path) -> None:
    sets = load_manifest(manifest).load_served()
    del sets["unknown"]
    with pytest.raises(ValueError, match="unknown"):
        AnchorService(sets, ServiceSettings())


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"output_frame": "odom"}, "output_frame"),
        ({"raster_resolution_m": 0.0}, "raster_resolution_m"),
        ({"map_frame": ""}, "map_frame"),
        ({"kernel_threads": 0}, "kernel_threads"),
    ],
)
def test_service_settings_are_validated(kw: dict[str, object], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        ServiceSettings(**kw)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("xy", "yaw"), [(FOCAL_XY, FOCAL_YAW), (STRAIGHT_XY, STRAIGHT_YAW), (AGAINST_XY, AGAINST_YAW)]
)
def test_split_dac_pass_gives_the_same_answer(
    tmp_path: Path, fixture_map: VectorMap, xy: tuple[float, float], yaw: float
) -> None:
    big = write_fixture_sets(
        tmp_path, {"intersection": 3000, "non_intersection": 3000, "all": 3000}
    )
    one = AnchorService.from_manifest(big, ServiceSettings(kernel_threads=1))
    three = AnchorService.from_manifest(big, ServiceSettings(kernel_threads=3))
    assert one.pool is None and three.pool is not None
    state = one.build_map_state(fixture_map)
    one.install_map(state)
    three.install_map(state)
    a, b = one.answer(_q(xy, yaw)), three.answer(_q(xy, yaw))
    assert 0 < a.k_kept < a.k_total
    np.testing.assert_array_equal(a.anchor_ids, b.anchor_ids)
    three.close()
    assert three.pool is None
    np.testing.assert_array_equal(three.answer(_q(xy, yaw)).anchor_ids, a.anchor_ids)
