"""References the DAC kernels are tested against (tests and bench/dac.py only).

- :func:`dac_mask_shapely`: exact containment by shapely on the union of the polygons, for
  map-frame trajectories (the definition of SPEC section 4, computed the slow, obvious way);
- :func:`dac_mask_exact_at_pose_per_point`: ``trajset_ros.dac.pose_kernel.dac_mask_exact_at_pose``
  without the clearance skips (every point of an anchor looked up), the reference of the skips;
- :func:`outside_counts_per_point` and :func:`fewest_outside_reference`: the off-road point
  counts and the ``min_kept`` fallback pick (``trajset_ros.dac.prune``), the plain way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba as nb
import numpy as np

from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat, NDArrayInt, NDArrayUInt8
from trajset_ros.core.geometry import to_map_frame
from trajset_ros.core.validation import check_trajectories
from trajset_ros.dac.boundary import STATE_BOUNDARY, STATE_OFF
from trajset_ros.dac.exact import (
    BoundaryIndex,
    ExactDrivableArea,
    boundary_on_road,
    point_cell,
)
from trajset_ros.dac.placement import place_point
from trajset_ros.dac.pose_kernel import kernel_input


def dac_mask_shapely(
    polygons: Sequence[NDArrayFloat], trajectories_map: NDArrayFloat
) -> NDArrayBool:
    """Exact compliance by polygon containment (shapely ``contains_xy`` on the union).

    Args:
        polygons: (P_i, 2) drivable-area rings in the map frame.
        trajectories_map: (K, T, 2) trajectories in the map frame.

    Returns:
        (K,) bool, True where every point lies inside the union of the polygons.
    """
    import shapely

    trajs = check_trajectories("trajectories_map", trajectories_map, allow_empty=True)
    if len(polygons) == 0:
        return np.zeros(len(trajs), dtype=bool)
    union = shapely.union_all([shapely.Polygon(np.asarray(p)[:, :2]).buffer(0) for p in polygons])
    shapely.prepare(union)
    inside = shapely.contains_xy(union, trajs[..., 0].ravel(), trajs[..., 1].ravel())
    out: NDArrayBool = inside.reshape(trajs.shape[:2]).all(axis=1)
    return out


@nb.njit(cache=True)
def _per_point_kernel(
    local: NDArrayFloat,
    ox: float,
    oy: float,
    c: float,
    s: float,
    state: NDArrayUInt8,
    x0: float,
    y0: float,
    res: float,
    index: BoundaryIndex,
) -> NDArrayBool:  # pragma: no cover - numba
    h, w = state.shape
    inv = 1.0 / res
    out = np.empty(local.shape[0], dtype=np.bool_)
    last = local.shape[1] - 1
    for i in range(local.shape[0]):
        ok = True
        for k in range(local.shape[1]):
            t = last if k == 0 else k - 1  # the final point first, as the skipping kernel
            px, py = place_point(float(local[i, t, 0]), float(local[i, t, 1]), c, s, ox, oy)
            row, col = point_cell(px, py, x0, y0, inv, h, w)
            if row < 0 or state[row, col] == STATE_OFF:
                ok = False
                break
            if state[row, col] == STATE_BOUNDARY and not boundary_on_road(
                px, py, row, col, w, x0, y0, res, index
            ):
                ok = False
                break
        out[i] = ok
    return out


def dac_mask_exact_at_pose_per_point(
    area: ExactDrivableArea, trajectories_local: NDArrayFloat, x: float, y: float, yaw: float
) -> NDArrayBool:
    """``dac_mask_exact_at_pose`` looking up every point (no clearance skips).

    Args:
        area: the map's exact drivable area.
        trajectories_local: (K, T, 2) set in the actor frame (finite).
        x: pose x.
        y: pose y.
        yaw: pose heading in radians.

    Returns:
        (K,) bool compliance mask.
    """
    r = area.raster
    mask: NDArrayBool = _per_point_kernel(
        kernel_input(trajectories_local), float(x), float(y), math.cos(yaw), math.sin(yaw),
        area.state, r.x0, r.y0, r.resolution_m, area.index,
    )  # fmt: skip
    return mask


def outside_counts_per_point(
    area: ExactDrivableArea, trajectories_local: NDArrayFloat, x: float, y: float, yaw: float
) -> NDArrayInt:
    """Off-road points per anchor, the plain way: placed by numpy, tested by ``contains``.

    The reference of ``trajset_ros.dac.pose_kernel.outside_counts_at_pose`` (same arguments as
    :func:`dac_mask_exact_at_pose_per_point`).

    Returns:
        (K,) int64 in [0, T].
    """
    placed = to_map_frame(np.asarray(trajectories_local, np.float64), np.array([x, y]), yaw)
    counts: NDArrayInt = np.count_nonzero(~area.contains(placed), axis=1).astype(np.int64)
    return counts


def fewest_outside_reference(counts: NDArrayInt, n: int) -> list[int]:
    """``trajset_ros.dac.prune.fewest_outside`` by a plain sort of (count, index) pairs."""
    ranked = sorted(range(len(counts)), key=lambda i: (int(counts[i]), i))
    return sorted(ranked[: max(0, n)])
