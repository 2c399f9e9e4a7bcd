"""What makes a parsed vector map usable: the one rule the builder and the node share.

A map the parser accepts (:mod:`trajset_ros.argoverse.vector_map`) is usable when its drivable-area
polygons enclose at least :data:`MIN_TOTAL_DRIVABLE_AREA_M2` (DAC needs a drivable area; an
empty one would prune every anchor), and its points stay within :data:`MAX_MAP_COORD_M` of the
city origin and :data:`MAX_MAP_EXTENT_M` of each other (a stray far point would stretch the
extent, so that off-map poses look on the map). The builder skips a scene whose map is not
usable (``trajset_ros.argoverse.scan``); the node refuses such a map (``trajset_ros.serve``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from trajset_ros.argoverse.vector_map import VectorMap, polygon_area
from trajset_ros.core.array_types import NDArrayFloat64

MAX_MAP_COORD_M: Final[float] = 1e6
"""Largest |x| or |y| of a map point (AV2 city frames stay within tens of km)."""
MAX_MAP_EXTENT_M: Final[float] = 20_000.0
"""Largest width or height of a map's lanes and drivable areas together."""
MIN_TOTAL_DRIVABLE_AREA_M2: Final[float] = 1.0
"""Least total area the drivable-area polygons must enclose."""
PROBLEM_NO_DRIVABLE_AREA: Final[str] = "no_drivable_area"
PROBLEM_EXTENT: Final[str] = "extent"


@dataclass(frozen=True)
class MapProblem:
    """Why a map is not usable.

    Attributes:
        kind: :data:`PROBLEM_NO_DRIVABLE_AREA` or :data:`PROBLEM_EXTENT`.
        message: one line naming the map and the limit.
    """

    kind: str
    message: str


def map_bounds(vector_map: VectorMap) -> NDArrayFloat64:
    """(4,) xmin, ymin, xmax, ymax over a map's lane boundaries and drivable areas."""
    parts: list[NDArrayFloat64] = [np.asarray(a)[:, :2] for a in vector_map.drivable_areas]
    for lane in vector_map.lanes.values():
        parts.extend((lane.left_boundary[:, :2], lane.right_boundary[:, :2], lane.centerline))
    pts = np.vstack(parts)
    return np.array([*pts.min(axis=0), *pts.max(axis=0)], dtype=np.float64)


def map_problem(vector_map: VectorMap) -> MapProblem | None:
    """The first limit of the module docstring a map breaks, or None when it is usable."""
    src = vector_map.source
    if not vector_map.drivable_areas:
        return MapProblem(PROBLEM_NO_DRIVABLE_AREA, f"{src}: the map has no drivable area")
    bounds = map_bounds(vector_map)
    if not (np.isfinite(bounds).all() and np.abs(bounds).max() <= MAX_MAP_COORD_M):
        return MapProblem(
            PROBLEM_EXTENT,
            f"{src}: a map point lies beyond {MAX_MAP_COORD_M:g} m (bounds {bounds.tolist()})",
        )
    size = bounds[2:] - bounds[:2]
    if size.max() > MAX_MAP_EXTENT_M:
        return MapProblem(
            PROBLEM_EXTENT,
            f"{src}: the map spans {size[0]:.0f} m x {size[1]:.0f} m, beyond "
            f"{MAX_MAP_EXTENT_M:g} m",
        )
    area_m2 = sum(polygon_area(np.asarray(ring)) for ring in vector_map.drivable_areas)
    if not area_m2 >= MIN_TOTAL_DRIVABLE_AREA_M2:
        return MapProblem(
            PROBLEM_NO_DRIVABLE_AREA,
            f"{src}: the drivable area encloses {area_m2:g} m^2 (at least "
            f"{MIN_TOTAL_DRIVABLE_AREA_M2:g} m^2 needed)",
        )
    return None
