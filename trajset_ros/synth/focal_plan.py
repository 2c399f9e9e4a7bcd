"""The focal vehicle's maneuver in a synthetic scene: placement, lane path and motion.

Junction maps place the focal vehicle approaching the junction, inside it, departed from it or
far from it; plain roads place it anywhere. The maneuver (:data:`MANEUVERS`) is drawn to fit
the placement and simulated for the 110 steps; the labels are then re-derived from the motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.constants import CURRENT_STEP, NUM_TOTAL_STEPS
from trajset_ros.synth.motion import (
    DT,
    LanePath,
    LongitudinalProfile,
    StopPoint,
    curve_speed_limit,
    lane_change_motion,
    make_path,
    simulate_longitudinal,
)
from trajset_ros.synth.network import TURN_LEFT, TURN_RIGHT, TURN_STRAIGHT, RoadNetwork
from trajset_ros.synth.queueing import standing_start

STANDING_SHARE: Final[float] = 0.6
"""Share of focal vehicles at rest at (or shortly before) t=49 (fit on the tuning windows)."""


STANDING_AT_JUNCTION: Final[float] = 0.65
"""On junction maps, share of standing vehicles queued before the junction's stop line."""


PLACEMENT_WEIGHTS: Final[dict[str, float]] = {
    "approach": 0.42,
    "inside": 0.13,
    "departed": 0.17,
    "far": 0.28,
}
"""Planned placement of a moving focal vehicle on a junction map."""


MANEUVER_WEIGHTS: Final[dict[str, dict[str, float]]] = {
    "approach": {
        "straight": 0.4,
        "left_turn": 0.08,
        "right_turn": 0.12,
        "slow_for_intersection": 0.4,
    },
    "departed": {"straight": 0.66, "left_turn": 0.05, "right_turn": 0.09, "stop_and_go": 0.2},
    "far": {"straight": 0.6, "lane_change": 0.08, "stop_and_go": 0.32},
}
"""Maneuver weights of a moving focal vehicle: approaching or inside a junction, departed from
it, far from it or on a plain road (fit on the tuning windows: few turns, many slow-downs)."""


STRAIGHT_CONNECTOR_SHARE: Final[float] = 0.9
"""Share of non-turning maneuvers that take the straight connector (else any connector)."""


CRUISE_BANDS_JUNCTION: Final[dict[tuple[float, float], float]] = {
    (2.0, 5.0): 0.06,
    (5.0, 9.0): 0.24,
    (9.0, 11.5): 0.63,
    (11.5, 14.0): 0.03,
    (14.0, 17.0): 0.04,
}
"""Cruise speed bands (m/s) and their weights for moving vehicles on junction maps."""


CRUISE_BANDS_ROAD: Final[dict[tuple[float, float], float]] = {
    (2.0, 6.0): 0.06,
    (6.0, 9.0): 0.24,
    (9.0, 12.0): 0.5,
    (12.0, 15.0): 0.06,
    (15.0, 22.0): 0.14,
}
"""Cruise speed bands (m/s) and their weights for moving vehicles on plain roads."""

MANEUVERS: Final[tuple[str, ...]] = (
    "straight",
    "left_turn",
    "right_turn",
    "lane_change",
    "stop_and_go",
    "slow_for_intersection",
    "stationary",
)


PLACEMENTS: Final[tuple[str, ...]] = ("approach", "inside", "departed", "far", "no_junction")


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


def weighted_choice(rng: np.random.Generator, weights: dict[str, float]) -> str:
    """One key of ``weights``, drawn with probability proportional to its weight."""
    keys = list(weights)
    p = np.asarray([weights[k] for k in keys], dtype=np.float64)
    return keys[int(rng.choice(len(keys), p=p / p.sum()))]


def _cruise_speed(rng: np.random.Generator, bands: dict[tuple[float, float], float]) -> float:
    keys = list(bands)
    p = np.fromiter(bands.values(), dtype=np.float64)
    lo, hi = keys[int(rng.choice(len(keys), p=p / p.sum()))]
    return float(rng.uniform(lo, hi))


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


def _traffic_stop(rng: np.random.Generator, s49: float, v_cruise: float) -> StopPoint:
    """The stop of a stop-and-go maneuver: somewhere in the 110 steps, a short wait."""
    t_stop = float(rng.uniform(1.5, 8.0))
    return StopPoint(
        s=s49 + v_cruise * (t_stop - 4.9) * 0.8,
        wait_s=float(rng.uniform(0.5, 4.0)),
        decel=float(rng.uniform(1.5, 3.0)),
    )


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
    if rng.random() < STANDING_SHARE:
        return _plan_standing(net, rng)
    lc_duration = float(rng.uniform(3.0, 6.0))
    lc_start = float(rng.uniform(0.5, 7.5))
    path_b: LanePath | None = None
    stops: list[StopPoint] = []
    if net.has_junction:
        placement = weighted_choice(rng, PLACEMENT_WEIGHTS)
        if placement in ("approach", "inside"):
            maneuver = weighted_choice(rng, MANEUVER_WEIGHTS["approach"])
        elif placement == "departed":
            maneuver = weighted_choice(rng, MANEUVER_WEIGHTS["departed"])
        else:
            maneuver = weighted_choice(rng, MANEUVER_WEIGHTS["far"])
        want = {"left_turn": TURN_LEFT, "right_turn": TURN_RIGHT}.get(maneuver)
        if want is None and rng.random() < STRAIGHT_CONNECTOR_SHARE:
            want = TURN_STRAIGHT
        seq, arm, lane_i, _turn = _junction_paths(net, rng, want)
        downstream = placement == "far" and rng.random() < 0.5
        if downstream:  # history and future on the outgoing arm, beyond the junction
            seq = seq[seq.index(next(i for i in seq if net.lanes[i].is_intersection)) + 1 :]
        path = _path_of(net, seq)
        span = path.junction_span()
        v_cruise = _cruise_speed(rng, CRUISE_BANDS_JUNCTION)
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
        maneuver = weighted_choice(rng, MANEUVER_WEIGHTS["far"])
        road = net.roads[0]
        forward = bool(rng.random() < 0.5)
        tables = road.fwd if forward else road.bwd
        other = road.bwd if forward else road.fwd
        if not tables or (maneuver == "lane_change" and len(tables) < 2 <= len(other)):
            forward, tables = not forward, other
        lane_i = int(rng.integers(len(tables)))
        path = _path_of(net, _lane_seq(tables[lane_i], forward))
        v_cruise = _cruise_speed(rng, CRUISE_BANDS_ROAD)
        s49 = float(rng.uniform(v_cruise * 4.9 + 40.0, path.length - v_cruise * 6.0 - 60.0))
        if maneuver == "lane_change":
            nbrs = [k for k in (lane_i - 1, lane_i + 1) if 0 <= k < len(tables)]
            if nbrs:
                k = nbrs[int(rng.integers(len(nbrs)))]
                path_b = _path_of(net, _lane_seq(tables[k], forward))
    if maneuver == "stop_and_go":
        stops.append(_traffic_stop(rng, s49, v_cruise))
    if maneuver == "lane_change" and path_b is None:  # no neighbour lane: drive on
        maneuver = "straight" if rng.random() < 0.6 else "stop_and_go"
    if maneuver == "lane_change":
        v_cruise = max(v_cruise, float(rng.uniform(7.0, 16.0)))
    if maneuver == "stop_and_go" and not stops:
        stops.append(_traffic_stop(rng, s49, v_cruise))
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


def _road_lane_path(net: RoadNetwork, rng: np.random.Generator) -> LanePath:
    """One lane of one direction of a plain road, in driving order."""
    road = net.roads[0]
    forward = bool(rng.random() < 0.5)
    tables = road.fwd if forward else road.bwd
    if not tables:
        forward, tables = not forward, road.bwd if forward else road.fwd
    return _path_of(net, _lane_seq(tables[int(rng.integers(len(tables)))], forward))


def _plan_standing(net: RoadNetwork, rng: np.random.Generator) -> FocalPlan:
    """A focal vehicle at rest at (or shortly before) t=49: queued, waiting or parked in lane.

    On junction maps it is queued before the stop line (:data:`STANDING_AT_JUNCTION`) or
    stands anywhere on a path through the junction (waiting in traffic, or inside the junction
    waiting to turn); on plain roads anywhere in its lane. See
    :func:`trajset_ros.synth.queueing.standing_start`.
    """
    stop_line: float | None = None
    if net.has_junction:
        want = TURN_STRAIGHT if rng.random() < STRAIGHT_CONNECTOR_SHARE else None
        seq, _arm, _lane, _turn = _junction_paths(net, rng, want)
        path = _path_of(net, seq)
        span = path.junction_span()
        if span is not None and rng.random() < STANDING_AT_JUNCTION:
            stop_line = span[0] - float(rng.uniform(0.5, 5.0))
    else:
        path = _road_lane_path(net, rng)
    start = standing_start(path, rng, stop_line)
    profile = simulate_longitudinal(
        path,
        start.s0,
        start.v0,
        start.v_cruise,
        [start.stop],
        lateral_accel=float(rng.uniform(2.0, 3.0)),
        accel=float(rng.uniform(1.2, 2.5)),
        gain=float(rng.uniform(0.6, 1.0)),
    )
    xy, tangent = path.sample(profile.s)
    planned = "far" if net.has_junction else "no_junction"
    placement = _realized_placement(path, profile, planned)
    turn = _covered_turn(net, path, profile)
    if profile.v.max() < 0.5:
        maneuver = "stationary"
    elif profile.stopped_steps > 0 and profile.v.max() >= 2.5:
        maneuver = "stop_and_go"
    else:
        maneuver = "straight"
    if turn in (TURN_LEFT, TURN_RIGHT) and maneuver == "straight":
        maneuver = f"{turn}_turn"
    return FocalPlan(path, profile, xy, tangent, maneuver, placement, turn)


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
