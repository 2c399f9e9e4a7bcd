"""Ground truth of the scene classifier (SPEC section 3).

Does the focal track's true future (t=50..109) enter an intersection lane polygon of the
actor's lane types. The builder's and the classifier evaluation's truth, and the synthetic
scenes' ``enters_intersection`` and ``first_intersection_step`` sidecar fields, all come from
:func:`intersection_steps`.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import shapely

from trajset_ros.argoverse.vector_map import VEHICLE_LANE_TYPES, VectorMap
from trajset_ros.classify.lane_graph import MapKeyedCache
from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat
from trajset_ros.core.errors import ArgumentError


def _build_intersection_area(vector_map: VectorMap, lane_types: frozenset[str]) -> Any:
    polygons = [
        shapely.make_valid(shapely.Polygon(ln.polygon))
        for ln in vector_map.lanes.values()
        if ln.is_intersection and ln.lane_type in lane_types
    ]
    area = shapely.union_all(polygons) if polygons else shapely.Polygon()
    shapely.prepare(area)
    return area


_VEHICLE_AREAS: MapKeyedCache[Any] = MapKeyedCache(
    lambda vm: _build_intersection_area(vm, frozenset(VEHICLE_LANE_TYPES))
)


def intersection_area(vector_map: VectorMap, lane_types: Iterable[str] = VEHICLE_LANE_TYPES) -> Any:
    """Union of the intersection lane polygons of a map (prepared shapely geometry).

    Args:
        vector_map: the map; for the default lane types the result is cached by ``map_id``
            (content-checked, as the lane graph).
        lane_types: lane types that count (default VEHICLE and BUS: the actor's lanes).

    Returns:
        A prepared shapely geometry (empty when the map has no intersection lane).
    """
    types = frozenset(lane_types)
    if types == VEHICLE_LANE_TYPES:
        return _VEHICLE_AREAS.get(vector_map)
    return _build_intersection_area(vector_map, types)


def intersection_steps(
    vector_map: VectorMap,
    future_xy: NDArrayFloat,
    lane_types: Iterable[str] = VEHICLE_LANE_TYPES,
) -> NDArrayBool:
    """Per step of a (finite) path: has it reached an intersection lane polygon (SPEC section 3).

    Step t counts when its position lies in (or on) the union of the intersection lane
    polygons of ``lane_types``, or when the segment from step t-1 to t crosses it (a fast track
    jumping over a narrow polygon): ``any()`` is "the path, as a polyline, touches the union".

    Args:
        vector_map: the map.
        future_xy: (T, 2) finite positions in the map frame.
        lane_types: lane types whose intersection polygons count.

    Returns:
        (T,) bool.
    """
    xy = np.asarray(future_xy, dtype=np.float64)
    hit = np.zeros(len(xy), dtype=bool)
    if len(xy) == 0:
        return hit
    area = intersection_area(vector_map, lane_types)
    if area.is_empty:
        return hit
    hit |= np.asarray(shapely.intersects_xy(area, xy[:, 0], xy[:, 1]), dtype=bool)
    if len(xy) > 1:
        segments = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
        hit[1:] |= np.asarray(shapely.intersects(area, segments), dtype=bool)
    return hit


def future_enters_intersection(
    vector_map: VectorMap,
    future_xy: NDArrayFloat,
    lane_types: Iterable[str] = VEHICLE_LANE_TYPES,
) -> bool:
    """Ground truth of SPEC section 3: does the true future enter an intersection lane polygon.

    The future is taken as a polyline (t=50..109), so a fast track that jumps over a narrow
    intersection lane between two samples still counts (:func:`intersection_steps`);
    non-finite samples (missing steps) are dropped. Only the actor's lane types count (a
    vehicle on a bike lane's intersection polygon alone does not).

    Args:
        vector_map: the scenario's map.
        future_xy: (T, 2) future positions in the map frame (T = 60 for AV2).
        lane_types: lane types whose intersection polygons count.

    Returns:
        True when the future touches the union of intersection lane polygons.

    Raises:
        ValueError: ``future_xy`` is not a (T, 2) array.
    """
    xy = np.asarray(future_xy, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ArgumentError("future_xy", f"expected a (T, 2) array, got shape {xy.shape}")
    xy = xy[np.isfinite(xy).all(axis=1)]
    return bool(intersection_steps(vector_map, xy, lane_types).any())
