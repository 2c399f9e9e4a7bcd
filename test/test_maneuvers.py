"""Maneuver keys of Algorithm 1's goal lanes and the ``maneuver`` cluster scheme (issue 23)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from support.fixture_map import FOCAL_XY, FOCAL_YAW
from support.sets import write_state_fixture_sets
from test_scene_type import lane_doc, make_map

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.classify.lane_graph import LaneGraph
from trajset_ros.classify.maneuvers import goal_lane_key
from trajset_ros.classify.scene_type import classify_scene
from trajset_ros.core import turns as mv
from trajset_ros.ros.track_msgs import odometry_msg, track_query
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.settings import ServiceSettings
from trajset_ros.sets.artifacts import load_manifest
from trajset_ros.sets.clusters import ClusterScheme, ClusterSchemeError

MANEUVER = ClusterScheme.named("maneuver")


@pytest.fixture(scope="module")
def fixture_map(fixture_map_path: Path) -> VectorMap:
    return VectorMap.from_file(fixture_map_path)


def arc(turn_deg: float, length: float = 40.0, n: int = 60) -> np.ndarray:
    """(n, 2) points along a circular arc from the origin heading +x, turning ``turn_deg``."""
    s = np.linspace(length / n, length, n)
    if turn_deg == 0.0:
        return np.stack([s, np.zeros(n)], axis=1)
    r = length / math.radians(abs(turn_deg))
    a = s / r
    y = r * (1.0 - np.cos(a))
    return np.stack([r * np.sin(a), math.copysign(1.0, turn_deg) * y], axis=1)


def test_future_turns_label_straight_left_right_and_standing() -> None:
    futures = np.stack([arc(0.0), arc(80.0), arc(-80.0), arc(20.0), arc(90.0, length=1.0)])
    got = mv.future_turns(futures).tolist()
    assert got == [mv.TURN_STRAIGHT, mv.TURN_LEFT, mv.TURN_RIGHT, mv.TURN_STRAIGHT, 0]
    assert mv.future_key(arc(80.0)) == "sl" and mv.future_key(arc(-80.0)) == "sr"
    assert mv.future_key(arc(0.0)) == "s"
    # a stop at the end of a turn: the end point's bearing decides, not a zero last second
    stop = arc(-80.0)
    stop[-15:] = stop[-15]
    assert mv.future_key(stop) == "sr"
    # a lower threshold makes a gentle curve a turn
    assert mv.future_key(arc(20.0), turn_deg=10.0) == "sl"


def test_allowed_by_keeps_straight_and_the_keys_turns() -> None:
    turns = np.array([mv.TURN_STRAIGHT, mv.TURN_LEFT, mv.TURN_RIGHT])
    assert mv.allowed_by("s", turns).tolist() == [True, False, False]
    assert mv.allowed_by("sl", turns).tolist() == [True, True, False]
    assert mv.allowed_by("sr", turns).tolist() == [True, False, True]
    assert mv.allowed_by("slr", turns).tolist() == [True, True, True]


def _junction(turn_successors: dict[int, float]) -> VectorMap:
    """A 30 m source lane along +x, then successors turning by the given angles (deg)."""
    src = np.stack([np.linspace(-30.0, 0.0, 31), np.zeros(31)], axis=1)
    lanes = [lane_doc(1, src, list(turn_successors))]
    for lane_id, turn in turn_successors.items():
        lanes.append(lane_doc(lane_id, arc(turn, 15.0, 16), [], is_intersection=True))
    return make_map(lanes, map_id=f"junction{sorted(turn_successors.items())}")


@pytest.mark.parametrize(
    ("turns", "key"),
    [
        ({2: 0.0}, "s"),
        ({2: 0.0, 3: 90.0}, "sl"),
        ({2: -90.0}, "sr"),
        ({2: 0.0, 3: 90.0, 4: -90.0}, "slr"),
        ({3: 175.0}, "sl"),  # a U-turn counts by its sign
    ],
)
def test_goal_lane_key_reads_the_goal_lanes_end_headings(turns: dict[int, float], key: str) -> None:
    graph = LaneGraph.from_map(_junction(turns))
    res = classify_scene(graph, (-5.0, 0.0), 0.0, speed=5.0)
    assert set(res.goal_lanes) == {1, *turns}
    assert goal_lane_key(graph, res, 0.0) == key
    # beyond the reach bound the turn lanes are no goal lanes: straight only
    far = classify_scene(graph, (-29.0, 0.0), 0.0, speed=0.0)
    assert far.goal_lanes == (1,) and goal_lane_key(graph, far, 0.0) == "s"


def test_goal_lane_key_of_an_unknown_scene_allows_everything() -> None:
    graph = LaneGraph.from_map(_junction({2: 90.0}))
    res = classify_scene(graph, (-5.0, 50.0), 0.0, speed=5.0)
    assert res.tag is None and goal_lane_key(graph, res, 0.0) == "slr"
    assert goal_lane_key(graph, classify_scene(graph, (-5.0, 0.0), 0.0), math.nan) == "slr"


def test_maneuver_scheme_clusters_parents_and_pools() -> None:
    s = MANEUVER
    assert s.name == "maneuver" and not s.by_scene_type
    assert s.speed_clusters[:5] == (
        "all_v00-01",
        "all_v01-05",
        "all_v05-10",
        "all_v10-15",
        "all_v15-up",
    )
    assert "all_v00-01_s" not in s.clusters and "all_v05-10_sl" in s.clusters
    assert s.parent("all_v05-10_sr") == "all_v05-10" and s.parent("all_v05-10") == "all"
    assert s.split("all_v05-10_sr") == ("all", "v05-10")
    assert s.cluster_of("intersection", 7.0, "s") == "all_v05-10_s"
    assert s.cluster_of("unknown", 7.0, "slr") == "all_v05-10"
    assert s.cluster_of("intersection", 0.5, "s") == "all_v00-01"  # standing: not split
    assert s.serve_key("non_intersection", math.nan, "s") == "non_intersection"
    types = ["intersection"] * 4
    speeds = [7.0, 7.0, 7.0, 2.0]
    turns = [mv.TURN_STRAIGHT, mv.TURN_LEFT, mv.TURN_RIGHT, mv.TURN_LEFT]
    assert s.rows_of("all_v05-10_s", types, speeds, turns).tolist() == [0]
    assert s.rows_of("all_v05-10_sl", types, speeds, turns).tolist() == [0, 1]
    assert s.rows_of("all_v05-10", types, speeds, turns).tolist() == [0, 1, 2]
    with pytest.raises(ClusterSchemeError, match="turns"):
        s.rows_of("all_v05-10_s", types, speeds)
    assert ClusterScheme.from_dict(s.to_dict()) == s
    # the other schemes do not split by maneuver
    speed = ClusterScheme.named("speed")
    assert speed.cluster_of("intersection", 7.0, "s") == "all_v05-10"
    assert speed.maneuver("all_v05-10_s") is None
    with pytest.raises(ClusterSchemeError):
        ClusterScheme(by_scene_type=True, by_maneuver=True)
    with pytest.raises(ClusterSchemeError, match="turn_deg"):
        ClusterScheme(by_scene_type=False, by_maneuver=True, turn_deg=120.0)


def test_service_serves_the_goal_lanes_maneuver_cluster(
    tmp_path: Path, fixture_map: VectorMap
) -> None:
    manifest = write_state_fixture_sets(tmp_path / "m", MANEUVER, k=100)
    assert load_manifest(manifest).scheme == MANEUVER
    svc = AnchorService.from_manifest(manifest, ServiceSettings())
    svc.install_map(svc.build_map_state(fixture_map))
    graph = svc._map.lane_graph if svc._map is not None else None
    assert graph is not None
    res = classify_scene(graph, np.array(FOCAL_XY), FOCAL_YAW, speed=7.0)
    key = goal_lane_key(graph, res, FOCAL_YAW)
    want = "all_v05-10" if key == "slr" else f"all_v05-10_{key}"
    r = svc.answer(track_query(odometry_msg("1", 49_000_000_000, *FOCAL_XY, FOCAL_YAW, vx=7.0)))
    assert r.valid and r.cluster == want and r.set_name == f"{want}-random-k100"
    assert r.maneuver == key
    assert r.local_set is svc.sets[want].trajectories
