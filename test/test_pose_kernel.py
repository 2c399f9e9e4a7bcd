"""The one-pass DAC kernel: test and write the kept anchors, against the two-pass reference.

The reference is what the serving core did before the pass was fused: the compliance mask
(``dac_mask_exact_at_pose``, itself checked against the per-point and shapely references in
test_drivable_exact.py), then the kept anchors placed by ``dac.placement.place_set`` (checked
against ``core.geometry.to_map_frame``); the buffers must be equal bit for bit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.fixture_map import POSES
from support.motion_profiles import generate_futures
from support.sets import write_fixture_sets

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.kernel_threads import kernel_pool
from trajset_ros.dac.exact import ExactDrivableArea
from trajset_ros.dac.margin import area_with_margin
from trajset_ros.dac.placement import place_set
from trajset_ros.dac.pose_kernel import (
    CLOUD_POINT_STEP,
    SKIP_SLACK_M,
    KeptAnchors,
    arc_lengths,
    dac_mask_exact_at_pose,
    kept_at_pose,
    outside_counts_at_pose,
    place_kept,
)
from trajset_ros.dac.prune import PruneRule, prune, prune_place
from trajset_ros.dac.reference import dac_mask_exact_at_pose_per_point, outside_counts_per_point
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.query import TrackQuery
from trajset_ros.serve.settings import ServiceSettings


@pytest.fixture(scope="module")
def area(fixture_map_path: Path) -> ExactDrivableArea:
    return ExactDrivableArea.from_map(VectorMap.from_file(fixture_map_path), 0.1)


@pytest.fixture(scope="module")
def local() -> np.ndarray:
    return generate_futures(1500, seed=21).astype(np.float32)


def _poses() -> list[tuple[float, float, float]]:
    """The fixture poses and rotated, shifted variants of them."""
    out = []
    for x, y, yaw, _ in POSES:
        for dyaw, dx in ((0.0, 0.0), (0.4, 1.5), (-2.0, -3.0), (3.1, 0.7)):
            out.append((x + dx, y - dx, yaw + dyaw))
    return out


def _reference(
    local: np.ndarray, ids: np.ndarray, pose: tuple[float, float, float], place: bool
) -> tuple[np.ndarray, np.ndarray]:
    """The kept anchors (M, T, 2) as place_set places them, and the cloud records."""
    kept = place_set(local[ids], *pose) if place else local[ids].astype(np.float32)
    rec = np.zeros(kept.shape[:2], dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("id", "<u4")])
    rec["x"], rec["y"], rec["id"] = kept[..., 0], kept[..., 1], ids[:, None]
    return kept, rec


def _check(got: KeptAnchors, local: np.ndarray, ids: np.ndarray, pose: tuple, place: bool) -> None:
    want_xy, want_rec = _reference(local, ids, pose, place)
    assert got.ids.dtype == np.uint32 and got.ids.tolist() == ids.tolist()
    xy = np.frombuffer(got.xy, dtype=np.float32).reshape(want_xy.shape)
    assert xy.tobytes() == want_xy.tobytes()  # bit for bit
    if got.cloud is not None:
        assert len(got.cloud) == ids.size * local.shape[1] * CLOUD_POINT_STEP
        assert bytes(got.cloud) == want_rec.tobytes()


@pytest.mark.parametrize("place", [True, False])
def test_kept_at_pose_equals_the_mask_then_the_placement(
    area: ExactDrivableArea, local: np.ndarray, place: bool
) -> None:
    arcs = arc_lengths(local)
    partial = 0
    for pose in _poses():
        mask = dac_mask_exact_at_pose(area, local, *pose, arcs)
        ids = np.flatnonzero(mask)
        partial += 0 < ids.size < local.shape[0]
        for cloud in (False, True):
            got = kept_at_pose(area, local, *pose, arcs, place=place, cloud=cloud)
            assert (got.cloud is not None) == cloud
            _check(got, local, ids, pose, place)
    assert partial >= 6  # the poses exercise both kept and dropped anchors


def test_split_passes_equal_one_pass(area: ExactDrivableArea, local: np.ndarray) -> None:
    pool = kernel_pool(3)
    assert pool is not None
    try:
        for pose in _poses()[:6]:
            one = kept_at_pose(area, local, *pose, cloud=True)
            split = kept_at_pose(area, local, *pose, cloud=True, pool=pool, parts=3)
            assert split.ids.tolist() == one.ids.tolist()
            assert split.xy == one.xy and split.cloud == one.cloud
    finally:
        pool.shutdown()


def test_prune_place_equals_prune_then_place_kept_with_and_without_fallback(
    fixture_map_path: Path, local: np.ndarray
) -> None:
    grown = area_with_margin(VectorMap.from_file(fixture_map_path).drivable_areas, 0.1, 1.0)
    fallbacks = 0
    for pose in _poses():
        for min_kept in (0, 100, 1400, 5000):
            rule = PruneRule(min_kept, margin_m=1.0)
            want = prune(grown, local, *pose, None, rule)
            got, kept = prune_place(grown, local, *pose, None, rule, cloud=True)
            assert (got.fallback, got.compliant) == (want.fallback, want.compliant)
            assert got.ids.tolist() == want.ids.tolist() == kept.ids.tolist()
            _check(kept, local, want.ids, pose, True)
            fallbacks += want.fallback
    assert fallbacks >= 6


def test_place_kept_writes_the_given_anchors_and_refuses_bad_ids(local: np.ndarray) -> None:
    ids = np.array([0, 5, 17, 1499])
    pose = (-421.0, 1445.0, 1.2)
    for place in (True, False):
        _check(place_kept(local, ids, pose, place, cloud=True), local, ids, pose, place)
    empty = place_kept(local, np.zeros(0, np.int64), pose, True, cloud=True)
    assert empty.ids.size == 0 and len(empty.xy) == 0 and empty.cloud is not None
    with pytest.raises(ValueError, match="outside a set of 1500"):
        place_kept(local, [1500], pose, True)
    with pytest.raises(ValueError, match="outside a set"):
        place_kept(local, [-1], pose, True)


def test_service_answers_carry_the_placed_kept_anchors(
    tmp_path: Path, fixture_map_path: Path
) -> None:
    svc = AnchorService.from_manifest(write_fixture_sets(tmp_path, 400), ServiceSettings())
    svc.install_map(svc.build_map_state(VectorMap.from_file(fixture_map_path)))
    for i, (x, y, yaw, _) in enumerate(POSES):
        r = svc.answer(TrackQuery(f"t{i}", "map", 1, x, y, yaw), cloud=True)
        assert r.valid and r.k_kept > 0 and r.cloud is not None
        want = place_set(r.local_set[r.anchor_ids], *r.pose)
        assert r.anchors.tobytes() == want.tobytes()
        assert len(r.cloud) == r.k_kept * 60 * CLOUD_POINT_STEP
        assert svc.answer(TrackQuery(f"t{i}", "map", 1, x, y, yaw)).cloud is None


def _vouched_by_the_pose(area: ExactDrivableArea, local: np.ndarray, x: float, y: float) -> int:
    """How many anchors the pose's own clearance keeps without a lookup (the kernel's rule)."""
    r = area.raster
    col, row = int((x - r.x0) / r.resolution_m), int((y - r.y0) / r.resolution_m)
    v = int(area.skip_code[row, col])
    vouch = (v - 2.0) * r.resolution_m - SKIP_SLACK_M
    bound = np.hypot(local[:, 0, 0], local[:, 0, 1]) + arc_lengths(local)[:, -1]
    return int(np.count_nonzero(bound < vouch)) if v > 1 else 0


@pytest.mark.parametrize("scale", [1.0, 0.2])  # 0.2: short anchors, most within the clearance
def test_anchors_within_the_poses_clearance_are_decided_as_the_exact_rule_does(
    fixture_map_path: Path, local: np.ndarray, scale: float
) -> None:
    """The pose's clearance vouches for whole anchors: masks and counts stay the reference's."""
    vm = VectorMap.from_file(fixture_map_path)
    short = (local * scale).astype(np.float32)
    arcs = arc_lengths(short)
    vouched = 0
    for margin in (0.0, 2.0):
        area = ExactDrivableArea.from_map(vm, 0.1)
        if margin:
            area = area_with_margin(vm.drivable_areas, 0.1, margin)
        for x, y, yaw in _poses():
            vouched += _vouched_by_the_pose(area, short, x, y)
            mask = dac_mask_exact_at_pose(area, short, x, y, yaw, arcs)
            assert (
                mask.tolist() == dac_mask_exact_at_pose_per_point(area, short, x, y, yaw).tolist()
            )
            counts = outside_counts_at_pose(area, short, x, y, yaw, arcs)
            assert counts.tolist() == outside_counts_per_point(area, short, x, y, yaw).tolist()
    assert vouched > (1000 if scale < 1.0 else 0)  # the rule was exercised
