"""A pose just off a map's drivable area, heading away from it (tests of the DAC fallback)."""

from __future__ import annotations

import math

import numpy as np
import shapely

from support.fixture_map import drivable_union
from trajset_ros.argoverse.map_limits import map_bounds
from trajset_ros.argoverse.vector_map import VectorMap

EDGE_SAMPLES = 400
INSET_M = 10.0  # keep the pose this far inside the map's extent (never ``off_map``)


def off_road_pose(vector_map: VectorMap, dist_m: float) -> tuple[float, float, float]:
    """(x, y, yaw): ``dist_m`` outside the drivable area along an outward normal of its edge.

    Args:
        vector_map: the map.
        dist_m: distance to the drivable area (m, > 0).

    Returns:
        The first such pose along the exterior rings, heading along the outward normal.

    Raises:
        ValueError: no point of the rings gives one within the map's extent.
    """
    union = drivable_union(vector_map)
    b = map_bounds(vector_map)
    for geom in getattr(union, "geoms", [union]):
        ring = geom.exterior
        for f in np.linspace(0.0, 1.0, EDGE_SAMPLES, endpoint=False):
            p = np.array(ring.interpolate(f, normalized=True).coords[0])
            q = np.array(ring.interpolate(f + 1e-3, normalized=True).coords[0])
            t = (q - p) / max(float(np.linalg.norm(q - p)), 1e-9)
            for n in (np.array([t[1], -t[0]]), np.array([-t[1], t[0]])):
                c = p + dist_m * n
                inside_extent = (b[0] + INSET_M < c[0] < b[2] - INSET_M) and (
                    b[1] + INSET_M < c[1] < b[3] - INSET_M
                )
                if inside_extent and abs(union.distance(shapely.Point(c)) - dist_m) < 1e-3:
                    return float(c[0]), float(c[1]), math.atan2(float(n[1]), float(n[0]))
    raise ValueError(f"{vector_map.source}: no pose {dist_m} m off its drivable area")
