"""The exact drivable area: a raster whose boundary cells are decided by the polygons.

The raster (``trajset_ros.dac.raster``) decides a point by its cell's centre, so a point within
half a cell diagonal of a polygon edge can be judged wrongly. Here each cell has one of three
states (``trajset_ros.dac.boundary``):

- off-road / drivable: no polygon edge comes within half a cell diagonal of the cell centre, so
  every point of the cell has the centre's status (the raster's value is exact);
- boundary: the point is decided exactly. For every polygon with an edge near the cell,
  ``inside_k(p) = inside_k(c) XOR (number of its edges crossing the segment c-p mod 2)``, with
  ``c`` a fixed reference point of the cell (slightly off the centre: AV2 vertices lie on a 1 cm
  grid, and so do the centres of a 0.1 m raster): the segment stays in the cell, so only the
  cell's edges can cross it. ``inside_k(c)`` comes from shapely at build time; polygons without
  an edge near the cell keep their status at ``c``. The union of the polygons is the drivable
  area (SPEC section 4).

Each cell also carries its clearance (``skip_code``: the chessboard distance to the nearest
cell that is not fully drivable, packed with the state in one byte), which lets the DAC kernel
at a pose (``trajset_ros.dac.pose_kernel``) skip the points it does not need to look up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final, TypeAlias

import numba as nb
import numpy as np
import numpy.typing as npt
import shapely

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.array_types import (
    NDArrayBool,
    NDArrayFloat,
    NDArrayFloat64,
    NDArrayInt,
    NDArrayUInt8,
)
from trajset_ros.core.validation import TrajectoryArrayError
from trajset_ros.dac.boundary import (
    STATE_BOUNDARY,
    STATE_ON,
    edge_cells,
    make_skip_code,
)
from trajset_ros.dac.raster import DrivableAreaRaster, raster_shape

# The reference point of a boundary cell, in cell units from its lower-left corner: off the
# centre, because AV2 vertices sit on a 1 cm grid and so do the centres of a 0.1 m raster.
REF_FX: Final[float] = 0.5 + 0.0123456789
REF_FY: Final[float] = 0.5 - 0.0234567891
BUILD_BYTES_PER_CELL: Final[int] = 3
"""Peak bytes per raster cell while an :class:`ExactDrivableArea` is built, and what it keeps:
the raster (1), the cell states (1) and the skip code (1, its scratch rewritten in place).
The boundary-cell index adds memory in proportion to the polygons' perimeter, not their area."""

NDArrayInt32: TypeAlias = npt.NDArray[np.int32]

# What the kernels read of the boundary cells: (cells, base, group_start, group_inside,
# group_edge_start, edges), the fields of ExactDrivableArea of the same names.
BoundaryIndex: TypeAlias = tuple[
    NDArrayInt, NDArrayUInt8, NDArrayInt, NDArrayUInt8, NDArrayInt, NDArrayFloat64
]


@nb.njit(cache=True, inline="always")
def point_cell(
    px: float, py: float, x0: float, y0: float, inv: float, h: int, w: int
) -> tuple[int, int]:  # pragma: no cover - numba
    """The raster cell (row, col) of a map-frame point; (-1, -1) off the raster (or NaN)."""
    fc = (px - x0) * inv
    fr = (py - y0) * inv
    if not (fc >= 0.0 and fr >= 0.0 and fc < w and fr < h):
        return -1, -1
    return int(fr), int(fc)


@nb.njit(cache=True)
def boundary_on_road(
    px: float,
    py: float,
    row: int,
    col: int,
    width: int,
    x0: float,
    y0: float,
    res: float,
    index: BoundaryIndex,
) -> bool:  # pragma: no cover - numba
    """Exact status of a point in boundary cell (row, col) (see the module docstring)."""
    cells, base, group_start, group_inside, group_edge_start, edges = index
    b = np.searchsorted(cells, row * width + col)
    if base[b]:
        return True
    cx = x0 + (col + REF_FX) * res
    cy = y0 + (row + REF_FY) * res
    for g in range(group_start[b], group_start[b + 1]):
        parity = 0
        for e in range(group_edge_start[g], group_edge_start[g + 1]):
            ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
            # Edge a-b straddles the line c-p (half-open rule at vertices) ...
            oa = (px - cx) * (ay - cy) - (py - cy) * (ax - cx)
            ob = (px - cx) * (by - cy) - (py - cy) * (bx - cx)
            if (oa > 0.0) == (ob > 0.0):
                continue
            # ... and c, p lie on opposite sides of the edge's line.
            oc = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
            op = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
            if (oc > 0.0 and op < 0.0) or (oc < 0.0 and op > 0.0):
                parity ^= 1
        if group_inside[g] ^ parity:
            return True
    return False


@dataclass(frozen=True)
class ExactDrivableArea:
    """A drivable-area raster whose boundary cells are decided exactly by the polygons.

    Attributes:
        raster: the underlying raster (cell-centre rule).
        state: (H, W) uint8: 0 off-road, 1 drivable, 2 boundary (decided per point).
        skip_code: (H, W) uint8: 0 off-road, 1 boundary, v >= 2 drivable whose chessboard
            distance to the nearest cell of another state is v - 1 cells (capped at 254).
        cells: (B,) sorted linear indices ``row * W + col`` of the boundary cells.
        base: (B,) 1 where the cell's reference point lies in a polygon with no edge near it.
        group_start: (B + 1,) per boundary cell, its range of (cell, polygon) groups.
        group_inside: (G,) 1 where the cell's reference point lies in the group's polygon.
        group_edge_start: (G + 1,) per group, its range of rows in ``edges``.
        edges: (E, 4) float64 edges ``ax, ay, bx, by`` of each group.
    """

    raster: DrivableAreaRaster
    state: NDArrayUInt8
    skip_code: NDArrayUInt8
    cells: NDArrayInt
    base: NDArrayUInt8
    group_start: NDArrayInt
    group_inside: NDArrayUInt8
    group_edge_start: NDArrayInt
    edges: NDArrayFloat64

    @classmethod
    def from_polygons(
        cls, polygons: Sequence[NDArrayFloat], raster: DrivableAreaRaster
    ) -> ExactDrivableArea:
        """Mark the boundary cells of ``raster`` and index the edges near each.

        Args:
            polygons: (P_i, 2) drivable-area rings (as rasterized into ``raster``).
            raster: their raster.

        Returns:
            The exact drivable area.
        """
        res, x0, y0 = raster.resolution_m, raster.x0, raster.y0
        h, w = raster.grid.shape
        rings = [np.asarray(p, dtype=np.float64)[:, :2] for p in polygons]
        edge_list, poly_list = [], []
        for k, ring in enumerate(rings):
            closed = ring if np.array_equal(ring[0], ring[-1]) else np.vstack([ring, ring[:1]])
            edge_list.append(np.hstack([closed[:-1], closed[1:]]))
            poly_list.append(np.full(len(closed) - 1, k, dtype=np.int64))
        all_edges = np.ascontiguousarray(np.vstack(edge_list)) if edge_list else np.zeros((0, 4))
        edge_poly = np.concatenate(poly_list) if poly_list else np.zeros(0, dtype=np.int64)
        dummy = np.zeros(0, dtype=np.int64)
        n = edge_cells(all_edges, x0, y0, res, h, w, False, dummy, dummy)
        cell_of = np.empty(n, dtype=np.int64)
        edge_of = np.empty(n, dtype=np.int64)
        edge_cells(all_edges, x0, y0, res, h, w, True, cell_of, edge_of)
        poly_of = edge_poly[edge_of]
        order = np.lexsort((edge_of, poly_of, cell_of))
        cell_of, edge_of, poly_of = cell_of[order], edge_of[order], poly_of[order]
        cells, cell_first = np.unique(cell_of, return_index=True)
        key = cell_of * max(1, len(rings)) + poly_of
        new_group = np.ones(n, dtype=bool)
        new_group[1:] = key[1:] != key[:-1]
        group_first = np.flatnonzero(new_group)
        group_cell = np.searchsorted(cells, cell_of[group_first])
        group_poly = poly_of[group_first]
        group_start = np.searchsorted(group_first, cell_first).astype(np.int64)
        group_start = np.append(group_start, len(group_first)).astype(np.int64)
        group_edge_start = np.append(group_first, n).astype(np.int64)
        centres_x = x0 + (cells % w + REF_FX) * res
        centres_y = y0 + (cells // w + REF_FY) * res
        # Which polygons contain each boundary cell's reference point (exact, shapely).
        shapes = [shapely.Polygon(r) for r in rings]
        in_poly = np.zeros((len(cells), 0), dtype=bool)
        if shapes and len(cells):
            in_poly = np.stack(
                [shapely.contains_xy(s, centres_x, centres_y) for s in shapes], axis=1
            )
        group_inside = (
            in_poly[group_cell, group_poly].astype(np.uint8)
            if len(group_first)
            else np.zeros(0, np.uint8)
        )
        touching = np.zeros_like(in_poly)
        if len(group_first):
            touching[group_cell, group_poly] = True
        base: NDArrayUInt8 = np.asarray((in_poly & ~touching).any(axis=1), dtype=np.uint8)
        state = raster.grid.copy()
        state.reshape(-1)[cells] = STATE_BOUNDARY
        return cls(
            raster=raster,
            state=state,
            skip_code=make_skip_code(state),
            cells=cells.astype(np.int64),
            base=base,
            group_start=group_start,
            group_inside=group_inside,
            group_edge_start=group_edge_start,
            edges=np.ascontiguousarray(all_edges[edge_of]),
        )

    @staticmethod
    def build_bytes(polygons: Sequence[NDArrayFloat], resolution_m: float) -> int:
        """Bytes of the per-cell arrays :meth:`from_polygons` builds (allocates nothing).

        Args:
            polygons: (P_i, 2) drivable-area rings.
            resolution_m: the raster's cell size in metres.

        Returns:
            ``H * W * BUILD_BYTES_PER_CELL`` for the raster :func:`raster_shape` gives.

        Raises:
            TrajectoryArrayError: bad resolution or polygons (as the raster raises).
        """
        height, width = raster_shape(polygons, resolution_m)
        return height * width * BUILD_BYTES_PER_CELL

    @classmethod
    def from_map(cls, vector_map: VectorMap, resolution_m: float) -> ExactDrivableArea:
        """Rasterize a map's drivable areas and mark the boundary cells."""
        raster = DrivableAreaRaster.from_map(vector_map, resolution_m)
        return cls.from_polygons(vector_map.drivable_areas, raster)

    @property
    def index(self) -> BoundaryIndex:
        """The boundary-cell arrays the kernels read (:data:`BoundaryIndex`)."""
        return (
            self.cells,
            self.base,
            self.group_start,
            self.group_inside,
            self.group_edge_start,
            self.edges,
        )

    def contains(self, points: NDArrayFloat) -> NDArrayBool:
        """Exact: whether points lie in the union of the drivable areas.

        Args:
            points: (..., 2) map-frame points.

        Returns:
            (...) bool.
        """
        pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2))
        r = self.raster
        mask = _contains_kernel(pts, self.state, r.x0, r.y0, r.resolution_m, self.index)
        return np.asarray(mask, dtype=bool).reshape(np.shape(points)[:-1])


@nb.njit(cache=True)
def _contains_kernel(
    pts: NDArrayFloat64,
    state: NDArrayUInt8,
    x0: float,
    y0: float,
    res: float,
    index: BoundaryIndex,
) -> NDArrayBool:  # pragma: no cover - numba
    h, w = state.shape
    inv = 1.0 / res
    out = np.empty(pts.shape[0], dtype=np.bool_)
    for i in range(pts.shape[0]):
        px, py = pts[i, 0], pts[i, 1]
        row, col = point_cell(px, py, x0, y0, inv, h, w)
        if row < 0:
            out[i] = False
            continue
        st = state[row, col]
        if st == STATE_BOUNDARY:
            out[i] = boundary_on_road(px, py, row, col, w, x0, y0, res, index)
        else:
            out[i] = st == STATE_ON
    return out


def polygons_contain(polygons: Sequence[NDArrayFloat], points: NDArrayFloat) -> NDArrayBool:
    """The definition itself, without a raster: points in the union of the rings (shapely).

    What :class:`ExactDrivableArea` decides, for a few points where building the raster is not
    worth it (a test checks they agree). Each ring is a shapely ``Polygon``, as
    :meth:`ExactDrivableArea.from_polygons` decides its boundary cells' reference points.

    Args:
        polygons: (P_i, 2) (or (P_i, 3)) drivable-area rings in the map frame.
        points: (..., 2) map-frame points.

    Returns:
        (...) bool.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    out = np.zeros(pts.shape[0], dtype=bool)
    for ring in polygons:
        out |= shapely.contains_xy(shapely.Polygon(np.asarray(ring)[:, :2]), pts[:, 0], pts[:, 1])
    return out.reshape(np.shape(points)[:-1])


def dac(mask: NDArrayBool) -> float:
    """DAC = (|T'| - n) / |T'| of a compliance mask (the paper's DAC equation).

    Args:
        mask: (K,) bool compliance mask, K >= 1.

    Returns:
        The compliant share in [0, 1].

    Raises:
        TrajectoryArrayError: empty or non-1-D mask.
    """
    m = np.asarray(mask)
    if m.ndim != 1 or m.size == 0:
        raise TrajectoryArrayError(f"mask: expected a non-empty (K,) mask, got shape {m.shape}")
    return float(np.count_nonzero(m)) / m.size
