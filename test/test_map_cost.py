"""The map cost bound (issue 27): its counts bound what the map build really does.

Each bound of :func:`trajset_ros.argoverse.map_cost.map_cost` is compared with the kernel's own
count (``dac.boundary.edge_cells``, the grown rings of ``dac.margin``) on real and hostile
maps, and the maps the issue names are refused by the scan as by the node.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.hostile_maps import (
    overlapping_squares_map_json,
    square_map_json,
    star_map_json,
)

from trajset_ros.argoverse.map_cost import (
    BOUNDARY_RADIUS_CELLS,
    MARGIN_QUAD_SEGMENTS,
    map_cost,
    map_cost_problem,
)
from trajset_ros.argoverse.scan import SKIP_BAD_MAP, read_scenario
from trajset_ros.argoverse.scenarios import find_scenarios
from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.dac.boundary import edge_cells
from trajset_ros.dac.margin import QUAD_SEGMENTS, grown_rings
from trajset_ros.dac.raster import DrivableAreaRaster


def _edges(rings: list[np.ndarray]) -> np.ndarray:
    parts = []
    for ring in rings:
        r = np.asarray(ring, dtype=np.float64)[:, :2]
        closed = r if np.array_equal(r[0], r[-1]) else np.vstack([r, r[:1]])
        parts.append(np.hstack([closed[:-1], closed[1:]]))
    return np.ascontiguousarray(np.vstack(parts))


def _real_entries(rings: list[np.ndarray], res: float) -> tuple[int, int]:
    """(entries, distinct cells) as ``ExactDrivableArea.from_polygons`` finds them."""
    raster = DrivableAreaRaster.from_polygons(rings, res)
    h, w = raster.grid.shape
    edges = _edges(rings)
    dummy = np.zeros(0, dtype=np.int64)
    n = edge_cells(edges, raster.x0, raster.y0, res, h, w, False, dummy, dummy)
    cell = np.empty(n, dtype=np.int64)
    edge = np.empty(n, dtype=np.int64)
    edge_cells(edges, raster.x0, raster.y0, res, h, w, True, cell, edge)
    return n, len(np.unique(cell))


def test_constants_are_the_kernels() -> None:
    assert MARGIN_QUAD_SEGMENTS == QUAD_SEGMENTS
    # edge_cells' radius: a cell half a diagonal (0.7071) away is found, one 0.7073 away not.
    edges = np.array([[0.0, 0.0, 10.0, 0.0]])
    dummy = np.zeros(0, dtype=np.int64)
    for offset, found in ((0.7071, 1), (BOUNDARY_RADIUS_CELLS + 1e-4, 0)):
        # one cell of width 1 whose centre lies `offset` above the edge's middle
        n = edge_cells(edges, 4.5, offset - 0.5, 1.0, 1, 1, False, dummy, dummy)
        assert n == found, offset


@pytest.mark.parametrize(
    ("name", "margin"),
    [
        ("fixture", 0.0),
        ("fixture", 0.5),
        ("square", 0.0),
        ("star", 0.0),
        ("squares", 0.0),
        ("squares", 1.0),
    ],
)
def test_bounds_hold_against_the_kernels_counts(
    fixture_map_path: Path, name: str, margin: float
) -> None:
    vm = VectorMap.from_file(fixture_map_path)
    data = {
        "fixture": None,
        "square": square_map_json(vm, 300.0),
        "star": star_map_json(vm, 12, 300.0),
        "squares": overlapping_squares_map_json(vm, 6, 120.0, 20.0),
    }[name]
    v = vm if data is None else VectorMap.from_json(data)
    res = 0.1
    cost = map_cost(v, res, margin)
    rings = grown_rings(v.drivable_areas, margin)
    entries, cells = _real_entries(rings, res)
    assert entries <= cost.boundary_entries
    assert cells <= cost.boundary_cells
    assert cells * len(rings) <= cost.union_tests or len(rings) > cost.polygons
    assert sum(len(r) for r in rings) <= cost.vertices
    assert cost.boundary_entries <= 3 * max(entries, 1000)  # a bound, not a wild guess


def test_issue_maps_are_refused_and_real_maps_pass(fixture_map_path: Path) -> None:
    vm = VectorMap.from_file(fixture_map_path)
    assert map_cost_problem(vm, 0.1) is None
    assert map_cost_problem(VectorMap.from_json(square_map_json(vm, 900.0)), 0.1) is None
    star = VectorMap.from_json(star_map_json(vm), source="star")
    assert "cells to search for boundary cells at 0.1 m" in str(map_cost_problem(star, 0.1))
    squares = VectorMap.from_json(overlapping_squares_map_json(vm), source="squares")
    assert "map cost bound" in str(map_cost_problem(squares, 0.1))
    assert map_cost_problem(squares, 0.1, dac_enabled=False) is None  # lanes alone are cheap


def test_the_scan_skips_a_costly_map(
    fixture_map_path: Path, av2_root: Path, tmp_path: Path
) -> None:
    import shutil

    vm = VectorMap.from_file(fixture_map_path)
    files = find_scenarios(av2_root)[0]
    scene = tmp_path / files.parquet_path.parent.name
    scene.mkdir()
    shutil.copy(files.parquet_path, scene / files.parquet_path.name)
    (scene / files.map_path.name).write_bytes(star_map_json(vm))
    record = read_scenario(find_scenarios(scene)[0])
    assert record.skip_reason == SKIP_BAD_MAP and "map cost bound" in str(record.error)


def test_a_margin_over_dense_vertices_is_refused(fixture_map_path: Path) -> None:
    """GEOS's buffer of a ring whose vertices crowd within the margin does quadratic work
    (a 1,000-vertex star meeting within 2 m: 5 s); real maps stay far below the bound."""
    vm = VectorMap.from_file(fixture_map_path)
    assert map_cost(vm, 0.1, 2.0).margin_vertex_pairs < 5_000
    assert map_cost_problem(vm, 0.1, 2.0) is None
    dense = VectorMap.from_json(star_map_json(vm, 500, 300.0), source="dense")
    assert map_cost_problem(dense, 0.5, 0.0) is None  # no margin: no buffer, admitted
    assert "pairs of vertices within twice the 2 m margin" in str(map_cost_problem(dense, 0.5, 2.0))
