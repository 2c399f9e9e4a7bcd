"""Assemble and write synthetic AV2 motion-forecasting scenarios.

One scene = a road network (:mod:`trajset_ros.synth.road_network`), a focal vehicle with a
maneuver along a lane path (:mod:`trajset_ros.synth.motion`), the AV and a few other agents
(:mod:`trajset_ros.synth.agents`), the map cropped around the AV and focal paths. A scene is a
deterministic function of ``(seed, index)`` (its own ``numpy`` generator seeded with both), so
datasets are byte-identical for a seed whatever the number of workers.

Files per scenario, in the AV2 dataset layout under ``OUT/<scenario_id>/``:
``scenario_<id>.parquet`` (written by av2's ``serialize_argoverse_scenario_parquet``),
``log_map_archive_<id>.json`` (``VectorMap.to_json_dict()``) and the sidecar
``synth_meta_<id>.json`` (maneuver, ground truth ``enters_intersection`` and scene facts).
"""

from __future__ import annotations

import hashlib
import math
import os
import uuid
from collections import Counter
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
import orjson
import shapely

from trajset_ros.av2.vector_map import VEHICLE_LANE_TYPES, VectorMap
from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat64
from trajset_ros.core.constants import CURRENT_STEP, NUM_OBSERVED_STEPS, NUM_TOTAL_STEPS
from trajset_ros.synth.agents import (
    CATEGORY_FOCAL,
    CATEGORY_SCORED,
    CATEGORY_UNSCORED,
    AgentTrack,
    av_track,
    other_agents,
)
from trajset_ros.synth.motion import (
    DT,
    LanePath,
    LongitudinalProfile,
    StopPoint,
    curve_speed_limit,
    lane_change_motion,
    make_path,
    simulate_longitudinal,
    states_from_motion,
)
from trajset_ros.synth.road_network import (
    TURN_LEFT,
    TURN_RIGHT,
    TURN_STRAIGHT,
    RoadNetwork,
    build_network,
    crop_network,
)

GENERATOR_VERSION: Final[int] = 2
META_FORMAT: Final[str] = "trajset-synth-meta"
MANEUVERS: Final[tuple[str, ...]] = (
    "straight",
    "left_turn",
    "right_turn",
    "lane_change",
    "stop_and_go",
    "slow_for_intersection",
)
PLACEMENTS: Final[tuple[str, ...]] = ("approach", "inside", "departed", "far", "no_junction")
MAP_KIND_WEIGHTS: Final[dict[str, float]] = {
    "four_way": 0.35,
    "t_junction": 0.25,
    "straight_road": 0.15,
    "curved_road": 0.25,
}
START_TIMESTAMP_NS: Final[int] = 315_966_000_000_000_000  # 2020-01-06 (AV2 era), GPS ns
STEP_NS: Final[int] = 100_000_000


@dataclass(frozen=True)
class FocalPlan:
    """The focal vehicle's motion.

    Attributes:
        path: the lane path it ends on.
        profile: progress along the path.
        xy: (110, 2) clean positions.
        tangent: (110,) path tangent headings.
        maneuver: one of :data:`MANEUVERS`.
        placement: one of :data:`PLACEMENTS`.
        turn: junction turn covered by the 110 steps (``straight``, ``left``, ``right``) or None.
    """

    path: LanePath
    profile: LongitudinalProfile
    xy: NDArrayFloat64
    tangent: NDArrayFloat64
    maneuver: str
    placement: str
    turn: str | None


@dataclass(frozen=True)
class SyntheticScene:
    """A generated scenario before writing.

    Attributes:
        scenario_id: the scenario id (a UUID from seed and index).
        tracks: focal first, then the AV and the other agents.
        vector_map: the cropped map.
        city_name: AV2 city name.
        start_timestamp_ns: timestamp of step 0.
        meta: the sidecar document.
    """

    scenario_id: str
    tracks: list[AgentTrack]
    vector_map: VectorMap
    city_name: str
    start_timestamp_ns: int
    meta: dict[str, Any]

    @property
    def focal(self) -> AgentTrack:
        """The focal track."""
        return self.tracks[0]


def scenario_uuid(seed: int, index: int) -> str:
    """Deterministic scenario id: a version-4-style UUID from sha256(seed, index)."""
    digest = hashlib.sha256(f"trajset-synth:{seed}:{index}".encode()).digest()
    return str(uuid.UUID(bytes=digest[:16], version=4))


def scene_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of scene ``index`` of dataset ``seed``."""
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, int(seed) >> 32, int(index)])


def _choice(rng: np.random.Generator, weights: dict[str, float]) -> str:
    keys = list(weights)
    p = np.asarray([weights[k] for k in keys], dtype=np.float64)
    return keys[int(rng.choice(len(keys), p=p / p.sum()))]


def _lane_seq(ids_by_piece: tuple[int, ...], forward: bool) -> list[int]:
    return list(ids_by_piece) if forward else list(ids_by_piece)[::-1]


def _path_of(net: RoadNetwork, seq: list[int]) -> LanePath:
    lanes = [net.lanes[i] for i in seq]
    return make_path([ln.centerline for ln in lanes], seq, [ln.is_intersection for ln in lanes])


def _junction_paths(
    net: RoadNetwork, rng: np.random.Generator, want_turn: str | None
) -> tuple[list[int], int, int, str]:
    """A lane sequence incoming arm -> connector -> outgoing arm.

    Returns:
        (lane ids, incoming arm index, incoming lane index, turn of the connector).
    """
    options = []
    for a, road in enumerate(net.roads):
        for i, table in enumerate(road.bwd):
            for c in net.lanes[table[0]].successors:
                ln = net.lanes.get(c)
                if ln is None or not ln.is_intersection or ln.lane_type != "VEHICLE":
                    continue
                options.append((a, i, c, ln.turn))
    matching = [o for o in options if want_turn is None or o[3] == want_turn]
    if not matching:
        matching = options
    a, i, c, turn = matching[int(rng.integers(len(matching)))]
    dst = net.lanes[c].successors[0]
    out_road = net.roads[net.lanes[dst].road]
    j = net.lanes[dst].lane_index
    seq = [*_lane_seq(net.roads[a].bwd[i], forward=False), c, *out_road.fwd[j]]
    return seq, a, i, turn


def _swap_incoming_lane(
    net: RoadNetwork, arm: int, lane_index: int, rng: np.random.Generator
) -> list[int] | None:
    """A path from the neighbour of incoming lane ``lane_index`` through the junction."""
    road = net.roads[arm]
    nbrs = [k for k in (lane_index - 1, lane_index + 1) if 0 <= k < road.n_bwd]
    if not nbrs:
        return None
    k = nbrs[int(rng.integers(len(nbrs)))]
    conns = [
        c
        for c in net.lanes[road.bwd[k][0]].successors
        if c in net.lanes and net.lanes[c].lane_type == "VEHICLE"
    ]
    if not conns:
        return None
    c = conns[int(rng.integers(len(conns)))]
    dst = net.lanes[c].successors[0]
    out_road = net.roads[net.lanes[dst].road]
    return [*_lane_seq(road.bwd[k], False), c, *out_road.fwd[net.lanes[dst].lane_index]]


def plan_focal(net: RoadNetwork, rng: np.random.Generator) -> FocalPlan:
    """Draw the focal maneuver and simulate its 110 steps.

    Junction maps place the focal vehicle approaching (it reaches the junction in the future),
    inside, departed (through the junction before t=49) or far from the junction; plain roads
    place it anywhere. The maneuver is drawn to fit the placement; the scene's ground truth is
    computed later from geometry, never from these labels.

    Args:
        net: the network.
        rng: random generator.

    Returns:
        The plan.
    """
    lc_duration = float(rng.uniform(3.0, 6.0))
    lc_start = float(rng.uniform(0.5, 7.5))
    path_b: LanePath | None = None
    stops: list[StopPoint] = []
    if net.has_junction:
        placement = _choice(rng, {"approach": 0.42, "inside": 0.13, "departed": 0.17, "far": 0.28})
        if placement in ("approach", "inside"):
            maneuver = _choice(
                rng,
                {
                    "straight": 0.18,
                    "left_turn": 0.28,
                    "right_turn": 0.24,
                    "slow_for_intersection": 0.3,
                },
            )
        elif placement == "departed":
            maneuver = _choice(
                rng, {"straight": 0.4, "left_turn": 0.22, "right_turn": 0.2, "stop_and_go": 0.18}
            )
        else:
            maneuver = _choice(rng, {"straight": 0.4, "lane_change": 0.35, "stop_and_go": 0.25})
        want = {"left_turn": TURN_LEFT, "right_turn": TURN_RIGHT}.get(maneuver)
        if want is None and rng.random() < 0.6:
            want = TURN_STRAIGHT
        seq, arm, lane_i, _turn = _junction_paths(net, rng, want)
        downstream = placement == "far" and rng.random() < 0.5
        if downstream:  # history and future on the outgoing arm, beyond the junction
            seq = seq[seq.index(next(i for i in seq if net.lanes[i].is_intersection)) + 1 :]
        path = _path_of(net, seq)
        span = path.junction_span()
        v_cruise = (
            float(rng.uniform(5.0, 16.0)) if rng.random() < 0.85 else float(rng.uniform(2.0, 5.0))
        )
        if maneuver in ("left_turn", "right_turn"):
            v_cruise = min(v_cruise, float(rng.uniform(8.0, 14.0)))
        if span is None:  # downstream: start near the junction exit
            s49 = float(rng.uniform(v_cruise * 4.9 + 5.0, v_cruise * 4.9 + 80.0))
        else:
            s_j = span[0]
            turning = maneuver in ("left_turn", "right_turn")
            if placement == "approach":
                t_arr = float(rng.uniform(0.3, 3.0 if turning else 5.5))
                s49 = s_j - v_cruise * t_arr - float(rng.uniform(0, 4))
            elif placement == "inside":
                s49 = s_j + float(rng.uniform(0.2, 0.9)) * (span[1] - span[0])
            elif placement == "departed":
                s49 = span[1] + v_cruise * float(rng.uniform(0.3, 2.0 if turning else 4.0)) + 2.0
            else:
                s49 = s_j - v_cruise * 6.0 - float(rng.uniform(10.0, 110.0))
            if maneuver == "slow_for_intersection":
                s_stop = s_j - float(rng.uniform(0.5, 5.0))
                full_stop = rng.random() < 0.6
                stops.append(
                    StopPoint(
                        s=s_stop,
                        pass_speed=0.0 if full_stop else float(rng.uniform(1.5, 4.0)),
                        wait_s=float(rng.choice([math.inf, float(rng.uniform(1.0, 6.0))])),
                        decel=float(rng.uniform(1.2, 2.5)),
                    )
                )
                s49 = min(s49, s_stop - float(rng.uniform(0.0, 40.0)))
            if maneuver == "lane_change" and placement == "far":
                alt = _swap_incoming_lane(net, arm, lane_i, rng)
                if alt is not None:
                    path_b = _path_of(net, alt)
        if maneuver == "lane_change" and span is None:  # downstream: on the outgoing arm
            first = net.lanes[seq[0]]
            out_road = net.roads[first.road]
            nbrs = [
                k for k in (first.lane_index - 1, first.lane_index + 1) if 0 <= k < out_road.n_fwd
            ]
            if nbrs:
                path_b = _path_of(net, list(out_road.fwd[nbrs[int(rng.integers(len(nbrs)))]]))
    else:
        placement = "no_junction"
        maneuver = _choice(rng, {"straight": 0.4, "lane_change": 0.35, "stop_and_go": 0.25})
        road = net.roads[0]
        forward = bool(rng.random() < 0.5)
        tables = road.fwd if forward else road.bwd
        other = road.bwd if forward else road.fwd
        if not tables or (maneuver == "lane_change" and len(tables) < 2 <= len(other)):
            forward, tables = not forward, other
        lane_i = int(rng.integers(len(tables)))
        path = _path_of(net, _lane_seq(tables[lane_i], forward))
        v_cruise = (
            float(rng.uniform(6.0, 24.0)) if rng.random() < 0.9 else float(rng.uniform(1.0, 6.0))
        )
        s49 = float(rng.uniform(v_cruise * 4.9 + 40.0, path.length - v_cruise * 6.0 - 60.0))
        if maneuver == "lane_change":
            nbrs = [k for k in (lane_i - 1, lane_i + 1) if 0 <= k < len(tables)]
            if nbrs:
                k = nbrs[int(rng.integers(len(nbrs)))]
                path_b = _path_of(net, _lane_seq(tables[k], forward))
    if maneuver == "stop_and_go":
        t_stop = float(rng.uniform(1.5, 8.0))
        stops.append(
            StopPoint(
                s=s49 + v_cruise * (t_stop - 4.9) * 0.8,
                wait_s=float(rng.uniform(0.5, 4.0)),
                decel=float(rng.uniform(1.5, 3.0)),
            )
        )
    if maneuver == "lane_change" and path_b is None:  # no neighbour lane: drive on
        maneuver = "straight" if rng.random() < 0.6 else "stop_and_go"
    if maneuver == "lane_change":
        v_cruise = max(v_cruise, float(rng.uniform(7.0, 16.0)))
    if maneuver == "stop_and_go" and not stops:
        t_stop = float(rng.uniform(1.5, 8.0))
        stops.append(
            StopPoint(
                s=s49 + v_cruise * (t_stop - 4.9) * 0.8,
                wait_s=float(rng.uniform(0.5, 4.0)),
                decel=float(rng.uniform(1.5, 3.0)),
            )
        )
    final_path = path_b if path_b is not None else path
    s0 = max(1.0, s49 - v_cruise * CURRENT_STEP * DT)
    v0 = min(v_cruise, float(np.interp(s0, final_path.s, curve_speed_limit(final_path, 2.5, 1.5))))
    if maneuver == "stop_and_go" and rng.random() < 0.3:
        v0 = 0.0  # starts from standstill (queue released)
    profile = simulate_longitudinal(
        final_path,
        s0,
        v0,
        v_cruise,
        stops,
        lateral_accel=float(rng.uniform(2.0, 3.0)),
        accel=float(rng.uniform(1.2, 2.5)),
        gain=float(rng.uniform(0.6, 1.0)),
    )
    if path_b is not None:
        span_b = final_path.junction_span()
        t_end = lc_start + lc_duration
        k_end = min(NUM_TOTAL_STEPS - 1, int(t_end / DT))
        if span_b is not None and profile.s[k_end] > span_b[0] - 5.0:
            maneuver, path_b = "straight", None
            profile = simulate_longitudinal(path, s0, v0, v_cruise, stops)
            final_path = path
    if path_b is not None:
        xy, tangent = lane_change_motion(path, path_b, profile, lc_start, lc_duration)
    else:
        xy, tangent = final_path.sample(profile.s)
    placement = _realized_placement(final_path, profile, placement)
    turn = _covered_turn(net, final_path, profile)
    if maneuver in ("left_turn", "right_turn") and turn != maneuver.split("_")[0]:
        maneuver = "straight"
    if maneuver == "slow_for_intersection" and profile.v.min() > 0.7 * profile.v.max():
        maneuver = "straight"  # the slow-down is not within the 110 steps
    if maneuver == "stop_and_go" and (profile.stopped_steps == 0 or profile.v.max() < 2.5):
        maneuver = "straight"  # stop and go: at standstill at some step, moving at another
    return FocalPlan(final_path, profile, xy, tangent, maneuver, placement, turn)


def _clip_to_crop(track: AgentTrack, keep_pts: NDArrayFloat64, radius: float) -> AgentTrack | None:
    """Keep the longest run of steps (>= 10) a track spends near the map crop.

    Agents on random paths may drive far out of the cropped map; AV2 tracks are observed around
    the AV. A track that leaves the area keeps its longest contiguous run of steps within
    ``radius`` of the crop centres; a scored track that loses steps becomes unscored; a track
    with fewer than 10 such steps is None (dropped unless the scene needs it to keep two).
    """
    pos = track.states.positions
    d2 = ((pos[:, None, :] - keep_pts[None, :, :]) ** 2).sum(axis=2).min(axis=1)
    inside = d2 <= radius**2
    if inside.all():
        return track
    best, start, run = (0, 0), None, 0
    for k, flag in enumerate([*inside.tolist(), False]):
        if flag and start is None:
            start = k
        if not flag and start is not None:
            if k - start > run:
                run, best = k - start, (start, k - 1)
            start = None
    if run < 10:
        return None
    steps = track.states.timesteps
    st = track.states.window(int(steps[best[0]]), int(steps[best[1]]))
    category = track.category
    if category == CATEGORY_SCORED and len(st.timesteps) < NUM_TOTAL_STEPS:
        category = CATEGORY_UNSCORED
    return AgentTrack(track.track_id, track.object_type, category, st)


def _realized_placement(path: LanePath, profile: LongitudinalProfile, planned: str) -> str:
    """Where the focal vehicle is relative to the junction on its path, from its motion.

    ``inside``: in a connector at t=49; ``approach``: before it at t=49 and reaching it by
    t=109; ``departed``: through it during the observed steps; ``far``: a junction map whose
    junction the path does not meet within the 110 steps; ``no_junction``: a plain road.
    """
    if planned == "no_junction":
        return planned
    span = path.junction_span()
    if span is None:
        return "far"
    s0, s49, s109 = (float(profile.s[k]) for k in (0, CURRENT_STEP, NUM_TOTAL_STEPS - 1))
    if span[0] <= s49 <= span[1]:
        return "inside"
    if s49 < span[0]:
        return "approach" if s109 >= span[0] else "far"
    return "departed" if s0 <= span[1] else "far"


def _covered_turn(net: RoadNetwork, path: LanePath, profile: LongitudinalProfile) -> str | None:
    """Turn of the connector the track drives at least half of within the 110 steps."""
    s_a, s_b = float(profile.s[0]), float(profile.s[-1])
    for k, lane_id in enumerate(path.lane_ids):
        if not path.in_intersection[k]:
            continue
        c0 = float(path.lane_start_s[k])
        c1 = float(path.lane_start_s[k + 1]) if k + 1 < len(path.lane_ids) else path.length
        overlap = min(s_b, c1) - max(s_a, c0)
        if overlap >= 0.5 * (c1 - c0):
            return net.lanes[lane_id].turn
    return None


def intersection_polygons(
    vector_map: VectorMap, lane_types: frozenset[str] = VEHICLE_LANE_TYPES
) -> Any:
    """Union (shapely geometry) of the ``is_intersection`` lane polygons of ``lane_types``.

    Returns:
        The union, or None when the map has no such lane.
    """
    polys = [
        shapely.Polygon(ln.polygon)
        for ln in vector_map.lanes.values()
        if ln.is_intersection and ln.lane_type in lane_types
    ]
    if not polys:
        return None
    return shapely.union_all(shapely.make_valid(polys))


def future_in_intersection(
    vector_map: VectorMap,
    future_xy: NDArrayFloat64,
    lane_types: frozenset[str] = VEHICLE_LANE_TYPES,
) -> NDArrayBool:
    """Per step: has the track reached an intersection lane polygon (SPEC section 3).

    The future is a polyline: step t counts when its position lies in (or on) the union of
    the intersection lane polygons of the actor's lane types (VEHICLE and BUS for a vehicle),
    or when the segment from step t-1 to t crosses it (a fast track jumping over a narrow
    polygon). ``any()`` of the result is the ground truth "the true future enters an
    intersection lane polygon", the same as the project's ``future_enters_intersection``.

    Args:
        vector_map: the map.
        future_xy: (T, 2) positions (t = 50..109 for the ground truth).
        lane_types: lane types whose intersection polygons count.

    Returns:
        (T,) bool.
    """
    xy = np.asarray(future_xy, dtype=np.float64)
    geom = intersection_polygons(vector_map, lane_types)
    if geom is None or len(xy) == 0:
        return np.zeros(len(xy), dtype=bool)
    hit = np.asarray(shapely.intersects_xy(geom, xy[:, 0], xy[:, 1]), dtype=bool)
    if len(xy) > 1:
        segments = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
        hit[1:] |= np.asarray(shapely.intersects(geom, segments), dtype=bool)
    return hit


def generate_scene(seed: int, index: int) -> SyntheticScene:
    """Generate scene ``index`` of the synthetic dataset ``seed``.

    Args:
        seed: dataset seed.
        index: scene index.

    Returns:
        The scene (deterministic in ``(seed, index)``).
    """
    rng = scene_rng(seed, index)
    scenario_id = scenario_uuid(seed, index)
    kind = _choice(rng, MAP_KIND_WEIGHTS)
    net = build_network(kind, rng)
    plan = plan_focal(net, rng)
    focal_states = states_from_motion(
        plan.xy,
        plan.tangent,
        rng,
        pos_sigma=float(rng.uniform(0.02, 0.06)),
        heading_sigma=float(rng.uniform(0.004, 0.015)),
    )
    k49 = int(np.searchsorted(plan.path.s, plan.profile.s[CURRENT_STEP], side="right")) - 1
    lane_k = int(np.searchsorted(plan.path.lane_start_s, plan.path.s[max(k49, 0)], "right")) - 1
    lane_at_current = plan.path.lane_ids[max(lane_k, 0)]
    av = av_track(net, plan.path, plan.profile, lane_at_current, rng)
    focal_id = int(rng.integers(10_000, 900_000))
    n_others = int(rng.integers(2, 7))
    others = other_agents(net, focal_states.positions[CURRENT_STEP], rng, focal_id + 13, n_others)
    focal = AgentTrack(str(focal_id), "vehicle", CATEGORY_FOCAL, focal_states)
    # crop the map around the focal and AV paths
    keep_pts = np.vstack([focal_states.positions[::5], av.states.positions[::10]])
    radius = float(rng.uniform(10.0, 18.0))
    cropped = crop_network(net, keep_pts, radius)
    clipped = [_clip_to_crop(t, keep_pts, radius + 15.0) for t in others]
    near = [t for t in clipped if t is not None]
    far = [o for o, c in zip(others, clipped, strict=True) if c is None]
    others = near + far[: max(0, 2 - len(near))]  # at least two other agents
    vmap = VectorMap(
        map_id=scenario_id,
        lanes=cropped.lanes,
        drivable_areas=cropped.drivable_areas,
        source=f"synth:{seed}:{index}",
        raw={"pedestrian_crossings": cropped.pedestrian_crossings},
    )
    future = focal_states.positions[NUM_OBSERVED_STEPS:]
    inside = future_in_intersection(vmap, future)
    area = intersection_polygons(vmap)
    p49 = focal_states.positions[CURRENT_STEP]
    current_inside = area is not None and bool(shapely.intersects_xy(area, p49[0], p49[1]))
    span = plan.path.junction_span()
    s49 = float(plan.profile.s[CURRENT_STEP])
    meta: dict[str, Any] = {
        "format": META_FORMAT,
        "generator_version": GENERATOR_VERSION,
        "seed": int(seed),
        "index": int(index),
        "scenario_id": scenario_id,
        "focal_track_id": focal.track_id,
        "map_kind": kind,
        "placement": plan.placement,
        "maneuver": plan.maneuver,
        "junction_turn": plan.turn,
        "enters_intersection": bool(inside.any()),
        "first_intersection_step": (
            int(NUM_OBSERVED_STEPS + np.flatnonzero(inside)[0]) if inside.any() else None
        ),
        "in_intersection_at_current": current_inside,
        "junction_in_map": any(ln.is_intersection for ln in vmap.lanes.values()),
        "path_distance_to_junction_m": (None if span is None else round(span[0] - s49, 2)),
        "speed_at_current_mps": round(float(plan.profile.v[CURRENT_STEP]), 3),
        "max_speed_mps": round(float(plan.profile.v.max()), 3),
        "stopped_steps": plan.profile.stopped_steps,
        "lanes_per_direction": max(r.n_fwd for r in net.roads),
        "num_lanes": len(vmap.lanes),
        "num_intersection_lanes": sum(ln.is_intersection for ln in vmap.lanes.values()),
        "num_dangling_successors": len(vmap.dangling_successors()),
        "num_tracks": 2 + len(others),
        "city_name": net.city_name,
        "crop_radius_m": round(radius, 2),
    }
    start_ns = START_TIMESTAMP_NS + int(rng.integers(0, 10**15)) // STEP_NS * STEP_NS
    return SyntheticScene(
        scenario_id=scenario_id,
        tracks=[focal, av, *others],
        vector_map=vmap,
        city_name=net.city_name,
        start_timestamp_ns=start_ns,
        meta=meta,
    )


def to_av2_scenario(scene: SyntheticScene) -> Any:
    """The scene as an av2 ``ArgoverseScenario``."""
    from av2.datasets.motion_forecasting.data_schema import (
        ArgoverseScenario,
        ObjectState,
        ObjectType,
        Track,
        TrackCategory,
    )

    tracks = []
    for tr in scene.tracks:
        st = tr.states
        steps = st.timesteps.astype(np.int64).tolist()
        pos = st.positions.tolist()
        hd = st.headings.tolist()
        vel = st.velocities.tolist()
        states = [
            ObjectState(
                observed=k < NUM_OBSERVED_STEPS,
                timestep=k,
                position=(p[0], p[1]),
                heading=h,
                velocity=(v[0], v[1]),
            )
            for k, p, h, v in zip(steps, pos, hd, vel, strict=True)
        ]
        tracks.append(
            Track(
                track_id=tr.track_id,
                object_states=states,
                object_type=ObjectType(tr.object_type),
                category=TrackCategory(tr.category),
            )
        )
    ts = scene.start_timestamp_ns + STEP_NS * np.arange(NUM_TOTAL_STEPS, dtype=np.int64)
    return ArgoverseScenario(
        scenario_id=scene.scenario_id,
        timestamps_ns=ts,
        tracks=tracks,
        focal_track_id=scene.focal.track_id,
        city_name=scene.city_name,
        map_id=None,
        slice_id=None,
    )


WRITERS: Final[tuple[str, ...]] = ("av2", "fast")


def scenario_frame(scene: SyntheticScene) -> Any:
    """The scene as the ``pandas.DataFrame`` that av2's serializer builds, built column-wise.

    Same columns, order, dtypes and index as ``serialize_argoverse_scenario_parquet`` (its
    ``_convert_tracks_to_tabular_format`` plus the scenario columns), so ``to_parquet`` writes
    the same bytes (tested), without av2's per-track ``DataFrame`` assembly.
    """
    import pandas as pd

    tracks = scene.tracks
    n = [len(t.states.timesteps) for t in tracks]
    steps = np.concatenate([t.states.timesteps for t in tracks]).astype(np.int64)
    pos = np.concatenate([t.states.positions for t in tracks])
    vel = np.concatenate([t.states.velocities for t in tracks])
    total = int(sum(n))
    ts = scene.start_timestamp_ns + STEP_NS * np.arange(NUM_TOTAL_STEPS, dtype=np.int64)
    cols: dict[str, Any] = {
        "observed": steps < NUM_OBSERVED_STEPS,
        "track_id": np.repeat(np.array([t.track_id for t in tracks], dtype=object), n),
        "object_type": np.repeat(np.array([t.object_type for t in tracks], dtype=object), n),
        "object_category": np.repeat(np.array([t.category for t in tracks], dtype=np.int64), n),
        "timestep": steps,
        "position_x": pos[:, 0],
        "position_y": pos[:, 1],
        "heading": np.concatenate([t.states.headings for t in tracks]),
        "velocity_x": vel[:, 0],
        "velocity_y": vel[:, 1],
    }
    df = pd.DataFrame(cols)
    for key in ("track_id", "object_type"):
        df[key] = df[key].astype("str")
    df["scenario_id"] = scene.scenario_id
    df["start_timestamp"] = ts[0]
    df["end_timestamp"] = ts[-1]
    df["num_timestamps"] = len(ts)
    df["focal_track_id"] = scene.focal.track_id
    df["city"] = scene.city_name
    assert len(df) == total
    return df


@dataclass(frozen=True)
class WrittenScene:
    """Paths of one written scenario and its sidecar facts."""

    scenario_dir: Path
    parquet_path: Path
    map_path: Path
    meta_path: Path
    meta: dict[str, Any]


def write_scene(scene: SyntheticScene, out_root: Path, writer: str = "av2") -> WrittenScene:
    """Write a scene in the AV2 dataset layout (``OUT/<id>/...``).

    The parquet file is written by av2's ``serialize_argoverse_scenario_parquet`` (``writer=
    "av2"``) or by :func:`scenario_frame` + ``to_parquet`` (``writer="fast"``: the same bytes,
    several times faster); the map by ``VectorMap.to_json_dict()`` (orjson, compact); the
    sidecar ``synth_meta_<id>.json``.

    Args:
        scene: the scene.
        out_root: dataset root.
        writer: ``av2`` or ``fast``.

    Returns:
        The written paths.

    Raises:
        ValueError: unknown writer.
    """
    if writer not in WRITERS:
        raise ValueError(f"unknown writer {writer!r}; expected one of {WRITERS}")
    sid = scene.scenario_id
    d = out_root / sid
    d.mkdir(parents=True, exist_ok=True)
    pq = d / f"scenario_{sid}.parquet"
    mp = d / f"log_map_archive_{sid}.json"
    meta_p = d / f"synth_meta_{sid}.json"
    if writer == "av2":
        from av2.datasets.motion_forecasting.scenario_serialization import (
            serialize_argoverse_scenario_parquet,
        )

        serialize_argoverse_scenario_parquet(pq, to_av2_scenario(scene))
    else:
        scenario_frame(scene).to_parquet(pq)
    mp.write_bytes(orjson.dumps(scene.vector_map.to_json_dict()))
    meta_p.write_bytes(orjson.dumps(scene.meta, option=orjson.OPT_INDENT_2 | orjson.OPT_SORT_KEYS))
    return WrittenScene(d, pq, mp, meta_p, scene.meta)


def _work(args: tuple[int, int, str, str]) -> dict[str, Any]:
    seed, index, out, writer = args
    return write_scene(generate_scene(seed, index), Path(out), writer).meta


def _indices(n: int, chunk: int) -> Iterator[range]:
    for start in range(0, n, chunk):
        yield range(start, min(n, start + chunk))


def generate_dataset(
    out_root: Path | str,
    num_scenes: int,
    seed: int,
    workers: int = 1,
    start_index: int = 0,
    writer: str = "av2",
) -> dict[str, Any]:
    """Write ``num_scenes`` synthetic scenarios under ``out_root``.

    Args:
        out_root: dataset root (created).
        num_scenes: number of scenes.
        seed: dataset seed.
        workers: processes (1: in this process).
        start_index: index of the first scene (to extend a dataset).
        writer: parquet writer, ``av2`` (av2's serializer) or ``fast`` (same bytes).

    Returns:
        Summary: counts per maneuver, map kind, placement and ground truth.
    """
    if num_scenes < 0:
        raise ValueError(f"--scenes must be >= 0, got {num_scenes}")
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    if writer not in WRITERS:
        raise ValueError(f"unknown writer {writer!r}; expected one of {WRITERS}")
    out = Path(out_root)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(seed, start_index + i, str(out), writer) for i in range(num_scenes)]
    metas: list[dict[str, Any]]
    if workers == 1 or num_scenes < 8:
        metas = [_work(j) for j in jobs]
    else:
        chunksize = max(1, min(64, num_scenes // (workers * 8)))
        with ProcessPoolExecutor(max_workers=workers) as pool:
            metas = list(pool.map(_work, jobs, chunksize=chunksize))
    return summarize(metas)


def summarize(metas: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts of a list of sidecar documents."""
    return {
        "scenes": len(metas),
        "enters_intersection": sum(bool(m["enters_intersection"]) for m in metas),
        "maneuver": dict(sorted(Counter(m["maneuver"] for m in metas).items())),
        "map_kind": dict(sorted(Counter(m["map_kind"] for m in metas).items())),
        "placement": dict(sorted(Counter(m["placement"] for m in metas).items())),
    }


def default_workers() -> int:
    """Worker processes to use by default (the CPUs this process may use)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - non-Linux
        return max(1, os.cpu_count() or 1)


def lane_polygons(vector_map: VectorMap) -> dict[int, NDArrayFloat64]:
    """Polygons of the map's lanes (``LaneSegment.polygon``)."""
    return {i: ln.polygon for i, ln in vector_map.lanes.items()}
