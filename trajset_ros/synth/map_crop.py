"""Cropping a synthetic network around the ego path into AV2 map elements.

:func:`crop_network` drops every lane segment far from the path (which leaves dangling
successors, as in real AV2 map crops) and freezes the rest into :class:`LaneSegment` values,
coordinates rounded to centimetres, with the drivable areas and pedestrian crossings kept.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
import shapely

from trajset_ros.argoverse.vector_map import LaneSegment
from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.synth.network import LaneDraft, RoadNetwork
from trajset_ros.synth.roads import thin_boundary

COORD_DECIMALS: Final[int] = 2  # AV2 map files carry centimetres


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


def crop_network(
    net: RoadNetwork, keep_points: NDArrayFloat64, radius_m: float | NDArrayFloat64
) -> CroppedMap:
    """Keep the lane segments whose centerline comes within ``radius_m`` of ``keep_points``.

    Successors and predecessors keep naming the dropped segments (they dangle, as in AV2 map
    crops). Drivable areas are the road strips over the kept pieces and the junction area,
    merged with shapely.

    Args:
        net: the full network.
        keep_points: (M, 2) points the crop must cover (ego and focal path samples).
        radius_m: crop radius, or (M,) one radius per keep point.

    Returns:
        The cropped map.
    """
    ids = list(net.lanes)
    allpts, _, starts = net.centerline_points()
    radii = np.broadcast_to(np.asarray(radius_m, dtype=np.float64), (len(keep_points),))
    lo = (keep_points - radii[:, None]).min(axis=0)
    hi = (keep_points + radii[:, None]).max(axis=0)
    excess = np.full(len(allpts), np.inf)  # min over keep points of d^2 - r^2
    box = np.flatnonzero(((allpts >= lo) & (allpts <= hi)).all(axis=1))
    if len(box):
        diff = allpts[box, None, :] - keep_points[None, :, :]
        excess[box] = ((diff**2).sum(axis=2) - radii[None, :] ** 2).min(axis=1)
    lane_min = np.minimum.reduceat(excess, starts)
    kept_ids = [i for i, m in zip(ids, lane_min, strict=True) if m <= 0.0]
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
        keep = thin_boundary(road.curvature[i0 : i1 + 1])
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
