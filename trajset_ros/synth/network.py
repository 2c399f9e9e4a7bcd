"""The synthetic road network's data: lane drafts, roads and the network before cropping.

A network lives in the city frame and is made of *roads*: a sampled axis polyline with
``n_fwd`` lanes driving along the axis (right of it) and ``n_bwd`` lanes driving against it
(left of it), an optional BIKE lane on the outer side of each direction and an optional median.
At a junction every road is an *arm* whose axis starts at the junction edge and runs outward.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat64, NDArrayInt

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
