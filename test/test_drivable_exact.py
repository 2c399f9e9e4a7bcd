"""The raster with exact boundary cells agrees with shapely containment point for point."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import shapely
from anchor_fixtures import drivable_union
from hypothesis import given, settings
from hypothesis import strategies as st

from trajset_ros.drivable_area import DrivableAreaRaster, dac_mask_exact
from trajset_ros.drivable_exact import (
    ExactDrivableArea,
    dac_mask_exact_at_pose,
    place_and_prune_exact,
)
from trajset_ros.geometry import to_map_frame
from trajset_ros.motion_profiles import generate_futures
from trajset_ros.vector_map import VectorMap


def _area(polygons: list[np.ndarray], res: float) -> ExactDrivableArea:
    return ExactDrivableArea.from_polygons(
        polygons, DrivableAreaRaster.from_polygons(polygons, res)
    )


def _near_edges(area: ExactDrivableArea, n: int, scale: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    e = area.edges[rng.integers(0, len(area.edges), n)]
    t = rng.uniform(0.0, 1.0, (n, 1))
    on = e[:, :2] + t * (e[:, 2:] - e[:, :2])
    vertices = e[:, :2]
    return np.vstack(
        [on + rng.normal(scale=scale, size=(n, 2)), vertices + rng.normal(scale=scale, size=(n, 2))]
    )


def test_fixture_map_points_near_the_boundary(fixture_map_path: Path) -> None:
    vm = VectorMap.from_file(fixture_map_path)
    union = drivable_union(vm)
    for res in (0.1, 0.3):
        area = ExactDrivableArea.from_map(vm, res)
        assert area.num_boundary_cells > 0
        pts = _near_edges(area, 100_000, 0.05, seed=int(res * 10))
        np.testing.assert_array_equal(area.contains(pts), shapely.contains_xy(union, *pts.T))


def test_the_plain_raster_alone_is_not_exact_there(fixture_map_path: Path) -> None:
    """Why the boundary cells exist: the cell-centre rule misjudges points near edges."""
    vm = VectorMap.from_file(fixture_map_path)
    area = ExactDrivableArea.from_map(vm, 0.1)
    pts = _near_edges(area, 50_000, 0.05, seed=3)
    want = shapely.contains_xy(drivable_union(vm), *pts.T)
    assert (area.raster.contains(pts) != want).sum() > 0
    assert (area.contains(pts) != want).sum() == 0


@st.composite
def polygons(draw: st.DrawFn) -> list[np.ndarray]:
    """1-3 star-shaped (so simple) polygons with vertices on a 1 cm grid, as in AV2."""
    out = []
    for _ in range(draw(st.integers(1, 3))):
        n = draw(st.integers(3, 12))
        cx, cy = draw(st.floats(-20, 20)), draw(st.floats(-20, 20))
        angles = np.sort(
            np.array(draw(st.lists(st.floats(0, 2 * math.pi), min_size=n, max_size=n, unique=True)))
        )
        radii = np.array(draw(st.lists(st.floats(1.0, 8.0), min_size=n, max_size=n)))
        ring = np.column_stack([cx + radii * np.cos(angles), cy + radii * np.sin(angles)])
        ring = np.round(ring, 2)
        if shapely.Polygon(ring).is_valid and shapely.Polygon(ring).area > 0.5:
            out.append(ring)
    if not out:
        out.append(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 2.0], [0.0, 2.0]]))
    return out


@given(polys=polygons(), res=st.sampled_from([0.1, 0.2, 0.25, 0.5]), seed=st.integers(0, 99))
@settings(max_examples=40, deadline=None)
def test_random_polygons_agree_with_shapely(polys: list[np.ndarray], res: float, seed: int) -> None:
    area = _area(polys, res)
    union = shapely.union_all([shapely.Polygon(p) for p in polys])
    rng = np.random.default_rng(seed)
    lo, hi = np.vstack(polys).min(axis=0) - 1.0, np.vstack(polys).max(axis=0) + 1.0
    pts = np.vstack([rng.uniform(lo, hi, (2000, 2)), _near_edges(area, 1000, 0.02, seed)])
    # shapely's contains is False on the boundary itself; keep points clear of it by 1e-9 m.
    clear = shapely.distance(union.boundary, shapely.points(pts)) > 1e-9
    got, want = area.contains(pts)[clear], shapely.contains_xy(union, *pts[clear].T)
    np.testing.assert_array_equal(got, want)


def test_grid_aligned_vertices_and_touching_polygons() -> None:
    # Vertices exactly on 0.1 m cell centres and a shared edge between two polygons.
    a = np.array([[0.05, 0.05], [2.05, 0.05], [2.05, 1.05], [0.05, 1.05]])
    b = np.array([[2.05, 0.05], [4.05, 0.05], [4.05, 1.05], [2.05, 1.05]])
    area = _area([a, b], 0.1)
    union = shapely.union_all([shapely.Polygon(a), shapely.Polygon(b)])
    xs, ys = np.meshgrid(np.linspace(-0.3, 4.4, 471), np.linspace(-0.3, 1.4, 171))
    pts = np.column_stack([xs.ravel(), ys.ravel()]) + 1e-4
    clear = shapely.distance(union.boundary, shapely.points(pts)) > 1e-9
    np.testing.assert_array_equal(
        area.contains(pts)[clear], shapely.contains_xy(union, *pts[clear].T)
    )


def test_dac_at_pose_matches_the_shapely_reference(fixture_map_path: Path) -> None:
    vm = VectorMap.from_file(fixture_map_path)
    area = ExactDrivableArea.from_map(vm, 0.1)
    local = generate_futures(3000, seed=11)
    for xy, yaw in [((-421.92, 1445.48), 1.4896), ((-420.35, 1482.49), 1.5334)]:
        got = dac_mask_exact_at_pose(area, local, xy[0], xy[1], yaw)
        want = dac_mask_exact(vm.drivable_areas, to_map_frame(local, np.array(xy), yaw))
        np.testing.assert_array_equal(got, want)


def test_place_and_prune_returns_the_kept_anchors_placed(fixture_map_path: Path) -> None:
    vm = VectorMap.from_file(fixture_map_path)
    area = ExactDrivableArea.from_map(vm, 0.1)
    local = generate_futures(2000, seed=5)
    xy, yaw = (-421.92, 1445.48), 1.4896
    mask, placed = place_and_prune_exact(area, local, xy[0], xy[1], yaw)
    np.testing.assert_array_equal(mask, dac_mask_exact_at_pose(area, local, xy[0], xy[1], yaw))
    assert placed.dtype == np.float32 and placed.shape == (int(mask.sum()), 60, 2)
    want = to_map_frame(local[mask], np.array(xy), yaw)
    np.testing.assert_allclose(placed, want, rtol=0, atol=1e-3)
