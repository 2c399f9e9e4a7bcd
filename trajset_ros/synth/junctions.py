"""Building a synthetic network: plain roads, and four-way or T junctions with connectors.

Inside a junction, short connector lanes (``is_intersection=True``) join each incoming lane to
the outgoing lanes of the other arms, as AV2 does: straight connectors lane to lane, left turns
from the leftmost lane, right turns from the rightmost lane, and BIKE connectors straight and
right. Far ends of roads name successor / predecessor ids that are not in the map (the rest
of the city), as in real AV2 map crops.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.errors import ArgumentError
from trajset_ros.synth.network import (
    MAP_KINDS,
    TURN_LEFT,
    TURN_RIGHT,
    TURN_STRAIGHT,
    LaneDraft,
    Road,
    RoadNetwork,
)
from trajset_ros.synth.roads import LaneIds, build_road, road_axis

CONNECTOR_STEP_M: Final[float] = 3.0


CURVED_ARM_SHARE: Final[float] = 0.6
"""Share of junction arms that bend (radius 120-400 m) 10-80 m from the junction."""


def _bezier(
    p0: NDArrayFloat64, h0: float, p1: NDArrayFloat64, h1: float
) -> tuple[NDArrayFloat64, NDArrayFloat64]:
    """Cubic Bezier from pose (p0, h0) to pose (p1, h1), sampled about every 2 m.

    Returns:
        (M, 2) points and (M, 2) unit tangents.
    """
    d0 = np.array([math.cos(h0), math.sin(h0)])
    d1 = np.array([math.cos(h1), math.sin(h1)])
    chord = float(np.linalg.norm(p1 - p0))
    delta = abs(float((h1 - h0 + math.pi) % (2 * math.pi) - math.pi))
    if delta < 1e-3:
        handle = chord / 3.0
    else:  # circular-arc handle length for the turn angle
        radius = chord / (2.0 * math.sin(delta / 2.0))
        handle = 4.0 / 3.0 * math.tan(delta / 4.0) * radius
    c1, c2 = p0 + handle * d0, p1 - handle * d1
    n = max(3, math.ceil(chord * (1.0 + 0.2 * delta) / CONNECTOR_STEP_M) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    u = 1.0 - t
    pts = u**3 * p0 + 3 * u**2 * t * c1 + 3 * u * t**2 * c2 + t**3 * p1
    der = 3 * u**2 * (c1 - p0) + 6 * u * t * (c2 - c1) + 3 * t**2 * (p1 - c2)
    tan = der / np.linalg.norm(der, axis=1, keepdims=True)
    return pts, tan


def _connector(
    lanes: dict[int, LaneDraft],
    ids: LaneIds,
    src: int,
    dst: int,
    width: float,
    turn: str,
    lane_type: str,
) -> int:
    """Add a junction connector from the end of lane ``src`` to the start of lane ``dst``."""
    a, b = lanes[src], lanes[dst]
    p0, p1 = a.centerline[-1], b.centerline[0]
    h0 = math.atan2(*(a.centerline[-1] - a.centerline[-2])[::-1])
    h1 = math.atan2(*(b.centerline[1] - b.centerline[0])[::-1])
    pts, tan = _bezier(p0, h0, p1, h1)
    right_n = np.stack([tan[:, 1], -tan[:, 0]], axis=1)
    keep = np.ones(len(pts), dtype=bool)
    if turn == TURN_STRAIGHT:  # straight connectors: sparse boundaries, as on straight roads
        keep[1:-1] = False
        keep[len(pts) // 2] = True
    cid = ids.take()
    lanes[cid] = LaneDraft(
        id=cid,
        lane_type=lane_type,
        is_intersection=True,
        centerline=pts,
        left=(pts - 0.5 * width * right_n)[keep],
        right=(pts + 0.5 * width * right_n)[keep],
        turn=turn,
        successors=[dst],
        predecessors=[src],
    )
    a.successors.append(cid)
    b.predecessors.append(cid)
    return cid


def _turn_of(heading_in: float, heading_out: float) -> str:
    delta = (heading_out - heading_in + math.pi) % (2 * math.pi) - math.pi
    if abs(delta) < math.radians(35):
        return TURN_STRAIGHT
    if abs(delta) > math.radians(150):
        return "u"
    return TURN_LEFT if delta > 0 else TURN_RIGHT


CITY_NAMES: Final[tuple[str, ...]] = (
    "austin",
    "boston",
    "dearborn",
    "miami",
    "palo-alto",
    "pittsburgh",
)


def build_network(kind: str, rng: np.random.Generator, arm_length_m: float = 320.0) -> RoadNetwork:
    """Build a synthetic local road network.

    Args:
        kind: one of :data:`MAP_KINDS`.
        rng: random generator (the network is a deterministic function of its state).
        arm_length_m: length of each junction arm / half the length of a plain road.

    Returns:
        The network, in city coordinates (a random placement within a few km of the origin).
    """
    if kind not in MAP_KINDS:
        raise ArgumentError("kind", f"unknown map kind {kind!r}; expected one of {MAP_KINDS}")
    lanes: dict[int, LaneDraft] = {}
    ids = LaneIds(rng)
    origin = rng.uniform(-2500.0, 2500.0, size=2).round(1)
    phi = float(rng.uniform(-math.pi, math.pi))
    city = CITY_NAMES[int(rng.integers(len(CITY_NAMES)))]
    lane_width = float(rng.uniform(3.2, 3.8))
    roads: list[Road] = []
    if kind in ("straight_road", "curved_road"):
        n = int(rng.choice([1, 2, 3], p=[0.35, 0.45, 0.2]))
        n_bwd = n if rng.random() < 0.85 else max(1, n - 1)
        bike = float(rng.uniform(1.5, 2.0)) if rng.random() < 0.5 else 0.0
        median = float(rng.choice([0.0, 0.0, 2.0]))
        length = 2.0 * arm_length_m
        sections: list[tuple[float, float]] = []
        if kind == "curved_road":
            s = float(rng.uniform(0.0, 120.0))
            while s < length:
                k = float(rng.uniform(1.0 / 350.0, 1.0 / 70.0)) * float(rng.choice([-1.0, 1.0]))
                sections.append((s, k))
                s += float(rng.uniform(40.0, 140.0))
                sections.append((s, 0.0))
                s += float(rng.uniform(20.0, 120.0))
        start = origin - 0.5 * length * np.array([math.cos(phi), math.sin(phi)])
        ax = road_axis(start, phi, length, sections)
        roads.append(build_road(lanes, ids, 0, ax, n, n_bwd, lane_width, bike, median, rng))
        for seq in _road_end_ids(roads[0]):
            _dangle(lanes, ids, seq)
        return RoadNetwork(kind, lanes, roads, None, None, [], city)

    # junction: arm angles (T: a through road and a stem)
    if kind == "four_way":
        base = np.array([0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi])
    else:
        base = np.array([0.0, 0.5 * math.pi, math.pi])
    angles = phi + base + rng.normal(0.0, math.radians(5.0), size=len(base))
    through_lanes = int(rng.choice([1, 2, 2, 3], p=[0.3, 0.35, 0.15, 0.2]))
    specs = []
    for k in range(len(base)):
        n = through_lanes if k % 2 == 0 else int(rng.choice([1, 2, 3], p=[0.45, 0.4, 0.15]))
        n_in = n
        n_out = n if rng.random() < 0.8 else max(1, n - 1)
        bike = float(rng.uniform(1.5, 2.0)) if rng.random() < 0.45 else 0.0
        median = float(rng.choice([0.0, 0.0, 0.0, 2.0]))
        specs.append((n_out, n_in, bike, median))
    half = max(0.5 * m + max(a, b) * lane_width + bk for a, b, bk, m in specs)
    min_sep = float(np.min(np.diff(np.concatenate([angles, [angles[0] + 2 * math.pi]]))))
    r_j = half / math.tan(0.5 * min(min_sep, 0.5 * math.pi + 0.2)) + float(rng.uniform(3.0, 6.5))
    for k, (n_out, n_in, bike, median) in enumerate(specs):
        start = origin + r_j * np.array([math.cos(angles[k]), math.sin(angles[k])])
        sections = []
        if rng.random() < CURVED_ARM_SHARE:  # a curved arm: straight near the junction, a bend
            s0 = float(rng.uniform(10.0, 80.0))
            k_val = float(rng.uniform(1.0 / 400.0, 1.0 / 120.0)) * float(rng.choice([-1.0, 1.0]))
            sections = [(s0, k_val), (s0 + float(rng.uniform(40.0, 120.0)), 0.0)]
        ax = road_axis(start, float(angles[k]), arm_length_m, sections)
        roads.append(
            build_road(
                lanes, ids, k, ax, n_out, n_in, lane_width, bike, median, rng, first_piece_max=40.0
            )
        )
    # connectors
    for a_idx, arm_a in enumerate(roads):
        h_in = float(arm_a.headings[0]) + math.pi
        for b_idx, arm_b in enumerate(roads):
            if a_idx == b_idx:
                continue
            turn = _turn_of(h_in, float(arm_b.headings[0]))
            if turn == "u":
                continue
            n_in, n_out = arm_a.n_bwd, arm_b.n_fwd
            if n_in == 0 or n_out == 0:
                continue
            has_straight = any(
                _turn_of(h_in, float(r.headings[0])) == TURN_STRAIGHT
                for j, r in enumerate(roads)
                if j != a_idx
            )
            pairs: list[tuple[int, int]] = []
            if turn == TURN_STRAIGHT:
                pairs = [(i, min(i, n_out - 1)) for i in range(n_in)]
            elif turn == TURN_LEFT:
                srcs = [0] if has_straight else list(range((n_in + 1) // 2))
                pairs = [(i, min(i, n_out - 1)) for i in srcs]
            else:
                srcs = [n_in - 1] if has_straight else list(range((n_in + 1) // 2, n_in))
                if not srcs:
                    srcs = [n_in - 1]
                pairs = [(i, n_out - 1 - min(n_in - 1 - i, n_out - 1)) for i in srcs]
            for i, j in pairs:
                _connector(
                    lanes, ids, arm_a.bwd[i][0], arm_b.fwd[j][0], lane_width, turn, "VEHICLE"
                )
            if turn in (TURN_STRAIGHT, TURN_RIGHT) and arm_a.bwd_bike and arm_b.fwd_bike:
                _connector(
                    lanes, ids, arm_a.bwd_bike[0], arm_b.fwd_bike[0], arm_a.bike_width, turn, "BIKE"
                )
    for road in roads:
        for seq in _arm_end_ids(road):
            _dangle(lanes, ids, seq)
    # junction area: the outer edge points where the arms start, in angular order
    corners = []
    for road in roads:
        nrm = road.normals()[0]
        corners.append(road.axis[0] + road.half_right * nrm)
        corners.append(road.axis[0] - road.half_left * nrm)
    corner_arr = np.asarray(corners)
    ang = np.arctan2(corner_arr[:, 1] - origin[1], corner_arr[:, 0] - origin[0])
    junction_poly = corner_arr[np.argsort(ang)]
    crossings = []
    for k, road in enumerate(roads):
        if rng.random() < 0.6:
            i_c = 1
            nrm = road.normals()
            w = 3.0
            a0 = road.axis[i_c] - road.half_left * nrm[i_c]
            a1 = road.axis[i_c] + road.half_right * nrm[i_c]
            step = w * np.array([math.cos(road.headings[i_c]), math.sin(road.headings[i_c])])
            crossings.append((np.stack([a0, a1]), np.stack([a0 + step, a1 + step]), k))
    return RoadNetwork(kind, lanes, roads, origin, junction_poly, crossings, city)


def _road_end_ids(road: Road) -> list[tuple[int, bool]]:
    """(lane id, is-end) of lanes at both ends of a plain road: successor/predecessor dangle."""
    out: list[tuple[int, bool]] = []
    for table in (*road.fwd, road.fwd_bike):
        if table:
            out += [(table[-1], True), (table[0], False)]
    for table in (*road.bwd, road.bwd_bike):
        if table:
            out += [(table[0], True), (table[-1], False)]
    return out


def _arm_end_ids(road: Road) -> list[tuple[int, bool]]:
    """(lane id, is-end) of lanes at the far end of a junction arm."""
    out: list[tuple[int, bool]] = []
    for table in (*road.fwd, road.fwd_bike):
        if table:
            out.append((table[-1], True))
    for table in (*road.bwd, road.bwd_bike):
        if table:
            out.append((table[-1], False))
    return out


def _dangle(lanes: dict[int, LaneDraft], ids: LaneIds, item: tuple[int, bool]) -> None:
    """Link a lane at the map edge to a lane id outside the map (the rest of the city)."""
    lane_id, is_end = item
    outside = ids.take() + 50_000
    if is_end:
        lanes[lane_id].successors.append(outside)
    else:
        lanes[lane_id].predecessors.append(outside)
