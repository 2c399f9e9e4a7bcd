# ruff: noqa: RUF046  (numba needs the explicit int() around math.floor / math.ceil)
"""The drivable-area raster of a map (the cell-centre rule; SPEC section 4).

The drivable area is the union of the map's ``drivable_areas`` polygons, rasterized once per
map at ``resolution_m`` (0.1 m default): a cell is drivable when its centre lies inside a polygon
(even-odd rule per polygon, union over polygons). It is the base of the exact area
(``trajset_ros.dac.exact``), which decides the cells near an edge per point.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numba as nb
import numpy as np

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat, NDArrayFloat64, NDArrayUInt8
from trajset_ros.core.validation import TrajectoryArrayError, check_positive

DEFAULT_RESOLUTION_M: Final[float] = 0.1
MAX_RASTER_CELLS: Final[int] = 400_000_000  # 400 MB of uint8: refuse absurd extents
MAX_EXTENT_CELLS: Final[float] = 2.0**40  # cap of one side in cells (inf-safe arithmetic)


@nb.njit(cache=True, nogil=True)
def _rasterize(
    verts: NDArrayFloat64,
    poly_start: NDArrayFloat64,
    x0: float,
    y0: float,
    res: float,
    height: int,
    width: int,
) -> NDArrayUInt8:
    """Scanline fill of every polygon (cell centres, even-odd rule), OR-ed into one grid."""
    grid = np.zeros((height, width), dtype=np.uint8)
    npoly = poly_start.shape[0] - 1
    for p in range(npoly):
        a = int(poly_start[p])
        b = int(poly_start[p + 1])
        nv = b - a
        ymin = math.inf
        ymax = -math.inf
        for v in range(a, b):
            ymin = min(ymin, verts[v, 1])
            ymax = max(ymax, verts[v, 1])
        r0 = max(0, int(math.ceil((ymin - y0) / res - 0.5)))
        r1 = min(height - 1, int(math.floor((ymax - y0) / res - 0.5)))
        if r1 < r0:
            continue
        nrows = r1 - r0 + 1
        counts = np.zeros(nrows + 1, dtype=np.int64)
        for e in range(nv):  # pass 1: crossings per row
            ya = verts[a + e, 1]
            yb = verts[a + (e + 1) % nv, 1]
            lo = min(ya, yb)
            hi = max(ya, yb)
            ra = max(r0, int(math.ceil((lo - y0) / res - 0.5)))
            rb = min(r1, int(math.ceil((hi - y0) / res - 0.5)) - 1)  # half-open [lo, hi)
            for r in range(ra, rb + 1):
                counts[r - r0 + 1] += 1
        for r in range(nrows):
            counts[r + 1] += counts[r]
        xs = np.empty(counts[nrows], dtype=np.float64)
        fillpos = counts[:nrows].copy()
        for e in range(nv):  # pass 2: crossing abscissae
            xa = verts[a + e, 0]
            ya = verts[a + e, 1]
            xb = verts[a + (e + 1) % nv, 0]
            yb = verts[a + (e + 1) % nv, 1]
            lo = min(ya, yb)
            hi = max(ya, yb)
            ra = max(r0, int(math.ceil((lo - y0) / res - 0.5)))
            rb = min(r1, int(math.ceil((hi - y0) / res - 0.5)) - 1)
            for r in range(ra, rb + 1):
                yc = y0 + (r + 0.5) * res
                xs[fillpos[r - r0]] = xa + (yc - ya) * (xb - xa) / (yb - ya)
                fillpos[r - r0] += 1
        for r in range(nrows):
            row = xs[counts[r] : counts[r + 1]]
            row.sort()
            for c in range(0, row.shape[0] - 1, 2):
                ca = max(0, int(math.ceil((row[c] - x0) / res - 0.5)))
                cb = min(width - 1, int(math.ceil((row[c + 1] - x0) / res - 0.5)) - 1)
                for col in range(ca, cb + 1):
                    grid[r0 + r, col] = 1
    return grid


def _rings(polygons: Sequence[NDArrayFloat]) -> list[NDArrayFloat64]:
    """The (P_i, 2) float64 rings of polygons, checked (>= 3 points, finite)."""
    rings = []
    for i, poly in enumerate(polygons):
        arr = np.asarray(poly, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] < 2 or len(arr) < 3:
            raise TrajectoryArrayError(f"polygons[{i}]: expected (P >= 3, 2) points")
        arr = arr[:, :2]
        if not np.isfinite(arr).all():
            raise TrajectoryArrayError(f"polygons[{i}]: NaN or infinite coordinate")
        rings.append(arr)
    return rings


def _extent(points: NDArrayFloat64, res: float) -> tuple[NDArrayFloat64, int, int]:
    """Lower-left corner and (height, width) in cells of the raster over (N, 2) points."""
    lo = points.min(axis=0) - res
    hi = points.max(axis=0) + res
    # In float, capped: an extent near 1e308 m (inf after the subtraction) stays a number.
    with np.errstate(over="ignore"):
        width, height = np.minimum(np.ceil((hi - lo) / res) + 1, MAX_EXTENT_CELLS).tolist()
    return lo, int(height), int(width)


def raster_shape(
    polygons: Sequence[NDArrayFloat], resolution_m: float = DEFAULT_RESOLUTION_M
) -> tuple[int, int]:
    """(height, width) in cells of the raster :meth:`DrivableAreaRaster.from_polygons` builds.

    Nothing is allocated, so a caller can refuse an extent before building it.

    Args:
        polygons: (P_i, 2) (or (P_i, 3)) polygon rings in the map frame.
        resolution_m: cell size in metres (> 0).

    Returns:
        (H, W); (1, 1) with no polygon.

    Raises:
        TrajectoryArrayError: bad resolution, a polygon with fewer than 3 points or NaN
            coordinates.
    """
    res = check_positive("resolution_m", resolution_m)
    rings = _rings(polygons)
    if not rings:
        return 1, 1
    _, height, width = _extent(np.concatenate(rings), res)
    return height, width


@dataclass(frozen=True)
class DrivableAreaRaster:
    """The drivable area of a map as a boolean grid.

    Cell (row, col) covers ``[x0 + col * res, x0 + (col + 1) * res) x [y0 + row * res, ...)``
    and is drivable (1) when its centre lies in a drivable-area polygon.

    Attributes:
        grid: (H, W) uint8, 1 = drivable.
        x0: x of the grid's lower-left corner (map frame, metres).
        y0: y of the grid's lower-left corner.
        resolution_m: cell size in metres.
    """

    grid: NDArrayUInt8
    x0: float
    y0: float
    resolution_m: float

    @classmethod
    def from_polygons(
        cls, polygons: Sequence[NDArrayFloat], resolution_m: float = DEFAULT_RESOLUTION_M
    ) -> DrivableAreaRaster:
        """Rasterize drivable-area polygons.

        Args:
            polygons: (P_i, 2) (or (P_i, 3)) polygon rings in the map frame; closing the ring
                (last point = first) is optional.
            resolution_m: cell size in metres (> 0).

        Returns:
            The raster, covering the polygons' bounding box plus one cell; with no polygon, a
            1 x 1 all-off-road raster.

        Raises:
            TrajectoryArrayError: bad resolution, a polygon with fewer than 3 points or NaN
                coordinates, or an extent above :data:`MAX_RASTER_CELLS` cells.
        """
        res = check_positive("resolution_m", resolution_m)
        rings = _rings(polygons)
        if not rings:
            return cls(np.zeros((1, 1), np.uint8), 0.0, 0.0, res)
        allv = np.concatenate(rings)
        lo, height, width = _extent(allv, res)
        if width * height > MAX_RASTER_CELLS:
            raise TrajectoryArrayError(
                f"resolution_m: a {width} x {height} raster at {res} m exceeds "
                f"{MAX_RASTER_CELLS} cells; use a coarser resolution"
            )
        starts = np.concatenate([[0], np.cumsum([len(r) for r in rings])]).astype(np.float64)
        grid = _rasterize(allv, starts, float(lo[0]), float(lo[1]), res, height, width)
        return cls(grid, float(lo[0]), float(lo[1]), res)

    @classmethod
    def from_map(
        cls, vector_map: VectorMap, resolution_m: float = DEFAULT_RESOLUTION_M
    ) -> DrivableAreaRaster:
        """Rasterize a map's ``drivable_areas``.

        Args:
            vector_map: the parsed map.
            resolution_m: cell size in metres.

        Returns:
            The raster.
        """
        return cls.from_polygons(vector_map.drivable_areas, resolution_m)

    def contains(self, points: NDArrayFloat) -> NDArrayBool:
        """Whether points lie in the drivable area (numpy indexing; off-raster is False).

        Args:
            points: (..., 2) map-frame points.

        Returns:
            (...) bool.
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.shape[-1:] != (2,):
            raise TrajectoryArrayError(f"points: expected shape (..., 2), got {pts.shape}")
        inv_res = 1.0 / self.resolution_m  # the arithmetic of trajset_ros.dac.exact.point_cell
        col = np.floor((pts[..., 0] - self.x0) * inv_res)
        row = np.floor((pts[..., 1] - self.y0) * inv_res)
        h, w = self.grid.shape
        inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)  # False for NaN too
        out = np.zeros(pts.shape[:-1], dtype=bool)
        out[inside] = self.grid[row[inside].astype(np.int64), col[inside].astype(np.int64)] == 1
        return out
