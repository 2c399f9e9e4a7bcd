"""The drivable area grown by a margin: the node's tolerant DAC rule (SPEC section 4).

With ``dac.margin_m = d > 0`` a point counts as inside when it lies within d of the drivable
area (the union of the ``drivable_areas`` polygons). The grown area is the union of the
polygons each buffered by d (buffering distributes over a union), so the one exact test
(``trajset_ros.dac.exact``) runs unchanged on the grown rings. Round joins are approximated by
:data:`QUAD_SEGMENTS` segments per quarter circle: a point within
``d * (1 - cos(pi / (4 * QUAD_SEGMENTS)))`` of the margin's outer edge, near a convex vertex,
may be judged outside. A buffered ring that encloses a hole (a U-shaped polygon whose arms
are closer than 2d) is cut through each hole into hole-free pieces, since the raster takes
simple rings (even-odd per ring, union over rings). Margin 0 keeps the polygons as they are:
the strict rule, the builder's and the paper tables'.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final

import numpy as np
import shapely

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.array_types import NDArrayFloat, NDArrayFloat64
from trajset_ros.core.validation import TrajectoryArrayError
from trajset_ros.dac.exact import ExactDrivableArea
from trajset_ros.dac.raster import DrivableAreaRaster

QUAD_SEGMENTS: Final[int] = 8
MAX_MARGIN_M: Final[float] = 10.0
"""Largest margin accepted (m): beyond it "near the drivable area" means little."""


def _hole_free(poly: shapely.Polygon) -> list[shapely.Polygon]:
    """Pieces of a polygon without holes whose union is the polygon (cut through each hole)."""
    if poly.is_empty:
        return []
    if not poly.interiors:
        return [poly]
    hole = shapely.Polygon(poly.interiors[0])
    cx = hole.representative_point().x
    xmin, ymin, xmax, ymax = poly.bounds
    left = shapely.box(xmin - 1.0, ymin - 1.0, cx, ymax + 1.0)
    right = shapely.box(cx, ymin - 1.0, xmax + 1.0, ymax + 1.0)
    out: list[shapely.Polygon] = []
    for half in (left, right):
        piece = poly.intersection(half)
        for g in getattr(piece, "geoms", [piece]):
            if isinstance(g, shapely.Polygon) and g.area > 0.0:
                out.extend(_hole_free(g))
    return out


def grown_rings(polygons: Sequence[NDArrayFloat], margin_m: float) -> list[NDArrayFloat64]:
    """Rings whose union is the drivable area grown by ``margin_m`` (module docstring).

    Args:
        polygons: (P_i, 2) (or (P_i, 3)) drivable-area rings in the map frame.
        margin_m: d >= 0 (m); 0 returns the rings unchanged (x, y only).

    Returns:
        (Q_j, 2) float64 rings (closing vertex dropped), simple and hole-free for d > 0.

    Raises:
        TrajectoryArrayError: a negative, non-finite or too large margin.
    """
    if not (math.isfinite(margin_m) and 0.0 <= margin_m <= MAX_MARGIN_M):
        raise TrajectoryArrayError(
            f"margin_m: expected a value in [0, {MAX_MARGIN_M:g}] m, got {margin_m}"
        )
    rings = [np.asarray(p, dtype=np.float64)[:, :2] for p in polygons]
    if margin_m == 0.0:
        return rings
    out: list[NDArrayFloat64] = []
    for ring in rings:
        shape = shapely.Polygon(ring)
        if not shape.is_valid:
            shape = shapely.make_valid(shape)
        grown = shape.buffer(margin_m, quad_segs=QUAD_SEGMENTS)
        for g in getattr(grown, "geoms", [grown]):
            if not isinstance(g, shapely.Polygon):
                continue
            for piece in _hole_free(g):
                out.append(np.asarray(piece.exterior.coords, dtype=np.float64)[:-1])
    return out


def area_with_margin(
    polygons: Sequence[NDArrayFloat], resolution_m: float, margin_m: float
) -> ExactDrivableArea:
    """The exact drivable area of ``polygons`` grown by ``margin_m`` (0: the strict area).

    Args:
        polygons: (P_i, 2) drivable-area rings in the map frame.
        resolution_m: the raster's cell size.
        margin_m: d in [0, :data:`MAX_MARGIN_M`] m.

    Returns:
        The area; with d = 0 the same as ``ExactDrivableArea.from_polygons`` on ``polygons``.

    Raises:
        TrajectoryArrayError: a bad margin, resolution or polygons.
    """
    grown = grown_rings(polygons, margin_m)  # validates the margin
    rings_in: Sequence[NDArrayFloat] = polygons if margin_m == 0.0 else grown
    return ExactDrivableArea.from_polygons(
        rings_in, DrivableAreaRaster.from_polygons(rings_in, resolution_m)
    )


def map_area_with_margin(
    vector_map: VectorMap, resolution_m: float, margin_m: float
) -> ExactDrivableArea:
    """:func:`area_with_margin` of a map's ``drivable_areas``."""
    return area_with_margin(vector_map.drivable_areas, resolution_m, margin_m)
