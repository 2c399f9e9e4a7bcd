"""What building a map's state will cost, counted from the parsed map before any of it is done.

The raster bound (``serve.map_state.MAX_MAP_RASTER_BYTES``) counts the raster's cells only. The
exact drivable area (``dac.exact.ExactDrivableArea.from_polygons``) also searches, for every
polygon edge, the cells of the edge's bounding box for those within half a cell diagonal
(``dac.boundary.edge_cells``, run twice: count, then fill), keeps a (cell, edge) index of them,
and decides every boundary cell's reference point in every polygon (shapely, exact): the union
of the polygons, one test per (boundary cell, polygon) pair. A 2,000-spike star has few
vertices but long slanted edges whose boxes hold billions of cells; 500 overlapping squares
have few cells per edge but 500 polygons for each boundary cell. :func:`map_cost` bounds each
of these from the vertices alone (numpy over the edges, no allocation per cell), and
:func:`map_cost_problem` names the first limit a map breaks. The limits and the peak memory
they admit are in ``docs/limits.md``; ``test/test_map_cost.py`` checks that the bounds hold
against the kernels' own counts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.array_types import NDArrayFloat, NDArrayInt

BOUNDARY_RADIUS_CELLS: Final[float] = 0.7072
"""Radius (in cells) of the boundary-cell search around an edge (``dac.boundary.edge_cells``:
half a cell diagonal plus slack)."""
MARGIN_QUAD_SEGMENTS: Final[int] = 8
"""Segments per quarter circle of a grown ring's arcs (``dac.margin.QUAD_SEGMENTS``)."""

SCAN_RESOLUTION_M: Final[float] = 0.1
"""Cell size the dataset scan (``argoverse.scan``) checks the bound at: the DAC default
(``dac.raster.DEFAULT_RESOLUTION_M``), so that no later stage (the builder's DAC, evaluation)
meets a map the node would refuse at its default."""
MAX_LANES: Final[int] = 20_000
"""Lane segments of one map (an AV2 scenario's map crop has 50-300; a city log map 1k-5k)."""
MAX_LANE_POINTS: Final[int] = 2_000_000
"""Centerline and boundary points of all lanes together."""
MAX_POLYGON_VERTICES: Final[int] = 500_000
"""Drivable-area vertices of one map (AV2 maps: hundreds to a few thousand)."""
MAX_EDGE_SCAN_CELLS: Final[int] = 200_000_000
"""Cells the boundary search visits over all edges' boxes (each pass 1-3 ns per cell)."""
MAX_BOUNDARY_ENTRIES: Final[int] = 3_000_000
"""(cell, edge) pairs of the boundary index, about :data:`BYTES_PER_ENTRY` each while built."""
MAX_UNION_TESTS: Final[int] = 30_000_000
"""(boundary cell, polygon) containment tests: the exact union at every boundary cell."""
MAX_MARGIN_VERTEX_PAIRS: Final[int] = 50_000
"""Pairs of one ring's vertices within about twice the margin of each other (with a margin):
where the offset arcs of a buffer overlap, GEOS's buffer (``dac.margin``) does quadratic work
(an 880-vertex star whose spikes meet within 2 m: 4 s). AV2 maps: 2k-10k."""
BYTES_PER_ENTRY: Final[int] = 112
"""Peak bytes per boundary entry while the index is built (cell, edge, polygon ids, sort
order and key as int64, the edge's four float64 coordinates, flags)."""
BYTES_PER_UNION_TEST: Final[int] = 3
"""Peak bytes per containment test (each polygon's answers, the stacked matrix, the touching
mask)."""


@dataclass(frozen=True)
class MapCost:
    """Upper bounds of the work a map's state build does (module docstring).

    Attributes:
        lanes: lane segments (the lane graph's nodes).
        lane_points: centerline and boundary points of all lanes.
        polygons: drivable-area rings (after growing by the margin: as many).
        vertices: their vertices (after growing: arcs included).
        edge_scan_cells: cells the boundary search visits, over all edges' boxes (one pass).
        boundary_entries: (cell, edge) pairs within the search radius.
        boundary_cells: distinct boundary cells (at most the entries, at most the raster).
        union_tests: boundary cells x polygons, the exact containment tests.
        margin_vertex_pairs: per ring, pairs of vertices within about twice the margin of
            each other (0 without a margin): the overlap the buffer of each ring resolves.
    """

    lanes: int
    lane_points: int
    polygons: int
    vertices: int
    edge_scan_cells: int
    boundary_entries: int
    boundary_cells: int
    union_tests: int
    margin_vertex_pairs: int = 0

    @property
    def index_bytes(self) -> int:
        """Peak bytes of the boundary index and the union tests (the raster's are apart)."""
        return self.boundary_entries * BYTES_PER_ENTRY + self.union_tests * BYTES_PER_UNION_TEST


def _arc_edges(e: NDArrayFloat, ring_of: NDArrayInt, n_rings: int) -> int:
    """Edges the arcs of rings grown by a margin add.

    Each ring's convex turning in quarter circles of :data:`MARGIN_QUAD_SEGMENTS` segments,
    plus two per vertex and eight per ring (the buffer's rounding).

    Args:
        e: (E, 2) edge vectors of all rings, ring after ring.
        ring_of: (E,) the ring of each edge.
        n_rings: number of rings.
    """
    starts = np.flatnonzero(np.r_[True, ring_of[1:] != ring_of[:-1]])
    nxt_idx = np.arange(1, len(e) + 1)
    ends = np.r_[starts[1:], len(e)]
    nxt_idx[ends - 1] = starts  # each ring's last edge turns into its first
    nxt = e[nxt_idx]
    turn = np.arctan2(e[:, 0] * nxt[:, 1] - e[:, 1] * nxt[:, 0], np.sum(e * nxt, axis=1))
    total = np.bincount(ring_of, weights=turn, minlength=n_rings)
    sign = np.where(total[ring_of] >= 0.0, 1.0, -1.0)
    convex = float(np.sum(np.maximum(0.0, sign * turn)))
    return math.ceil(convex / (math.pi / 2) * MARGIN_QUAD_SEGMENTS) + 2 * len(e) + 8 * n_rings


def _edge_bounds(
    rings: Sequence[NDArrayFloat], resolution_m: float, margin_m: float
) -> tuple[int, int, int]:
    """(vertices, box cells, entries) over every edge of ``rings`` grown by ``margin_m``."""
    rad = BOUNDARY_RADIUS_CELLS
    pts = [np.asarray(r, dtype=np.float64)[:, :2] for r in rings if len(r)]
    if not pts:
        return 0, 0, 0
    closed = np.vstack([np.vstack([p, p[:1]]) for p in pts])
    ring_id = np.repeat(np.arange(len(pts)), [len(p) + 1 for p in pts])
    keep = ring_id[1:] == ring_id[:-1]  # edges within a ring, not from one ring to the next
    e = np.diff(closed, axis=0)[keep]
    ring_of = ring_id[1:][keep]
    d = np.abs(e) / resolution_m
    span_x, span_y = d[:, 0] + 2 * rad + 2, d[:, 1] + 2 * rad + 2
    box = float(np.sum(span_x * span_y))
    entries = float(np.sum(np.minimum(span_x * span_y, 3.0 * np.maximum(span_x, span_y))))
    vertices = len(e)
    if margin_m > 0.0:  # the grown rings: each convex vertex adds an arc of short edges
        arc_edges = _arc_edges(e, ring_of, len(pts))
        step = math.pi / 2 * margin_m / MARGIN_QUAD_SEGMENTS / resolution_m
        box += arc_edges * (step + 2 * rad + 2) ** 2
        entries += arc_edges * 3.0 * (step + 2 * rad + 2)
        vertices += arc_edges
    return vertices, math.ceil(box), math.ceil(entries)


def _close_vertex_pairs(rings: Sequence[NDArrayFloat], margin_m: float) -> int:
    """Per ring, the pairs of vertices in the same or neighbouring cells of side 2 * margin.

    Every pair of vertices closer than 2 * margin is counted (an upper bound of the pairs of
    overlapping offset arcs); the count is exact per cell, from the vertices alone.
    """
    cell = 2.0 * margin_m
    total = 0
    for ring in rings:
        pts = np.asarray(ring, dtype=np.float64)[:, :2]
        if len(pts) < 2:
            continue
        ij = np.floor((pts - pts.min(axis=0)) / cell).astype(np.int64)
        width = int(ij[:, 0].max()) + 3
        keys, counts = np.unique((ij[:, 1] + 1) * width + ij[:, 0] + 1, return_counts=True)
        near = np.zeros(len(keys), dtype=np.int64)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                other = keys + dy * width + dx
                pos = np.searchsorted(keys, other)
                hit = (pos < len(keys)) & (keys[np.minimum(pos, len(keys) - 1)] == other)
                near[hit] += counts[pos[hit]]
        total += int(np.sum(counts * near))
    return total


def map_cost(vector_map: VectorMap, resolution_m: float, margin_m: float = 0.0) -> MapCost:
    """Bound the work of building ``vector_map``'s lane graph and exact drivable area.

    Args:
        vector_map: the parsed map.
        resolution_m: the raster's cell size (> 0).
        margin_m: the margin the drivable area is grown by (>= 0).

    Returns:
        The bounds.
    """
    rings = vector_map.drivable_areas
    lane_points = sum(
        len(ln.centerline) + len(ln.left_boundary) + len(ln.right_boundary)
        for ln in vector_map.lanes.values()
    )
    vertices, box, entries = _edge_bounds(rings, resolution_m, margin_m)
    cells = entries
    if rings:
        pts = np.vstack([np.asarray(r, dtype=np.float64)[:, :2] for r in rings])
        size = (pts.max(axis=0) - pts.min(axis=0) + 2 * margin_m) / resolution_m + 2
        cells = min(entries, math.ceil(float(size[0]) * float(size[1])))
    return MapCost(
        lanes=len(vector_map.lanes),
        lane_points=lane_points,
        polygons=len(rings),
        vertices=vertices,
        edge_scan_cells=box,
        boundary_entries=entries,
        boundary_cells=cells,
        union_tests=cells * len(rings),
        margin_vertex_pairs=_close_vertex_pairs(rings, margin_m) if margin_m > 0 else 0,
    )


def map_cost_problem(
    vector_map: VectorMap, resolution_m: float, margin_m: float = 0.0, dac_enabled: bool = True
) -> str | None:
    """The first limit of this module the map's build would break (one line), else None.

    Args:
        vector_map: the parsed map.
        resolution_m: the raster's cell size.
        margin_m: the drivable area's margin.
        dac_enabled: whether the drivable area will be built (else the lanes alone count).
    """
    cost = map_cost(vector_map, resolution_m, margin_m)
    checks: list[tuple[str, int, int]] = [
        ("lane segments", cost.lanes, MAX_LANES),
        ("lane points", cost.lane_points, MAX_LANE_POINTS),
    ]
    if dac_enabled:
        checks += [
            ("drivable-area vertices", cost.vertices, MAX_POLYGON_VERTICES),
            ("cells to search for boundary cells", cost.edge_scan_cells, MAX_EDGE_SCAN_CELLS),
            ("boundary (cell, edge) pairs", cost.boundary_entries, MAX_BOUNDARY_ENTRIES),
            ("(boundary cell, polygon) union tests", cost.union_tests, MAX_UNION_TESTS),
            (
                f"pairs of vertices within twice the {margin_m:g} m margin",
                cost.margin_vertex_pairs,
                MAX_MARGIN_VERTEX_PAIRS,
            ),
        ]
    for what, value, limit in checks:
        if value > limit:
            at = f" at {resolution_m:g} m" if dac_enabled and "lane" not in what else ""
            return (
                f"{vector_map.source}: building this map would take {value:,} {what}{at}, "
                f"beyond the map cost bound of {limit:,} (docs/limits.md)"
            )
    return None
