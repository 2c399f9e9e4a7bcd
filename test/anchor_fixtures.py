"""Shared helpers of the node tests: small real set artifacts, poses on the fixture map."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Final

import numpy as np
import shapely

from trajset_ros.av2.vector_map import VectorMap
from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat
from trajset_ros.sets.artifacts import save_set, write_manifest
from trajset_ros.testing.motion_profiles import generate_futures

# The real scenario's focal state at t=49 (fixture README).
FOCAL_XY: Final[tuple[float, float]] = (-421.92, 1445.48)
FOCAL_YAW: Final[float] = 1.4896
# Midpoint of lane 205119357 (after the intersection, its successor is outside the crop).
STRAIGHT_XY: Final[tuple[float, float]] = (-420.35, 1482.49)
STRAIGHT_YAW: Final[float] = 1.5334
# On the map, heading against the traffic: no candidate lane -> unknown (fallback set).
AGAINST_XY: Final[tuple[float, float]] = FOCAL_XY
AGAINST_YAW: Final[float] = FOCAL_YAW - math.pi

SET_SIZES: Final[dict[str, int]] = {"intersection": 900, "non_intersection": 700, "all": 800}


def build_artifacts(root: Path, sizes: dict[str, int] | None = None, seed: int = 7) -> Path:
    """Write three sets of vehicle-like futures and a manifest under ``root``.

    Returns:
        The manifest path.
    """
    sizes = dict(SET_SIZES if sizes is None else sizes)
    sets = {}
    for i, (cluster, k) in enumerate(sorted(sizes.items())):
        name = f"{cluster}_random_k{k}"
        traj = generate_futures(k, seed=seed + i)
        sets[name] = save_set(
            root / f"{name}.npz",
            traj,
            {"cluster": cluster, "sampler": "random", "seed": seed + i, "params": {}},
        )
    by_cluster = {s.metadata["cluster"]: n for n, s in sets.items()}
    serve = {
        "intersection": by_cluster["intersection"],
        "non_intersection": by_cluster["non_intersection"],
        "unknown": by_cluster["all"],
    }
    return write_manifest(root, sets, serve, {"source": "motion_profiles (test)"})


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
    import json

    doc = vector_map.to_json_dict()

    def move(points: list[dict[str, float]]) -> list[dict[str, float]]:
        return [{**p, "x": p["x"] + dx, "y": p["y"] + dy} for p in points]

    for lane in doc["lane_segments"].values():
        for key in ("centerline", "left_lane_boundary", "right_lane_boundary"):
            lane[key] = move(lane[key])
    for area in doc["drivable_areas"].values():
        area["area_boundary"] = move(area["area_boundary"])
    doc["pedestrian_crossings"] = {}
    return json.dumps(doc)
