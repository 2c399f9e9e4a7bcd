"""The raster with exact boundary cells agrees with shapely containment point for point."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.ndimage import distance_transform_cdt
from support.fixture_map import drivable_union
from support.motion_profiles import generate_futures

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.geometry import to_map_frame
from trajset_ros.dac.boundary import (
    CLEARANCE_CAP,
    CODE_BOUNDARY,
    CODE_OFF,
    STATE_BOUNDARY,
    STATE_OFF,
    STATE_ON,
)
from trajset_ros.dac.exact import ExactDrivableArea, polygons_contain
from trajset_ros.dac.pose_kernel import arc_lengths, dac_mask_exact_at_pose
from trajset_ros.dac.raster import DrivableAreaRaster
from trajset_ros.dac.reference import dac_mask_exact_at_pose_per_point, dac_mask_shapely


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
        assert len(area.cells) > 0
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
        want = dac_mask_shapely(vm.drivable_areas, to_map_frame(local, np.array(xy), yaw))
        np.testing.assert_array_equal(got, want)


def _chessboard_reference(state: np.ndarray) -> np.ndarray:
    """Chessboard distance to the nearest non-drivable cell, the grid's outside included."""
    padded = np.pad(state == STATE_ON, 1, constant_values=False)
    return np.asarray(distance_transform_cdt(padded, metric="chessboard"))[1:-1, 1:-1]


@given(polys=polygons(), res=st.sampled_from([0.1, 0.25, 0.5]))
@settings(max_examples=25, deadline=None)
def test_skip_code_is_state_and_chessboard_clearance(polys: list[np.ndarray], res: float) -> None:
    area = _area(polys, res)
    code, state = area.skip_code.astype(np.int64), area.state
    assert np.all(code[state == STATE_OFF] == CODE_OFF)
    assert np.all(code[state == STATE_BOUNDARY] == CODE_BOUNDARY)
    on = state == STATE_ON
    want = np.minimum(_chessboard_reference(state), CLEARANCE_CAP) + 1
    np.testing.assert_array_equal(code[on], want[on])


def test_skip_code_on_the_fixture_map(fixture_map_path: Path) -> None:
    area = ExactDrivableArea.from_map(VectorMap.from_file(fixture_map_path), 0.1)
    on = area.state == STATE_ON
    want = np.minimum(_chessboard_reference(area.state), CLEARANCE_CAP) + 1
    np.testing.assert_array_equal(area.skip_code[on], want[on])
    assert int(area.skip_code[on].max()) > 20  # wide roads: real skips, not a degenerate code


def test_arc_lengths() -> None:
    traj = np.array([[[0.0, 0.0], [3.0, 4.0], [3.0, 4.0], [0.0, 0.0]]], dtype=np.float32)
    np.testing.assert_allclose(arc_lengths(traj), [[0.0, 5.0, 5.0, 10.0]])


def test_skipping_kernel_equals_the_per_point_kernel_on_the_fixture_map(
    fixture_map_path: Path,
) -> None:
    """Many poses over the map (on lanes, near edges, off the map): identical masks."""
    vm = VectorMap.from_file(fixture_map_path)
    area = ExactDrivableArea.from_map(vm, 0.1)
    local = generate_futures(2000, seed=21)
    arc = arc_lengths(local)
    rng = np.random.default_rng(4)
    lanes = list(vm.lanes.values())
    kept = 0
    for k in range(60):
        lane = lanes[int(rng.integers(len(lanes)))]
        j = int(rng.integers(len(lane.centerline) - 1))
        p, q = lane.centerline[j], lane.centerline[j + 1]
        xy = p + rng.normal(scale=1.5 if k % 3 else 4.0, size=2)
        yaw = math.atan2(q[1] - p[1], q[0] - p[0]) + rng.normal(scale=0.3)
        got = dac_mask_exact_at_pose(area, local, xy[0], xy[1], yaw, arc)
        want = dac_mask_exact_at_pose_per_point(area, local, xy[0], xy[1], yaw)
        np.testing.assert_array_equal(got, want)
        kept += int(got.sum())
    assert 0 < kept < 60 * len(local)  # both outcomes exercised
    np.testing.assert_array_equal(  # without a precomputed arc: the same
        dac_mask_exact_at_pose(area, local[:300], -421.92, 1445.48, 1.4896),
        dac_mask_exact_at_pose_per_point(area, local[:300], -421.92, 1445.48, 1.4896),
    )


@given(polys=polygons(), res=st.sampled_from([0.1, 0.2, 0.5]), seed=st.integers(0, 99))
@settings(max_examples=30, deadline=None)
def test_skipping_kernel_equals_the_shapely_reference(
    polys: list[np.ndarray], res: float, seed: int
) -> None:
    """Random polygons and random trajectories near them: the exact mask, skips and all."""
    area = _area(polys, res)
    rng = np.random.default_rng(seed)
    centre = np.vstack(polys).mean(axis=0)
    local = generate_futures(400, seed=seed) * rng.uniform(0.05, 0.4)
    boundary = shapely.union_all([shapely.Polygon(p) for p in polys]).boundary
    for _ in range(3):
        x, y = centre + rng.normal(scale=3.0, size=2)
        yaw = float(rng.uniform(-math.pi, math.pi))
        got = dac_mask_exact_at_pose(area, local, x, y, yaw)
        placed = to_map_frame(local, np.array([x, y]), yaw)
        pts = placed.reshape(-1, 2)
        clear = (shapely.distance(boundary, shapely.points(pts)) > 1e-9).reshape(placed.shape[:2])
        rows = clear.all(axis=1)  # anchors with no point on the boundary itself
        want = dac_mask_shapely(polys, placed)
        np.testing.assert_array_equal(got[rows], want[rows])


def test_polygons_contain_is_the_exact_area_without_a_raster(fixture_map_path: Path) -> None:
    vm = VectorMap.from_file(fixture_map_path)
    area = ExactDrivableArea.from_map(vm, 0.1)
    rng = np.random.default_rng(3)
    b = np.concatenate(
        [np.vstack(vm.drivable_areas)[:, :2].min(0), np.vstack(vm.drivable_areas)[:, :2].max(0)]
    )
    pts = rng.uniform(b[:2] - 5.0, b[2:] + 5.0, size=(20_000, 2))
    pts = np.vstack([pts, _near_edges(area, 10_000, 0.05, seed=4)])  # where the raster is not
    got = polygons_contain(vm.drivable_areas, pts)
    np.testing.assert_array_equal(got, area.contains(pts))
    assert 0 < got.sum() < len(got)
    assert polygons_contain(vm.drivable_areas, pts[:3].reshape(3, 2)).shape == (3,)
