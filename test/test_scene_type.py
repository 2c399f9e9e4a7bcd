"""Scene classifier (Algorithm 1, SPEC section 3): lane graph, candidates, goal lanes, tag."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trajset_ros.argoverse.vector_map import VectorMap, points_to_json
from trajset_ros.classify.ground_truth import future_enters_intersection
from trajset_ros.classify.lane_graph import LaneGraph, clear_lane_graph_cache, get_lane_graph
from trajset_ros.classify.scene_type import (
    REASON_NO_LANE_NEAR,
    REASON_NO_LANES,
    REASON_NO_PARALLEL_LANE,
    REASON_NON_FINITE,
    classify_scene,
    goal_entry_distances,
)
from trajset_ros.classify.settings import (
    SETTING_PRESETS,
    ClassifierSettings,
    ClassifierSettingsError,
)

UNBOUNDED = SETTING_PRESETS["paper_unbounded"]  # the paper's text: DFS not bounded by reach
STATS = {"classified": 0}
FIXTURE_SOURCE = 205119377
FIXTURE_REACHABLE = {205119377, 205119424, 205119435, 205119385, 205119357}
FIXTURE_INTERSECTION_GOALS = {205119424, 205119385}


# ----------------------------------------------------------------------------- map builders
def lane_doc(
    lane_id: int,
    centerline: np.ndarray,
    successors: list[int],
    is_intersection: bool = False,
    lane_type: str = "VEHICLE",
    half_width: float = 1.75,
) -> dict[str, Any]:
    """An AV2 lane-segment JSON object around a centerline (boundaries offset by the normal)."""
    c = np.asarray(centerline, dtype=np.float64)
    d = np.gradient(c, axis=0)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    d = np.divide(d, n, out=np.zeros_like(d), where=n > 0)
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1)
    return {
        "id": lane_id,
        "is_intersection": is_intersection,
        "lane_type": lane_type,
        "centerline": points_to_json(c),
        "left_lane_boundary": points_to_json(c + half_width * normal),
        "right_lane_boundary": points_to_json(c - half_width * normal),
        "left_lane_mark_type": "NONE",
        "right_lane_mark_type": "NONE",
        "successors": successors,
        "predecessors": [],
        "left_neighbor_id": None,
        "right_neighbor_id": None,
    }


def make_map(lanes: list[dict[str, Any]], map_id: str = "synthetic") -> VectorMap:
    area = {"area_boundary": points_to_json(np.array([[-1e3, -1e3], [1e3, -1e3], [1e3, 1e3]]))}
    doc = {
        "lane_segments": {str(ln["id"]): ln for ln in lanes},
        "drivable_areas": {"1": area},
        "pedestrian_crossings": {},
    }
    return VectorMap.from_dict(doc, source="test", map_id=map_id)


def straight(x0: float, y0: float, x1: float, y1: float, n: int = 11) -> np.ndarray:
    return np.linspace([x0, y0], [x1, y1], n)


def corridor_map() -> VectorMap:
    """A -> B (intersection) -> C, plus an oncoming lane D and a bike lane E over A."""
    return make_map(
        [
            lane_doc(1, straight(0, 0, 20, 0), [2]),
            lane_doc(2, straight(20, 0, 40, 0), [3], is_intersection=True),
            lane_doc(3, straight(40, 0, 60, 0), [999]),  # dangling successor
            lane_doc(4, straight(20, 3.5, 0, 3.5), []),
            lane_doc(5, straight(0, -1, 20, -1), [2], lane_type="BIKE", is_intersection=True),
        ]
    )


# ----------------------------------------------------------------------------- fixture
@pytest.fixture(scope="module")
def fixture_map(fixture_map_path: Path) -> VectorMap:
    return VectorMap.from_file(fixture_map_path)


@pytest.fixture(scope="module")
def fixture_focal(fixture_scenario_dir: Path) -> tuple[np.ndarray, float, float, np.ndarray]:
    """(position (2,), heading, speed, future (60, 2)) of the real focal track, via av2."""
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )

    parquet = next(fixture_scenario_dir.glob("scenario_*.parquet"))
    scenario = load_argoverse_scenario_parquet(parquet)
    track = next(t for t in scenario.tracks if t.track_id == scenario.focal_track_id)
    states = {s.timestep: s for s in track.object_states}
    cur = states[49]
    future = np.array([states[t].position for t in range(50, 110)], dtype=np.float64)
    return np.array(cur.position), float(cur.heading), float(np.hypot(*cur.velocity)), future


def test_fixture_graph(fixture_map: VectorMap) -> None:
    g = LaneGraph.from_map(fixture_map)
    assert g.num_lanes == 34  # VEHICLE lanes only (README: 34 VEHICLE, 37 BIKE)
    assert all(fixture_map.lanes[i].lane_type != "BIKE" for i in g.graph.nodes)
    for u, v in g.graph.edges:
        assert v in fixture_map.lanes[u].successors
    # every successor pointing outside the crop is dropped, never a node
    dangling = {(u, s) for u, s in fixture_map.dangling_successors() if u in g.index_of}
    assert dangling <= set(g.dropped_successors)
    assert all(s not in g.graph for _, s in g.dropped_successors)


def test_fixture_scene_type(fixture_map: VectorMap, fixture_focal: Any) -> None:
    pos, heading, speed, _ = fixture_focal
    assert pos == pytest.approx([-421.92, 1445.48], abs=0.01)
    assert heading == pytest.approx(1.4896, abs=1e-4)
    result = classify_scene(get_lane_graph(fixture_map), pos, heading, UNBOUNDED)
    assert result.tag == 1
    assert result.scene_type == "intersection"
    assert result.reason is None
    assert result.source_lane == FIXTURE_SOURCE
    assert [c.lane_id for c in result.candidates] == [205119377, 205119494]
    src, other = result.candidates
    assert src.l1_distance_m < 0.25 and 3.0 < other.l1_distance_m < 3.5
    assert src.angle_deg < 10 and other.angle_deg < 10
    assert set(result.goal_lanes) == FIXTURE_REACHABLE
    assert result.goal_lanes[0] == FIXTURE_SOURCE
    graph = get_lane_graph(fixture_map).graph
    assert list(result.goal_lanes) == list(nx.dfs_preorder_nodes(graph, FIXTURE_SOURCE))
    inter = {i for i in result.goal_lanes if fixture_map.lanes[i].is_intersection}
    assert inter == FIXTURE_INTERSECTION_GOALS
    # the paper's literal reading (the first goal lane decides) tags the source lane: 0
    literal = classify_scene(
        get_lane_graph(fixture_map), pos, heading, SETTING_PRESETS["literal_first_lane"]
    )
    assert literal.tag == 0
    # the default reach bound, speed x 6 s + 10 m, still reaches the two intersection lanes
    # (~10 m ahead) but not the lanes behind them
    bounded = classify_scene(get_lane_graph(fixture_map), pos, heading, speed=speed)
    assert bounded.tag == 1
    assert bounded.goal_distance_bound_m == pytest.approx(speed * 6 + 10)
    assert set(bounded.goal_lanes) == {FIXTURE_SOURCE, *FIXTURE_INTERSECTION_GOALS}
    # no speed: bounded as a standing vehicle (10 m), the intersection is out of reach
    standing = classify_scene(get_lane_graph(fixture_map), pos, heading)
    assert (standing.tag, standing.goal_lanes) == (0, (FIXTURE_SOURCE,))
    assert standing.goal_distance_bound_m == 10.0


def test_fixture_ground_truth(fixture_map: VectorMap, fixture_focal: Any) -> None:
    # the focal track creeps ~2.1 m and waits ~10 m before the intersection: label 0
    _, _, _, future = fixture_focal
    assert not future_enters_intersection(fixture_map, future)
    # the same map with a future driven along the source lane's successor through it: label 1
    path = np.vstack(
        [fixture_map.lanes[205119385].centerline, fixture_map.lanes[205119357].centerline]
    )
    assert future_enters_intersection(fixture_map, path)


def test_graph_cache(fixture_map: VectorMap) -> None:
    clear_lane_graph_cache()
    g1 = get_lane_graph(fixture_map)
    assert get_lane_graph(fixture_map) is g1
    other = make_map([lane_doc(1, straight(0, 0, 10, 0), [])], map_id="other")
    assert get_lane_graph(other) is not g1
    assert get_lane_graph(fixture_map) is g1
    # the same file parsed again: same content, the cached graph is reused
    again = VectorMap.from_file(Path(fixture_map.source))
    assert again is not fixture_map and get_lane_graph(again) is g1
    # same map_id, different content (e.g. maps built in memory with one id): never shared
    a = make_map([lane_doc(1, straight(0, 0, 10, 0), [])], map_id="same")
    b = make_map([lane_doc(1, straight(0, 0, 10, 0), [], is_intersection=True)], map_id="same")
    ga, gb = get_lane_graph(a), get_lane_graph(b)
    assert ga is not gb and bool(gb.is_intersection[0]) and not bool(ga.is_intersection[0])
    assert classify_scene(get_lane_graph(a), (5.0, 0.0), 0.0).tag == 0
    assert classify_scene(get_lane_graph(b), (5.0, 0.0), 0.0).tag == 1
    assert not future_enters_intersection(a, straight(0, 0, 10, 0, 60))
    assert future_enters_intersection(b, straight(0, 0, 10, 0, 60))


# ----------------------------------------------------------------------------- semantics
def test_corridor() -> None:
    vm = corridor_map()
    g = LaneGraph.from_map(vm)
    assert set(g.graph.nodes) == {1, 2, 3, 4}  # the BIKE lane is never a node
    assert (3, 999) in g.dropped_successors
    r = classify_scene(g, (5.0, 0.3), 0.0, UNBOUNDED)
    assert (r.tag, r.source_lane, r.goal_lanes) == (1, 1, (1, 2, 3))
    assert [c.lane_id for c in r.candidates] == [1]  # lane 4 runs the other way
    # on lane 3, past the intersection: nothing ahead is an intersection lane
    r = classify_scene(g, (50.0, 0.0), 0.0)
    assert (r.tag, r.source_lane, r.goal_lanes) == (0, 3, (3,))
    # the oncoming lane, driven the right way
    r = classify_scene(g, (10.0, 3.5), math.pi)
    assert (r.tag, r.source_lane) == (0, 4)
    # heading threshold: 9 deg accepted, 11 deg rejected (default 10)
    assert classify_scene(g, (5.0, 0.0), math.radians(9)).source_lane == 1
    r = classify_scene(g, (5.0, 0.0), math.radians(11))
    assert r.tag is None and r.reason is not None
    assert r.reason.startswith(REASON_NO_PARALLEL_LANE)


def test_bounded_goals() -> None:
    g = LaneGraph.from_map(corridor_map())
    # 5 m into lane 1 (20 m long): lane 2 starts 15 m ahead, lane 3 35 m ahead
    for bound, goals, tag in [
        (10.0, (1,), 0),
        (15.0, (1, 2), 1),
        (34.0, (1, 2), 1),
        (40, (1, 2, 3), 1),
    ]:
        s = ClassifierSettings(goal_horizon_s=None, max_goal_distance_m=bound)
        r = classify_scene(g, (5.0, 0.0), 0.0, s)
        assert (r.goal_lanes, r.tag) == (goals, tag), bound
    s = ClassifierSettings(goal_horizon_s=6.0, goal_margin_m=10.0)
    assert classify_scene(g, (5.0, 0.0), 0.0, s, speed=0.5).goal_lanes == (1,)  # 13 m
    assert classify_scene(g, (5.0, 0.0), 0.0, s, speed=1.0).goal_lanes == (1, 2)  # 16 m
    assert classify_scene(g, (5.0, 0.0), 0.0, s, speed=-1.0).goal_lanes == (1, 2)  # |speed|
    # without a finite speed: bounded as a standing vehicle (10 m), never unbounded
    for speed in (None, math.nan, math.inf):
        r = classify_scene(g, (5.0, 0.0), 0.0, s, speed=speed)
        assert (r.goal_lanes, r.goal_distance_bound_m) == ((1,), 10.0), speed
    # max_goal_distance_m caps the reach bound: min(3 x 6 + 10, 12) = 12 m
    capped = ClassifierSettings(max_goal_distance_m=12.0)
    assert classify_scene(g, (5.0, 0.0), 0.0, capped, speed=3.0).goal_lanes == (1,)
    assert ClassifierSettings().goal_distance_bound(3.0) == 28.0
    assert UNBOUNDED.goal_distance_bound(3.0) is None


def test_all_candidates_roots() -> None:
    # two parallel lanes 3 m apart; only the farther one leads into an intersection
    vm = make_map(
        [
            lane_doc(1, straight(0, 0, 20, 0), [3]),
            lane_doc(2, straight(0, 3, 20, 3), [4]),
            lane_doc(3, straight(20, 0, 40, 0), []),
            lane_doc(4, straight(20, 3, 40, 3), [], is_intersection=True),
        ]
    )
    g = LaneGraph.from_map(vm)
    r = classify_scene(g, (5.0, 0.5), 0.0, speed=5.0)
    assert (r.source_lane, r.tag, r.goal_lanes) == (1, 0, (1, 3))
    for s in (SETTING_PRESETS["all_candidates"], SETTING_PRESETS["all_candidates_unbounded"]):
        r = classify_scene(g, (5.0, 0.5), 0.0, s, speed=5.0)
        assert (r.source_lane, r.tag, r.goal_lanes) == (1, 1, (1, 3, 2, 4))


def test_cycle_terminates() -> None:
    ring = [lane_doc(k, straight(10 * k, 0, 10 * k + 10, 0), [(k + 1) % 4]) for k in range(4)]
    ring[2]["is_intersection"] = True
    g = LaneGraph.from_map(make_map(ring))
    for s in (UNBOUNDED, ClassifierSettings(goal_horizon_s=None, max_goal_distance_m=1e6)):
        r = classify_scene(g, (5.0, 0.0), 0.0, s)
        assert r.tag == 1 and sorted(r.goal_lanes) == [0, 1, 2, 3]
    # a long ring (5,000 lanes): iterative searches, no recursion limit, bounded or not
    n = 5000
    long_ring = [
        lane_doc(k, np.array([[2.0 * k, 0.0], [2.0 * k + 2.0, 0.0]]), [(k + 1) % n])
        for k in range(n)
    ]
    long_ring[n - 1]["is_intersection"] = True
    g = LaneGraph.from_map(make_map(long_ring, map_id="long_ring"))
    r = classify_scene(g, (1.0, 0.0), 0.0, UNBOUNDED)
    assert r.tag == 1 and len(r.goal_lanes) == n
    r = classify_scene(g, (1.0, 0.0), 0.0, speed=1e4)  # the reach bound covers the ring
    assert r.tag == 1 and len(r.goal_lanes) == n
    r = classify_scene(g, (1.0, 0.0), 0.0, ClassifierSettings(max_goal_distance_m=100.0), 20.0)
    assert r.tag == 0 and len(r.goal_lanes) == 51  # lanes entered within 100 m: 0..50
    # a self-loop
    g = LaneGraph.from_map(make_map([lane_doc(7, straight(0, 0, 10, 0), [7])]))
    assert classify_scene(g, (2.0, 0.0), 0.0).goal_lanes == (7,)


@pytest.mark.parametrize(
    ("position", "heading", "reason"),
    [
        ((math.nan, 0.0), 0.0, REASON_NON_FINITE),
        ((0.0, math.inf), 0.0, REASON_NON_FINITE),
        ((5.0, 0.0), math.nan, REASON_NON_FINITE),
        ((5.0,), 0.0, REASON_NON_FINITE),
        ((5.0, 50.0), 0.0, REASON_NO_LANE_NEAR),
        ((1e7, -1e7), 0.0, REASON_NO_LANE_NEAR),
        ((5.0, 0.0), math.pi / 2, REASON_NO_PARALLEL_LANE),
    ],
)
def test_unknown(position: tuple[float, ...], heading: float, reason: str) -> None:
    g = LaneGraph.from_map(corridor_map())
    r = classify_scene(g, np.array(position), heading)
    assert r.tag is None and r.scene_type == "unknown" and r.source_lane is None
    assert r.reason is not None and r.reason.startswith(reason)
    assert r.goal_lanes == ()


def test_no_vehicle_lanes() -> None:
    vm = make_map([lane_doc(1, straight(0, 0, 20, 0), [], lane_type="BIKE")])
    r = classify_scene(LaneGraph.from_map(vm), (5.0, 0.0), 0.0)
    assert r.tag is None and r.reason is not None and r.reason.startswith(REASON_NO_LANES)


def test_settings_validation() -> None:
    for bad in (
        {"search_radius_m": 0.0},
        {"search_radius_m": math.nan},
        {"search_radius_m": "5"},
        {"search_radius_m": True},
        {"goal_horizon_s": -6.0},
        {"heading_threshold_deg": 200.0},
        {"max_goal_distance_m": -1.0},
        {"dfs_roots": "everything"},
        {"tag_rule": "most"},
    ):
        with pytest.raises(ClassifierSettingsError, match=next(iter(bad))):
            ClassifierSettings(**bad)
    with pytest.raises(ClassifierSettingsError, match="unknown"):
        ClassifierSettings.from_dict({"radius": 3.0})
    s = ClassifierSettings(max_goal_distance_m=30.0, dfs_roots="all_candidates")
    assert ClassifierSettings.from_dict(s.to_dict()) == s


def test_ground_truth_edges() -> None:
    vm = corridor_map()
    before = straight(0, 0, 15, 0, 60)
    assert not future_enters_intersection(vm, before)
    # one sample jumps across the intersection polygon between two steps: still "enters"
    jump = np.vstack([straight(0, 0, 18, 0, 30), straight(42, 0, 60, 0, 30)])
    assert future_enters_intersection(vm, jump)
    stopped = np.tile([[30.0, 0.0]], (60, 1))
    assert future_enters_intersection(vm, stopped)
    with_nan = before.copy()
    with_nan[10:] = np.nan
    assert not future_enters_intersection(vm, with_nan)
    # bike intersection lanes do not count for a vehicle (lane 5 overlaps lane 1 at y=-1)
    assert not future_enters_intersection(vm, straight(0, -1.0, 15, -1.0, 60))
    with pytest.raises(ValueError, match="future_xy"):
        future_enters_intersection(vm, np.zeros((60, 3)))


# ----------------------------------------------------------------------------- properties
@st.composite
def random_maps(draw: st.DrawFn) -> VectorMap:
    """Random lane networks: short polylines, random successors (cycles, dangling ids)."""
    n = draw(st.integers(1, 10))
    lanes = []
    for k in range(n):
        x0 = draw(st.floats(-20, 20))
        y0 = draw(st.floats(-20, 20))
        npts = draw(st.integers(2, 6))
        steps = draw(
            st.lists(
                st.tuples(st.floats(-6, 6), st.floats(-6, 6)), min_size=npts - 1, max_size=npts - 1
            )
        )
        pts = np.cumsum(np.vstack([[x0, y0], np.array(steps)]), axis=0)
        succ = draw(st.lists(st.integers(0, n + 2), max_size=3))  # n, n+1, n+2 dangle
        lane_type = draw(st.sampled_from(["VEHICLE", "VEHICLE", "BUS", "BIKE"]))
        lanes.append(lane_doc(k, pts, succ, draw(st.booleans()), lane_type))
    return make_map(lanes, map_id="random")


def reference_classify(
    vm: VectorMap, pos: np.ndarray, heading: float, s: ClassifierSettings
) -> tuple[int | None, int | None, set[int]]:
    """Brute-force reference: shapely distances, networkx descendants."""
    g = nx.DiGraph()
    usable = {i: ln for i, ln in vm.lanes.items() if ln.lane_type in ("VEHICLE", "BUS")}
    g.add_nodes_from(usable)
    g.add_edges_from((i, j) for i, ln in usable.items() for j in ln.successors if j in usable)
    u = np.array([math.cos(heading), math.sin(heading)])
    best: list[tuple[float, int]] = []
    p = shapely.Point(pos)
    for i, ln in usable.items():
        c = ln.centerline
        segs = [
            (c[j], c[j + 1]) for j in range(len(c) - 1) if np.linalg.norm(c[j + 1] - c[j]) > 1e-9
        ]
        if not segs:
            continue
        d = [shapely.LineString(sg).distance(p) for sg in segs]
        if min(d) > s.search_radius_m:
            continue
        # equally near segments (a shared vertex): the best aligned one gives the direction
        dirs = [(b - a) / np.linalg.norm(b - a) for a, b in segs]
        tied = [k for k in range(len(segs)) if d[k] <= min(d) + 1e-9]
        j = max(tied, key=lambda k: float(dirs[k] @ u))
        direction = dirs[j]
        if direction @ u < math.cos(math.radians(s.heading_threshold_deg)) - 1e-9:
            continue
        line = shapely.LineString(segs[j])
        q = np.array(line.interpolate(line.project(p)).coords[0])
        best.append((float(np.abs(q - pos).sum()), i))
    if not best:
        return None, None, set()
    source = min(best)[1]
    reach = {source} | nx.descendants(g, source)
    return int(any(vm.lanes[i].is_intersection for i in reach)), source, reach


def draw_pose(vm: VectorMap, data: st.DataObject) -> tuple[np.ndarray, float]:
    """A pose anywhere, or (mostly) near a lane point and roughly along the lane."""
    if data.draw(st.integers(0, 3)) == 0:
        xy = data.draw(st.tuples(st.floats(-40, 40), st.floats(-40, 40)))
        return np.array(xy), data.draw(st.floats(-4, 4))
    lane = data.draw(st.sampled_from(sorted(vm.lanes)))
    c = vm.lanes[lane].centerline
    j = data.draw(st.integers(0, len(c) - 2))
    t = data.draw(st.floats(0, 1))
    noise = data.draw(st.tuples(st.floats(-3, 3), st.floats(-3, 3)))
    d = c[j + 1] - c[j]
    heading = math.atan2(d[1], d[0]) + data.draw(st.floats(-0.4, 0.4))
    return c[j] + t * d + np.array(noise), heading


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    vm=random_maps(),
    data=st.data(),
    radius=st.sampled_from([2.0, 5.0, 15.0]),
    threshold=st.sampled_from([10.0, 30.0, 180.0]),
)
def test_property_matches_reference(
    vm: VectorMap, data: st.DataObject, radius: float, threshold: float
) -> None:
    pos, heading = draw_pose(vm, data)
    s = ClassifierSettings(
        search_radius_m=radius, heading_threshold_deg=threshold, goal_horizon_s=None
    )
    r = classify_scene(LaneGraph.from_map(vm), pos, heading, s)
    tag, source, reach = reference_classify(vm, pos, heading, s)
    if tag is None:
        assert r.tag is None and r.reason is not None
        return
    STATS["classified"] += 1
    # the L1 ranking can tie between lanes within float noise; compare on a clear winner only
    l1 = sorted(c.l1_distance_m for c in r.candidates)
    if len(l1) > 1 and l1[1] - l1[0] < 1e-9:
        return
    assert r.source_lane == source
    assert set(r.goal_lanes) == reach
    assert r.tag == tag
    assert r.tag == int(any(vm.lanes[i].is_intersection for i in r.goal_lanes))


@settings(max_examples=100, deadline=None)
@given(vm=random_maps(), bound=st.floats(0.0, 60.0), data=st.data())
def test_property_bounded_goals_match_dijkstra(
    vm: VectorMap, bound: float, data: st.DataObject
) -> None:
    g = LaneGraph.from_map(vm)
    if g.num_lanes == 0:
        return
    root = data.draw(st.integers(0, g.num_lanes - 1))
    along = data.draw(st.floats(0.0, 1.0)) * float(g.lane_length[root])
    got = goal_entry_distances(g, [root], [along], bound)
    # reference: networkx Dijkstra with edge weight = the length of the lane left behind
    ref = nx.DiGraph()
    ref.add_nodes_from(range(g.num_lanes))
    start = -1
    ref.add_node(start)
    for u in range(g.num_lanes):
        for v in g.successors_of(u).tolist():
            ref.add_edge(u, v, weight=float(g.lane_length[u]))
    for v in g.successors_of(root).tolist():
        ref.add_edge(start, v, weight=max(0.0, float(g.lane_length[root]) - along))
    dist = nx.single_source_dijkstra_path_length(ref, start)
    dist.pop(start)
    expected = {root: 0.0} | {v: d for v, d in dist.items() if d <= bound and v != root}
    assert set(got) == set(expected)
    for k, d in expected.items():
        assert got[k] == pytest.approx(d, abs=1e-9)
    # and the classifier's goal lanes are exactly those lanes
    assert set(_bounded(g, root, along, bound)) == set(expected)


def _bounded(g: LaneGraph, root: int, along: float, bound: float) -> tuple[int, ...]:
    from trajset_ros.classify.scene_type import _bounded_goals

    return _bounded_goals(g, [root], [along], bound)


@settings(max_examples=60, deadline=None)
@given(vm=random_maps())
def test_property_dfs_order_is_networkx(vm: VectorMap) -> None:
    g = LaneGraph.from_map(vm)
    for k in range(g.num_lanes):
        ours = [int(g.lane_ids[i]) for i in g.reachable_from(k)]
        assert ours == list(nx.dfs_preorder_nodes(g.graph, int(g.lane_ids[k])))


def test_settings_presets_are_valid() -> None:
    # the SPEC's default is the goal search bounded by reach; the paper's text is unbounded
    assert SETTING_PRESETS["paper"] == ClassifierSettings()
    assert ClassifierSettings().goal_horizon_s == 6.0 and ClassifierSettings().goal_margin_m == 10
    assert UNBOUNDED.goal_horizon_s is None and UNBOUNDED.max_goal_distance_m is None
    for name, s in SETTING_PRESETS.items():
        assert (s.goal_distance_bound(5.0) is None) == name.endswith("_unbounded"), name
    for s in SETTING_PRESETS.values():
        assert ClassifierSettings.from_dict(s.to_dict()) == s


@settings(max_examples=100, deadline=None)
@given(vm=random_maps(), data=st.data(), speed=st.floats(0, 30))
def test_property_every_preset_terminates_and_tags_reachable(
    vm: VectorMap, data: st.DataObject, speed: float
) -> None:
    g = LaneGraph.from_map(vm)
    pos, heading = draw_pose(vm, data)
    for name, s in SETTING_PRESETS.items():
        r = classify_scene(g, pos, heading, s, speed=speed)
        if r.tag is None:
            assert r.reason is not None and not r.goal_lanes, name
            continue
        roots = [c.lane_id for c in r.candidates]
        assert r.source_lane == roots[0] and r.goal_lanes[0] == roots[0]
        reach = set().union(*({k} | nx.descendants(g.graph, k) for k in roots))
        assert set(r.goal_lanes) <= reach, name
        assert len(set(r.goal_lanes)) == len(r.goal_lanes), name
        inter = [vm.lanes[i].is_intersection for i in r.goal_lanes]
        assert r.tag == int(inter[0] if s.tag_rule == "first" else any(inter)), name
