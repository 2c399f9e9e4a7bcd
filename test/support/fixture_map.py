"""The real AV2 fixture shared by tests, benchmarks and the demo: where it is, poses on its map.

The fixture folder is ``$TRAJSET_AV2_FIXTURES``, else ``../shared/fixtures/av2`` beside the
repository (never copied into it). The poses are on the forecasting scenario's map (fixture
README); :func:`drivable_union` and :func:`exact_inside` are the exact (shapely) containment
tests compare the node's driving-area pruning with.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Final

import numpy as np
import orjson
import shapely

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat
from trajset_ros.core.constants import SCENE_INTERSECTION, SCENE_NON_INTERSECTION, SCENE_UNKNOWN
from trajset_ros.core.resources import fixtures_root

FORECASTING_SCENARIO_ID: Final[str] = "0a1e6f0a-1817-4a98-b02e-db8c9327d151"
SENSOR_LOG_ID: Final[str] = "7fab2350-7eaf-3b7e-a39d-6937a4c1bede"

# The real scenario's focal state at t=49 (fixture README).
FOCAL_XY: Final[tuple[float, float]] = (-421.92, 1445.48)
FOCAL_YAW: Final[float] = 1.4896
# Its speed: the reach bound 1.85 x 6 s + 10 m enters the intersection lanes ~10 m ahead; a
# track standing at FOCAL_XY (bound 10 m) does not reach them: non_intersection.
FOCAL_SPEED: Final[float] = 1.85
# Midpoint of lane 205119357 (after the intersection, its successor is outside the crop).
STRAIGHT_XY: Final[tuple[float, float]] = (-420.35, 1482.49)
STRAIGHT_YAW: Final[float] = 1.5334
# On the map, heading against the traffic: no candidate lane -> unknown (fallback set).
AGAINST_XY: Final[tuple[float, float]] = FOCAL_XY
AGAINST_YAW: Final[float] = FOCAL_YAW - math.pi
POSES: Final[tuple[tuple[float, float, float, str], ...]] = (
    (*FOCAL_XY, FOCAL_YAW, SCENE_INTERSECTION),
    (*STRAIGHT_XY, STRAIGHT_YAW, SCENE_NON_INTERSECTION),
    (*AGAINST_XY, AGAINST_YAW, SCENE_UNKNOWN),
)
"""(x, y, yaw, expected scene type) of the three poses (the first at FOCAL_SPEED)."""


def fixture_map_path(root: Path | None = None) -> Path:
    """The forecasting scenario's ``log_map_archive_*.json`` under ``root``."""
    base = (root if root is not None else fixtures_root()) / "forecasting" / FORECASTING_SCENARIO_ID
    return base / f"log_map_archive_{FORECASTING_SCENARIO_ID}.json"


def drivable_union(vector_map: VectorMap) -> shapely.Geometry:
    """Exact union of a map's drivable-area polygons (shapely)."""
    return shapely.union_all(
        [shapely.Polygon(p[:, :2]).buffer(0) for p in vector_map.drivable_areas]
    )


def exact_inside(union: shapely.Geometry, trajectories: NDArrayFloat) -> NDArrayBool:
    """(K,) whether every point of each (K, 60, 2) trajectory lies inside ``union``."""
    pts = np.asarray(trajectories, dtype=np.float64)
    inside = shapely.contains_xy(union, pts[..., 0].ravel(), pts[..., 1].ravel())
    return np.asarray(inside.reshape(pts.shape[:-1]).all(axis=1), dtype=bool)


def shifted_map_json(vector_map: VectorMap, dx: float, dy: float) -> str:
    """The map translated by (dx, dy): a different map with the same topology."""
    doc = vector_map.to_json_dict()

    def move(points: list[dict[str, float]]) -> list[dict[str, float]]:
        return [{**p, "x": p["x"] + dx, "y": p["y"] + dy} for p in points]

    for lane in doc["lane_segments"].values():
        for key in ("centerline", "left_lane_boundary", "right_lane_boundary"):
            lane[key] = move(lane[key])
    for area in doc["drivable_areas"].values():
        area["area_boundary"] = move(area["area_boundary"])
    doc["pedestrian_crossings"] = {}
    return orjson.dumps(doc).decode()
