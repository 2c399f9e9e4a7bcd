"""Synthetic AV2-style local road networks: roads, junctions, lane segments, drivable areas.

A network is built in the city frame from *roads*: a sampled axis polyline (straight or with
curved sections) with ``n_fwd`` lanes driving along the axis (right of it) and ``n_bwd`` lanes
driving against it (left of it), an optional BIKE lane on the outer side of each direction and
an optional median. At a junction (four-way or T) every road is an *arm* whose axis starts at
the junction edge and runs outward: its forward lanes leave the junction, its backward lanes
enter it. Inside the junction, short connector lanes (``is_intersection=True``) join each
incoming lane to the outgoing lanes of the other arms, as AV2 does: straight connectors lane to
lane, left turns from the leftmost lane, right turns from the rightmost lane, and BIKE
connectors straight and right.

Lanes along a road are split into segments of 12-60 m at cuts shared by all lanes of the road,
so neighbours line up. Far ends of roads name successor / predecessor ids that are not in the
map (the rest of the city), and :func:`crop_network` later drops every segment far from the
ego path, which leaves more dangling successors, as in real AV2 map crops.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Final

import numpy as np
import shapely

from trajset_ros.av2.vector_map import LaneSegment
from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat64, NDArrayInt

AXIS_STEP_M: Final[float] = 4.0
"""Spacing of road axis samples; road-lane centerlines keep every sample."""
MIN_SEGMENT_M: Final[float] = 20.0
MAX_SEGMENT_M: Final[float] = 60.0
CONNECTOR_STEP_M: Final[float] = 3.0
COORD_DECIMALS: Final[int] = 2  # AV2 map files carry centimetres

MAP_KINDS: Final[tuple[str, ...]] = ("four_way", "t_junction", "straight_road", "curved_road")
TURN_STRAIGHT: Final[str] = "straight"
TURN_LEFT: Final[str] = "left"
TURN_RIGHT: Final[str] = "right"


@dataclass
class LaneDraft:
    """A mutable lane segment while the network is assembled (frozen by :func:`freeze_lanes`).

    Attributes:
        id: lane segment id.
        lane_type: ``VEHICLE`` or ``BIKE``.
        is_intersection: whether it is a junction connector.
        centerline: (N, 2) centerline in driving direction.
        left: (L, 2) left boundary.
        right: (R, 2) right boundary.
        road: index of the road it lies on, or -1 for a connector.
        piece: index of the road piece (along the axis), or -1.
        lane_index: 0 for the lane next to the road axis, counted outward; -1 for a BIKE lane.
        forward: whether it drives along the road axis.
        turn: connector turn (``straight``, ``left``, ``right``), or ``""`` on a road.
        successors: ids of the lanes that follow.
        predecessors: ids of the lanes that precede.
        left_neighbor: left neighbour id.
        right_neighbor: right neighbour id.
        left_mark: AV2 mark type of the left boundary.
        right_mark: AV2 mark type of the right boundary.
    """

    id: int
    lane_type: str
    is_intersection: bool
    centerline: NDArrayFloat64
    left: NDArrayFloat64
    right: NDArrayFloat64
    road: int = -1
    piece: int = -1
    lane_index: int = -1
    forward: bool = True
    turn: str = ""
    successors: list[int] = field(default_factory=list)
    predecessors: list[int] = field(default_factory=list)
    left_neighbor: int | None = None
    right_neighbor: int | None = None
    left_mark: str = "NONE"
    right_mark: str = "NONE"


@dataclass(frozen=True)
class Road:
    """A road (or junction arm) and the ids of its lane segments.

    Attributes:
        axis: (N, 2) axis samples, ``AXIS_STEP_M`` apart; for an arm it starts at the junction.
        headings: (N,) axis heading at each sample.
        curvature: (N,) signed axis curvature (1/m, left positive).
        cuts: (K + 1,) axis sample indices where segments end; piece p spans cuts[p]..cuts[p+1].
        lane_width: width of a vehicle lane.
        bike_width: width of the BIKE lanes (0 when the road has none).
        median: width between the two directions.
        fwd: lane ids of the forward lanes, ``fwd[i][p]`` for lane i (0 = inner) and piece p.
        bwd: lane ids of the backward lanes, ``bwd[i][p]``.
        fwd_bike: BIKE lane ids along the axis per piece (empty without bike lanes).
        bwd_bike: BIKE lane ids against the axis per piece.
        half_right: distance from the axis to the outer edge on the forward side.
        half_left: distance from the axis to the outer edge on the backward side.
    """

    axis: NDArrayFloat64
    headings: NDArrayFloat64
    curvature: NDArrayFloat64
    cuts: NDArrayInt
    lane_width: float
    bike_width: float
    median: float
    fwd: tuple[tuple[int, ...], ...]
    bwd: tuple[tuple[int, ...], ...]
    fwd_bike: tuple[int, ...]
    bwd_bike: tuple[int, ...]
    half_right: float
    half_left: float

    @property
    def n_fwd(self) -> int:
        """Number of forward vehicle lanes."""
        return len(self.fwd)

    @property
    def n_bwd(self) -> int:
        """Number of backward vehicle lanes."""
        return len(self.bwd)

    def normals(self) -> NDArrayFloat64:
        """(N, 2) unit normals pointing to the right of the axis."""
        return np.stack([np.sin(self.headings), -np.cos(self.headings)], axis=1)

    def offset(self, d: float, i0: int = 0, i1: int | None = None) -> NDArrayFloat64:
        """(M, 2) axis samples ``i0..i1`` shifted ``d`` metres to the right of the axis."""
        stop = len(self.axis) if i1 is None else i1 + 1
        nrm = self.normals()[i0:stop]
        return self.axis[i0:stop] + d * nrm


@dataclass
class RoadNetwork:
    """A synthetic local map before cropping.

    Attributes:
        kind: one of :data:`MAP_KINDS`.
        lanes: lane drafts by id.
        roads: the roads (junction arms start at the junction).
        junction_center: (2,) junction centre, or None for a road without junction.
        junction_polygon: (P, 2) drivable junction area, or None.
        crossings: pedestrian crossings as (edge1 (2, 2), edge2 (2, 2), road index).
        city_name: AV2 city name used for the scenario.
    """

    kind: str
    lanes: dict[int, LaneDraft]
    roads: list[Road]
    junction_center: NDArrayFloat64 | None
    junction_polygon: NDArrayFloat64 | None
    crossings: list[tuple[NDArrayFloat64, NDArrayFloat64, int]]
    city_name: str = "austin"
    _points: tuple[NDArrayFloat64, NDArrayInt, NDArrayInt] | None = field(default=None, repr=False)

    def centerline_points(self) -> tuple[NDArrayFloat64, NDArrayInt, NDArrayInt]:
        """All centerline points of the network, computed once.

        Returns:
            (P, 2) points, (P,) id of the lane of each point, (L,) index of each lane's first
            point (lanes in ``self.lanes`` order).
        """
        if self._points is None:
            cls = [ln.centerline for ln in self.lanes.values()]
            counts = np.array([len(c) for c in cls], dtype=np.int64)
            owner = np.repeat(np.fromiter(self.lanes, dtype=np.int64, count=len(cls)), counts)
            starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
            self._points = (np.concatenate(cls), owner, starts)
        return self._points

    def lanes_near(self, point: NDArrayFloat64, radius: float, lane_type: str) -> list[int]:
        """Ids (ascending) of ``lane_type`` lanes with a centerline point within ``radius``."""
        pts, owner, _ = self.centerline_points()
        near = ((pts - point) ** 2).sum(axis=1) <= radius**2
        return [int(i) for i in np.unique(owner[near]) if self.lanes[int(i)].lane_type == lane_type]

    @property
    def has_junction(self) -> bool:
        """Whether the map has a junction."""
        return self.junction_center is not None

    def vehicle_successors(self, lane_id: int) -> list[int]:
        """Successor ids of a lane that are in the network and are vehicle lanes."""
        return [
            s
            for s in self.lanes[lane_id].successors
            if s in self.lanes and self.lanes[s].lane_type == "VEHICLE"
        ]


class _Ids:
    """Sequential AV2-like lane ids (nine digits) from a random base."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.next = int(rng.integers(100_000_000, 400_000_000))

    def take(self) -> int:
        self.next += 1
        return self.next


def _axis(
    start: NDArrayFloat64,
    heading0: float,
    length: float,
    curvature_sections: list[tuple[float, float]],
) -> tuple[NDArrayFloat64, NDArrayFloat64, NDArrayFloat64]:
    """Sample a road axis.

    Args:
        start: (2,) first axis point.
        heading0: heading at the start.
        length: total length in metres.
        curvature_sections: (start arclength, curvature) pairs; curvature holds until the next.

    Returns:
        (N, 2) points, (N,) headings, (N,) curvature per sample.
    """
    n = math.ceil(length / AXIS_STEP_M) + 1
    s = np.arange(n, dtype=np.float64) * AXIS_STEP_M
    kappa = np.zeros(n, dtype=np.float64)
    for s_start, k in curvature_sections:
        kappa[s >= s_start] = k
    # heading integrates curvature between samples (midpoint rule keeps the offsets parallel)
    dpsi = np.concatenate([[0.0], 0.5 * (kappa[1:] + kappa[:-1]) * AXIS_STEP_M])
    psi = heading0 + np.cumsum(dpsi)
    mid = psi[:-1] + 0.5 * np.diff(psi)
    steps = AXIS_STEP_M * np.stack([np.cos(mid), np.sin(mid)], axis=1)
    pts = np.vstack([start[None, :], start[None, :] + np.cumsum(steps, axis=0)])
    return pts, psi, kappa


def _cuts(n_samples: int, rng: np.random.Generator, first_max: float | None = None) -> NDArrayInt:
    """Segment cut indices along an axis of ``n_samples`` samples (pieces of 12-60 m)."""
    lo = int(MIN_SEGMENT_M / AXIS_STEP_M)
    hi = int(MAX_SEGMENT_M / AXIS_STEP_M)
    cuts = [0]
    while cuts[-1] < n_samples - 1:
        top = hi
        if first_max is not None and len(cuts) == 1:
            top = max(lo + 1, int(first_max / AXIS_STEP_M))
        cuts.append(cuts[-1] + int(rng.integers(lo, top + 1)))
    cuts[-1] = n_samples - 1
    if len(cuts) > 2 and cuts[-1] - cuts[-2] < lo:  # split the last two pieces evenly
        cuts[-2] = (cuts[-3] + cuts[-1]) // 2
    return np.asarray(cuts, dtype=np.int64)


def _thin_boundary(curvature: NDArrayFloat64) -> NDArrayBool:
    """Which samples of a boundary to keep (AV2 boundaries are sparse on straight runs).

    Kept: the ends, curve samples (every other one on gentle curves), curve starts and ends,
    and a vertex every 60 m on straight runs.
    """
    n = len(curvature)
    idx = np.arange(n)
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    curved = curvature != 0.0
    sharp = np.abs(curvature) > 1.0 / 50.0
    keep |= sharp | (curved & (idx % 2 == 0))
    change = np.flatnonzero(np.diff(curved.astype(np.int8)) != 0)
    keep[change] = True
    keep[np.minimum(change + 1, n - 1)] = True
    keep |= ~curved & (idx % int(60.0 / AXIS_STEP_M) == 0)
    return keep


def _build_road(
    lanes: dict[int, LaneDraft],
    ids: _Ids,
    road_index: int,
    axis: tuple[NDArrayFloat64, NDArrayFloat64, NDArrayFloat64],
    n_fwd: int,
    n_bwd: int,
    lane_width: float,
    bike_width: float,
    median: float,
    rng: np.random.Generator,
    first_piece_max: float | None = None,
) -> Road:
    """Create the lane segments of one road and return the road."""
    pts, psi, kappa = axis
    cuts = _cuts(len(pts), rng, first_piece_max)
    n_pieces = len(cuts) - 1
    half_med = 0.5 * median
    fwd_ids = tuple(tuple(ids.take() for _ in range(n_pieces)) for _ in range(n_fwd))
    bwd_ids = tuple(tuple(ids.take() for _ in range(n_pieces)) for _ in range(n_bwd))
    fwd_bike = tuple(ids.take() for _ in range(n_pieces)) if bike_width > 0 and n_fwd else ()
    bwd_bike = tuple(ids.take() for _ in range(n_pieces)) if bike_width > 0 and n_bwd else ()
    half_right = half_med + n_fwd * lane_width + (bike_width if fwd_bike else 0.0)
    half_left = half_med + n_bwd * lane_width + (bike_width if bwd_bike else 0.0)
    road = Road(
        axis=pts,
        headings=psi,
        curvature=kappa,
        cuts=cuts,
        lane_width=lane_width,
        bike_width=bike_width,
        median=median,
        fwd=fwd_ids,
        bwd=bwd_ids,
        fwd_bike=fwd_bike,
        bwd_bike=bwd_bike,
        half_right=half_right,
        half_left=half_left,
    )
    nrm = road.normals()
    center_mark = "DOUBLE_SOLID_YELLOW" if median < 0.5 else "SOLID_YELLOW"
    if n_fwd == 0 or n_bwd == 0:
        center_mark = "NONE"
    for p in range(n_pieces):
        i0, i1 = int(cuts[p]), int(cuts[p + 1])
        ax = pts[i0 : i1 + 1]
        nn = nrm[i0 : i1 + 1]
        keep = _thin_boundary(kappa[i0 : i1 + 1])
        # forward lanes: offsets to the right, inner lane 0
        for direction in (1, -1):
            n_dir = n_fwd if direction == 1 else n_bwd
            id_table = fwd_ids if direction == 1 else bwd_ids
            bike_ids = fwd_bike if direction == 1 else bwd_bike
            other = bwd_ids if direction == 1 else fwd_ids
            for i in range(n_dir):
                d_c = direction * (half_med + (i + 0.5) * lane_width)
                d_in = direction * (half_med + i * lane_width)
                d_out = direction * (half_med + (i + 1) * lane_width)
                center = ax + d_c * nn
                inner = (ax + d_in * nn)[keep]
                outer = (ax + d_out * nn)[keep]
                if direction == 1:  # driving along the axis: right is outward
                    left_b, right_b = inner, outer
                else:  # driving against the axis: reverse, right is still outward
                    center, left_b, right_b = center[::-1], inner[::-1], outer[::-1]
                lane_id = id_table[i][p]
                left_nb = id_table[i - 1][p] if i > 0 else (other[0][p] if other else None)
                right_nb = (
                    id_table[i + 1][p] if i + 1 < n_dir else (bike_ids[p] if bike_ids else None)
                )
                left_mark = "DASHED_WHITE" if i > 0 else center_mark
                if i + 1 < n_dir:
                    right_mark = "DASHED_WHITE"
                else:
                    right_mark = "SOLID_WHITE" if bike_ids else "NONE"
                lanes[lane_id] = LaneDraft(
                    id=lane_id,
                    lane_type="VEHICLE",
                    is_intersection=False,
                    centerline=center,
                    left=left_b,
                    right=right_b,
                    road=road_index,
                    piece=p,
                    lane_index=i,
                    forward=direction == 1,
                    left_neighbor=left_nb,
                    right_neighbor=right_nb,
                    left_mark=left_mark,
                    right_mark=right_mark,
                )
            if bike_ids:
                base = half_med + n_dir * lane_width
                d_c = direction * (base + 0.5 * bike_width)
                center = ax + d_c * nn
                inner = (ax + direction * base * nn)[keep]
                outer = (ax + direction * (base + bike_width) * nn)[keep]
                if direction == 1:
                    left_b, right_b = inner, outer
                else:
                    center, left_b, right_b = center[::-1], inner[::-1], outer[::-1]
                lanes[bike_ids[p]] = LaneDraft(
                    id=bike_ids[p],
                    lane_type="BIKE",
                    is_intersection=False,
                    centerline=center,
                    left=left_b,
                    right=right_b,
                    road=road_index,
                    piece=p,
                    lane_index=-1,
                    forward=direction == 1,
                    left_neighbor=id_table[n_dir - 1][p],
                    left_mark="SOLID_WHITE",
                    right_mark="NONE",
                )
    # chain the pieces: forward p -> p + 1, backward p + 1 -> p
    for table in (*fwd_ids, fwd_bike):
        _chain(lanes, list(table))
    for table in (*bwd_ids, bwd_bike):
        _chain(lanes, list(table)[::-1])
    return road


def _chain(lanes: dict[int, LaneDraft], seq: list[int]) -> None:
    for a, b in itertools.pairwise(seq):
        lanes[a].successors.append(b)
        lanes[b].predecessors.append(a)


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
    ids: _Ids,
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
        raise ValueError(f"unknown map kind {kind!r}; expected one of {MAP_KINDS}")
    lanes: dict[int, LaneDraft] = {}
    ids = _Ids(rng)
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
        ax = _axis(start, phi, length, sections)
        roads.append(_build_road(lanes, ids, 0, ax, n, n_bwd, lane_width, bike, median, rng))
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
        if rng.random() < 0.35:  # a curved arm: straight near the junction, then a bend
            s0 = float(rng.uniform(30.0, 90.0))
            k_val = float(rng.uniform(1.0 / 400.0, 1.0 / 120.0)) * float(rng.choice([-1.0, 1.0]))
            sections = [(s0, k_val), (s0 + float(rng.uniform(40.0, 120.0)), 0.0)]
        ax = _axis(start, float(angles[k]), arm_length_m, sections)
        roads.append(
            _build_road(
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


def _dangle(lanes: dict[int, LaneDraft], ids: _Ids, item: tuple[int, bool]) -> None:
    """Link a lane at the map edge to a lane id outside the map (the rest of the city)."""
    lane_id, is_end = item
    outside = ids.take() + 50_000
    if is_end:
        lanes[lane_id].successors.append(outside)
    else:
        lanes[lane_id].predecessors.append(outside)


def lane_polygon(lane: LaneDraft) -> NDArrayFloat64:
    """Closed lane polygon in av2's order (right boundary, left reversed)."""
    return np.vstack([lane.right, lane.left[::-1], lane.right[:1]])


@dataclass(frozen=True)
class CroppedMap:
    """The part of a network kept around the ego path.

    Attributes:
        lanes: frozen lane segments by id (coordinates rounded to centimetres).
        drivable_areas: (P_i, 2) drivable-area polygons.
        pedestrian_crossings: AV2 pedestrian-crossing documents by id.
    """

    lanes: dict[int, LaneSegment]
    drivable_areas: list[NDArrayFloat64]
    pedestrian_crossings: dict[str, dict[str, object]]


def crop_network(net: RoadNetwork, keep_points: NDArrayFloat64, radius_m: float) -> CroppedMap:
    """Keep the lane segments whose centerline comes within ``radius_m`` of ``keep_points``.

    Successors and predecessors keep naming the dropped segments (they dangle, as in AV2 map
    crops). Drivable areas are the road strips over the kept pieces and the junction area,
    merged with shapely.

    Args:
        net: the full network.
        keep_points: (M, 2) points the crop must cover (ego and focal path samples).
        radius_m: crop radius.

    Returns:
        The cropped map.
    """
    ids = list(net.lanes)
    allpts, _, starts = net.centerline_points()
    lo = keep_points.min(axis=0) - radius_m
    hi = keep_points.max(axis=0) + radius_m
    d2 = np.full(len(allpts), np.inf)
    box = np.flatnonzero(((allpts >= lo) & (allpts <= hi)).all(axis=1))
    if len(box):
        diff = allpts[box, None, :] - keep_points[None, :, :]
        d2[box] = (diff**2).sum(axis=2).min(axis=1)
    lane_min = np.minimum.reduceat(d2, starts)
    kept_ids = [i for i, m in zip(ids, lane_min, strict=True) if m <= radius_m**2]
    kept = set(kept_ids)
    lanes = {i: freeze_lane(net.lanes[i], kept) for i in kept_ids}
    # drivable areas: strip of each road over its kept pieces, plus the junction
    polys = []
    junction_kept = False
    for r_idx, road in enumerate(net.roads):
        pieces = [net.lanes[i].piece for i in kept_ids if net.lanes[i].road == r_idx]
        if not pieces:
            continue
        i0 = int(road.cuts[min(pieces)])
        i1 = int(road.cuts[max(pieces) + 1])
        if min(pieces) == 0:
            junction_kept = True
        keep = _thin_boundary(road.curvature[i0 : i1 + 1])
        right_edge = road.offset(road.half_right, i0, i1)[keep]
        left_edge = road.offset(-road.half_left, i0, i1)[keep]
        polys.append(shapely.Polygon(np.vstack([right_edge, left_edge[::-1]])))
    if net.junction_polygon is not None and (
        junction_kept or any(net.lanes[i].is_intersection for i in kept_ids)
    ):
        polys.append(shapely.Polygon(net.junction_polygon).buffer(0.05, join_style="mitre"))
    areas: list[NDArrayFloat64] = []
    if polys:
        merged = shapely.union_all(polys).simplify(0.02)
        geoms = getattr(merged, "geoms", [merged])
        for g in geoms:
            if g.is_empty or g.area < 1.0:
                continue
            ring = np.asarray(g.exterior.coords, dtype=np.float64)
            areas.append(np.round(ring, COORD_DECIMALS))
    crossings: dict[str, dict[str, object]] = {}
    for n, (e1, e2, r_idx) in enumerate(net.crossings):
        road = net.roads[r_idx]
        first_ids = {t[0] for t in (*road.fwd, *road.bwd) if t}
        if first_ids & kept:
            cid = 10_000_000 + n + int(min(first_ids)) % 1_000_000 * 10
            crossings[str(cid)] = {
                "edge1": [_pt(p) for p in np.round(e1, COORD_DECIMALS)],
                "edge2": [_pt(p) for p in np.round(e2, COORD_DECIMALS)],
                "id": cid,
            }
    return CroppedMap(lanes=lanes, drivable_areas=areas, pedestrian_crossings=crossings)


def _pt(p: NDArrayFloat64) -> dict[str, float]:
    return {"x": float(p[0]), "y": float(p[1]), "z": 0.0}


def freeze_lane(d: LaneDraft, kept: set[int] | None = None) -> LaneSegment:
    """A frozen :class:`LaneSegment` from a draft (coordinates rounded to centimetres).

    Neighbour ids that were cropped away are cleared (AV2 crops keep successor ids, but the
    neighbours of kept lanes are in the map).
    """

    def nb(v: int | None) -> int | None:
        return v if v is None or kept is None or v in kept else None

    return LaneSegment(
        id=d.id,
        lane_type=d.lane_type,
        is_intersection=d.is_intersection,
        centerline=np.round(d.centerline, COORD_DECIMALS),
        left_boundary=np.round(d.left, COORD_DECIMALS),
        right_boundary=np.round(d.right, COORD_DECIMALS),
        successors=tuple(d.successors),
        predecessors=tuple(d.predecessors),
        left_neighbor_id=nb(d.left_neighbor),
        right_neighbor_id=nb(d.right_neighbor),
        left_mark_type=d.left_mark,
        right_mark_type=d.right_mark,
    )
