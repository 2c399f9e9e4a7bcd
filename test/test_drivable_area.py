"""DAC: the raster, the exact kernel at a pose and shapely containment (square, real map)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.motion_profiles import generate_futures

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.geometry import to_map_frame
from trajset_ros.dac import raster as da
from trajset_ros.dac.exact import ExactDrivableArea, dac
from trajset_ros.dac.pose_kernel import dac_mask_exact_at_pose
from trajset_ros.dac.reference import dac_mask_shapely

FOCAL_XY = np.array([-421.92, 1445.48])
FOCAL_HEADING = 1.4896


def test_square_raster_is_exact_at_cell_centres() -> None:
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 5.0], [0.0, 5.0]])
    r = da.DrivableAreaRaster.from_polygons([square], resolution_m=0.5)
    assert r.grid.sum() == 20 * 10  # 10 m x 5 m at 0.5 m
    pts = np.array([[0.3, 0.3], [9.7, 4.7], [-0.3, 2.0], [10.3, 2.0], [5.0, 5.4], [1e6, 0.0]])
    assert r.contains(pts).tolist() == [True, True, False, False, False, False]
    # An L-shaped (concave) polygon and a second disjoint polygon: union.
    ell = np.array([[20, 0], [30, 0], [30, 2], [22, 2], [22, 10], [20, 10]], dtype=float)
    r2 = da.DrivableAreaRaster.from_polygons([square, ell], resolution_m=0.1)
    q = np.array([[21, 9], [25, 5], [29, 1], [5, 2]], dtype=float)
    assert r2.contains(q).tolist() == [True, False, True, True]
    assert r2.grid.sum() * 0.01 == pytest.approx(50 + 20 + 16, abs=1e-9)


def test_empty_polygons_everything_off_road() -> None:
    r = da.DrivableAreaRaster.from_polygons([])
    area = ExactDrivableArea.from_polygons([], r)
    trajs = np.zeros((3, 60, 2))
    assert not dac_mask_exact_at_pose(area, trajs, 0.0, 0.0, 0.0).any()
    assert not dac_mask_shapely([], trajs).any()


@pytest.fixture(scope="module")
def fixture_map(fixture_map_path: Path) -> VectorMap:
    return VectorMap.from_file(fixture_map_path)


def test_raster_agrees_with_shapely_on_real_map(fixture_map: VectorMap) -> None:
    raster = da.DrivableAreaRaster.from_map(fixture_map)
    # Area of the union: the fixture README measures 3,815.8 m^2.
    assert raster.grid.sum() * 0.01 == pytest.approx(3815.8, rel=0.005)
    local = generate_futures(3000, seed=9)
    traj_map = to_map_frame(local, FOCAL_XY, FOCAL_HEADING)
    cell_centre = raster.contains(traj_map).all(axis=1)
    exact = dac_mask_shapely(fixture_map.drivable_areas, traj_map)
    assert 0.1 < dac(exact) < 0.95  # a real mix of compliant and off-road trajectories
    assert (cell_centre != exact).mean() <= 0.005
    # The exact kernel at the pose equals shapely on the placed set.
    area = ExactDrivableArea.from_polygons(fixture_map.drivable_areas, raster)
    at_pose = dac_mask_exact_at_pose(area, local, *FOCAL_XY.tolist(), FOCAL_HEADING)
    np.testing.assert_array_equal(at_pose, exact)


def test_points_off_the_raster_are_off_road(fixture_map: VectorMap) -> None:
    area = ExactDrivableArea.from_map(fixture_map, da.DEFAULT_RESOLUTION_M)
    far = np.zeros((2, 60, 2))
    far[0] += 1e5
    far[1] -= 1e5
    assert not dac_mask_exact_at_pose(area, far, 0.0, 0.0, 0.0).any()
    assert not area.raster.contains(far).any()
    assert not dac_mask_shapely(fixture_map.drivable_areas, far).any()


def test_dac_bad_input() -> None:
    with pytest.raises(ValueError, match="mask"):
        dac(np.array([], bool))
    with pytest.raises(ValueError, match="trajectories_map"):
        dac_mask_shapely([], np.full((2, 60, 2), np.nan))
    with pytest.raises(ValueError, match="trajectories_map"):
        dac_mask_shapely([], np.zeros((2, 60)))
    with pytest.raises(ValueError, match="resolution_m"):
        da.DrivableAreaRaster.from_polygons([], resolution_m=0.0)
    with pytest.raises(ValueError, match=r"polygons\[0\]"):
        da.DrivableAreaRaster.from_polygons([np.zeros((2, 2))])
    assert dac(np.array([True, False, True, True])) == 0.75


def test_motion_profiles_are_vehicle_like() -> None:
    a = generate_futures(5000, seed=3)
    b = generate_futures(5000, seed=3)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (5000, 60, 2) and a.dtype == np.float32
    assert not np.array_equal(a, generate_futures(5000, seed=4))
    steps = np.diff(np.concatenate([np.zeros((5000, 1, 2)), a], axis=1), axis=1)
    speed = np.linalg.norm(steps, axis=-1) / 0.1
    mean_speed = speed.mean(axis=1)
    assert speed.max() < 25.0 + 2.0  # 25 m/s plus jitter
    assert (mean_speed < 0.5).mean() > 0.08  # stationary vehicles
    assert (mean_speed > 15).mean() > 0.1  # fast ones
    lateral = np.abs(a[:, -1, 1])
    assert (lateral > 10).mean() > 0.05  # turns
    assert (a[:, -1, 0] >= -1.0).mean() > 0.99  # vehicles do not drive backwards
    with pytest.raises(ValueError, match="n"):
        generate_futures(-1)
