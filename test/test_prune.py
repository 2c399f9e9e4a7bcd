"""The node's pruning rule (SPEC section 4): where the agent stands, the margin, the own region,
the outside counts, the min_kept fallback, and the ``dac_mode`` of each case."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from support.fixture_map import POSES, drivable_union, exact_inside
from support.motion_profiles import generate_futures
from support.off_road import off_road_pose
from support.sets import write_fixture_sets

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.cli.main import main
from trajset_ros.core.geometry import to_map_frame
from trajset_ros.dac.exact import ExactDrivableArea
from trajset_ros.dac.margin import QUAD_SEGMENTS, area_with_margin, grown_rings
from trajset_ros.dac.modes import (
    DAC_MODE_FALLBACK,
    DAC_MODE_MARGIN,
    DAC_MODE_OFF_ROAD_UNPRUNED,
    DAC_MODE_OWN_REGION,
    DAC_MODE_STRICT,
)
from trajset_ros.dac.placement import place_set
from trajset_ros.dac.pose_kernel import (
    arc_lengths,
    dac_mask_exact_at_pose,
    outside_counts_at_pose,
)
from trajset_ros.dac.prune import PruneRule, PruneRuleError, fewest_outside, prune, set_reach
from trajset_ros.dac.raster import DrivableAreaRaster
from trajset_ros.dac.reference import fewest_outside_reference, outside_counts_per_point
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.causes import REJECT_NO_COMPLIANT_ANCHOR
from trajset_ros.serve.query import TrackQuery
from trajset_ros.serve.result import AnchorResult
from trajset_ros.serve.settings import ServiceSettings, ServiceSettingsError

SQUARE = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]])
# A square with a 10 m cavity open through a 1 m slot: grown by 0.75 m, the slot closes and
# the cavity becomes a hole.
C_SHAPE = np.array(
    [
        [0, 0], [20, 0], [20, 20], [10.5, 20], [10.5, 15], [15, 15], [15, 5], [5, 5], [5, 15],
        [9.5, 15], [9.5, 20], [0, 20],
    ],
    dtype=np.float64,
)  # fmt: skip


@pytest.fixture(scope="module")
def fixture_map(fixture_map_path: Path) -> VectorMap:
    return VectorMap.from_file(fixture_map_path)


@pytest.fixture(scope="module")
def manifest(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_fixture_sets(tmp_path_factory.mktemp("prune_sets"))


def test_margin_zero_is_the_strict_area_byte_for_byte(fixture_map: VectorMap) -> None:
    strict = ExactDrivableArea.from_map(fixture_map, 0.1)
    zero = area_with_margin(fixture_map.drivable_areas, 0.1, 0.0)
    for name in ("state", "skip_code", "cells", "base", "group_start", "group_inside", "edges"):
        a, b = getattr(strict, name), getattr(zero, name)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
    local = generate_futures(400, seed=3).astype(np.float32)
    for x, y, yaw, _ in POSES:
        np.testing.assert_array_equal(
            dac_mask_exact_at_pose(zero, local, x, y, yaw),
            dac_mask_exact_at_pose(strict, local, x, y, yaw),
        )


@pytest.mark.parametrize("ring", [SQUARE, C_SHAPE], ids=["square", "c_shape"])
def test_a_margin_keeps_points_within_it_and_no_farther(ring: np.ndarray) -> None:
    margin = 0.75
    area = area_with_margin([ring], 0.1, margin)
    shape = shapely.Polygon(ring)
    rng = np.random.default_rng(0)
    pts = rng.uniform(-3.0, 24.0, size=(40_000, 2))
    dist = shapely.distance(shape, shapely.points(pts))
    # Round joins are chords of the true arc: a thin band below the margin is ambiguous.
    band = margin * (1.0 - math.cos(math.pi / (4 * QUAD_SEGMENTS))) + 1e-9
    clear = (dist < margin - band) | (dist > margin + 1e-9)
    np.testing.assert_array_equal(area.contains(pts)[clear], (dist <= margin)[clear])
    # Just outside the polygon, inside the margin: inside; beyond the margin: outside.
    assert area.contains(np.array([[20.3, 10.0], [-0.5, 10.0]])).all()
    assert not area.contains(np.array([[20.0 + margin + 0.05, 10.0]])).any()
    assert (
        not ExactDrivableArea.from_polygons([ring], DrivableAreaRaster.from_polygons([ring], 0.1))
        .contains(np.array([[21.3, 10.0]]))
        .any()
    )


def test_a_grown_ring_with_a_hole_is_cut_into_hole_free_pieces() -> None:
    grown = shapely.Polygon(C_SHAPE).buffer(0.75, quad_segs=QUAD_SEGMENTS)
    assert len(grown.interiors) == 1  # the case the cut exists for
    rings = grown_rings([C_SHAPE], 0.75)
    assert len(rings) >= 2
    pieces = [shapely.Polygon(r) for r in rings]
    assert all(p.is_valid and not p.interiors for p in pieces)
    assert shapely.union_all(pieces).symmetric_difference(grown).area < 1e-6
    hole = shapely.Polygon(grown.interiors[0]).representative_point()
    area = area_with_margin([C_SHAPE], 0.1, 0.75)
    assert not area.contains(np.array([[hole.x, hole.y]])).any()


def test_outside_counts_equal_the_plain_reference(fixture_map: VectorMap) -> None:
    local = generate_futures(600, seed=11).astype(np.float32)
    arcs = arc_lengths(local)
    for margin in (0.0, 1.0):
        area = area_with_margin(fixture_map.drivable_areas, 0.1, margin)
        for x, y, yaw, _ in POSES:
            got = outside_counts_at_pose(area, local, x, y, yaw, arcs)
            want = outside_counts_per_point(area, local, x, y, yaw)
            np.testing.assert_array_equal(got, want)
            np.testing.assert_array_equal(got == 0, dac_mask_exact_at_pose(area, local, x, y, yaw))
            assert 0 < np.count_nonzero(got) < len(got)


def test_min_kept_picks_the_fewest_outside_against_a_plain_sort() -> None:
    rng = np.random.default_rng(5)
    for _ in range(50):
        counts = rng.integers(0, 4, size=int(rng.integers(1, 40))).astype(np.int32)
        n = int(rng.integers(0, 50))
        assert fewest_outside(counts, n).tolist() == fewest_outside_reference(counts, n)


def test_prune_serves_the_survivors_or_the_fallback(fixture_map: VectorMap) -> None:
    area = ExactDrivableArea.from_map(fixture_map, 0.1)
    local = generate_futures(300, seed=2).astype(np.float32)
    x, y, yaw, _ = POSES[0]
    mask = dac_mask_exact_at_pose(area, local, x, y, yaw)
    n_in = int(mask.sum())
    strict = prune(area, local, x, y, yaw, None, PruneRule(0))
    assert not strict.fallback and strict.ids.tolist() == np.flatnonzero(mask).tolist()
    assert prune(area, local, x, y, yaw, None, PruneRule(n_in)).fallback is False
    more = prune(area, local, x, y, yaw, None, PruneRule(n_in + 7))
    counts = outside_counts_per_point(area, local, x, y, yaw)
    assert more.fallback and more.compliant == n_in
    assert more.ids.tolist() == fewest_outside_reference(counts, n_in + 7)
    assert set(np.flatnonzero(mask)) <= set(more.ids.tolist())
    assert prune(area, local, x, y, yaw, None, PruneRule(10**5)).ids.size == len(local)


def test_a_track_just_off_the_drivable_area_gets_min_kept_anchors_flagged(
    manifest: Path, fixture_map: VectorMap
) -> None:
    x, y, yaw = off_road_pose(fixture_map, 4.0)

    def answer(margin: float, min_kept: int) -> tuple[AnchorService, AnchorResult]:
        s = ServiceSettings(dac_margin_m=margin, dac_min_kept=min_kept, dac_off_road_unpruned=False)
        svc = AnchorService.from_manifest(manifest, s)
        svc.install_map(svc.build_map_state(fixture_map))
        q = TrackQuery(track_id="off", frame_id="map", stamp_ns=7, x=x, y=y, yaw=yaw, speed=3.0)
        return svc, svc.answer(q)

    _, strict = answer(0.0, 0)
    assert not strict.valid and strict.reason == REJECT_NO_COMPLIANT_ANCHOR
    assert strict.k_kept == 0
    svc, r = answer(0.0, 5)
    assert r.valid and r.dac_fallback and r.k_kept == 5 and r.dac == 0.0
    placed = to_map_frame(r.local_set, np.array([x, y]), yaw)
    assert not exact_inside(drivable_union(fixture_map), placed).any()
    state = svc.map_state
    assert state is not None and state.area is not None
    counts = outside_counts_per_point(state.area, r.local_set, x, y, yaw)
    assert r.anchor_ids.tolist() == fewest_outside_reference(counts, 5)
    _, wide = answer(5.0, 5)  # grown past the pose: anchors inside again, no fallback
    assert wide.valid and not wide.dac_fallback and wide.k_kept >= 5


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("dac_margin_m", -0.1),
        ("dac_margin_m", math.nan),
        ("dac_margin_m", 11.0),
        ("dac_min_kept", -1),
    ],
)
def test_settings_refuse_a_bad_margin_or_min_kept(field: str, value: float) -> None:
    with pytest.raises(ServiceSettingsError, match=f"^{field}:"):
        ServiceSettings(**{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize(("flag", "value"), [("--dac-margin", "-1"), ("--dac-min-kept", "-2")])
def test_evaluate_refuses_a_bad_pruning_flag_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], flag: str, value: str
) -> None:
    args = ["evaluate", str(tmp_path), "--manifest", str(tmp_path / "m"), "--out", str(tmp_path)]
    assert main([*args, flag, value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag in err[0] and "Traceback" not in err[0]


def test_an_agent_off_the_area_is_served_every_anchor(fixture_map: VectorMap) -> None:
    area = ExactDrivableArea.from_map(fixture_map, 0.1)
    local = generate_futures(300, seed=4).astype(np.float32)
    x, y, yaw = off_road_pose(fixture_map, 4.0)
    mask = dac_mask_exact_at_pose(area, local, x, y, yaw)
    rule = PruneRule(min_kept=100, off_road_unpruned=True)
    got = prune(area, local, x, y, yaw, None, rule)
    assert got.dac_mode == DAC_MODE_OFF_ROAD_UNPRUNED and not got.fallback
    assert got.ids.tolist() == list(range(len(local)))
    assert got.compliant == int(mask.sum()) < len(local)  # the DAC share stays the set's own
    # the same agent without step 1: the fallback pushes it onto the road
    old = prune(area, local, x, y, yaw, None, PruneRule(min_kept=100))
    assert old.dac_mode == DAC_MODE_FALLBACK and old.ids.size == 100
    # an agent on the area is pruned as before
    px, py, pyaw, _ = POSES[0]
    on = prune(area, local, px, py, pyaw, None, rule)
    want = prune(area, local, px, py, pyaw, None, PruneRule(min_kept=100))
    assert on.ids.tolist() == want.ids.tolist() and on.dac_mode == want.dac_mode


def test_own_region_keeps_the_anchors_that_stay_near_the_agent(fixture_map: VectorMap) -> None:
    area = ExactDrivableArea.from_map(fixture_map, 0.1)
    local = generate_futures(400, seed=6).astype(np.float32)
    reach = set_reach(local)
    np.testing.assert_allclose(reach, np.linalg.norm(local, axis=2).max(axis=1), rtol=1e-6)
    x, y, yaw = off_road_pose(fixture_map, 1.0)  # just off the edge, pruned (no step 1)
    mask = dac_mask_exact_at_pose(area, local, x, y, yaw)
    for radius in (3.0, 8.0):
        got = prune(area, local, x, y, yaw, None, PruneRule(own_radius_m=radius), reach)
        want = np.flatnonzero(mask | (reach <= radius))  # the plain rule
        assert got.ids.tolist() == want.tolist()
        assert got.dac_mode == DAC_MODE_OWN_REGION and got.compliant == int(mask.sum())
        again = prune(area, local, x, y, yaw, None, PruneRule(own_radius_m=radius))
        assert again.ids.tolist() == got.ids.tolist()  # reach computed when not given


def test_dac_mode_names_the_case_and_the_rule_refuses_bad_fields(fixture_map: VectorMap) -> None:
    local = generate_futures(200, seed=8).astype(np.float32)
    x, y, yaw, _ = POSES[0]
    strict = ExactDrivableArea.from_map(fixture_map, 0.1)
    grown = area_with_margin(fixture_map.drivable_areas, 0.1, 1.0)
    assert prune(strict, local, x, y, yaw, None, PruneRule()).dac_mode == DAC_MODE_STRICT
    margin = prune(grown, local, x, y, yaw, None, PruneRule(margin_m=1.0))
    assert margin.dac_mode == DAC_MODE_MARGIN
    with pytest.raises(PruneRuleError, match=r"^own_radius_m:"):
        PruneRule(own_radius_m=-1.0)
    with pytest.raises(PruneRuleError, match=r"^min_kept:"):
        PruneRule(min_kept=-1)
    with pytest.raises(ServiceSettingsError, match=r"^dac_own_radius_m:"):
        ServiceSettings(dac_own_radius_m=math.nan)


def test_the_service_serves_an_off_road_agent_every_anchor_by_default(
    manifest: Path, fixture_map: VectorMap
) -> None:
    x, y, yaw = off_road_pose(fixture_map, 4.0)
    svc = AnchorService.from_manifest(manifest, ServiceSettings())
    svc.install_map(svc.build_map_state(fixture_map))
    q = TrackQuery(track_id="parked", frame_id="map", stamp_ns=7, x=x, y=y, yaw=yaw, speed=0.0)
    r = svc.answer(q)
    assert r.valid and r.dac_mode == DAC_MODE_OFF_ROAD_UNPRUNED and not r.dac_fallback
    assert r.k_kept == r.k_total and r.anchors.shape == (r.k_total, 60, 2)
    np.testing.assert_array_equal(r.anchors, place_set(r.local_set, x, y, yaw))
