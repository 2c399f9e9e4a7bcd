"""Benchmark: DAC mask of a 5,000 x 60 set on the real AV2 fixture map.

The set (support.motion_profiles, actor frame) is placed at the fixture's focal pose
(-421.92, 1445.48, heading 1.4896 rad) by the exact kernel (``dac.exact``, the node's and the
builder's). Same-run baselines: the same kernel looking up every point (``dac.reference``),
shapely ``contains_xy`` (exact, the reference), numpy indexing of the raster's cell centres, and
av2's ``get_raster_layer_points_boolean``
(forecasting maps carry no raster: the layer is built with av2's own
``DrivableAreaMapLayer.from_vector_data`` at av2's resolution and attached to the map object).
Also reports the raster build time for the fixture map (and the sensor log's city map), and
the tolerant pruning (``dac.margin``, ``dac.prune``): the exact area's build at margin 0 (the
same-run baseline) and ``--margin``, the mask kernel on the grown area, the outside-count pass
(the ``min_kept`` fallback) beside the mask pass, and ``prune`` with ``--min-kept``.

Usage: .venv/bin/python bench/dac.py [--set-size 5000] [--repeats 200] [--margin 0.25]
       [--min-kept 100]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from _figures import print_figures

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.geometry import to_map_frame
from trajset_ros.core.resources import fixtures_root
from trajset_ros.dac.exact import ExactDrivableArea, dac
from trajset_ros.dac.margin import map_area_with_margin
from trajset_ros.dac.pose_kernel import (
    arc_lengths,
    dac_mask_exact_at_pose,
    outside_counts_at_pose,
)
from trajset_ros.dac.prune import PruneRule, prune
from trajset_ros.dac.raster import DrivableAreaRaster
from trajset_ros.dac.reference import (
    dac_mask_exact_at_pose_per_point,
    dac_mask_shapely,
    outside_counts_per_point,
)
from trajset_ros.serve.settings import DEFAULT_DAC_MARGIN_M, DEFAULT_DAC_MIN_KEPT

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # test/support/
from support.motion_profiles import GENERATOR_NAME, generate_futures

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = fixtures_root()
SCENARIO = "0a1e6f0a-1817-4a98-b02e-db8c9327d151"
MAP_PATH = FIXTURES / "forecasting" / SCENARIO / f"log_map_archive_{SCENARIO}.json"
SENSOR_MAP_DIR = FIXTURES / "sensor" / "7fab2350-7eaf-3b7e-a39d-6937a4c1bede" / "map"
FOCAL_XY = np.array([-421.92, 1445.48])
FOCAL_HEADING = 1.4896


def timeit(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Median and min wall time in milliseconds."""
    fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times) * 1e3), float(np.min(times) * 1e3)


def tolerant_figures(
    vmap: VectorMap, local: np.ndarray, arc: np.ndarray, args: argparse.Namespace
) -> dict[str, object]:
    """Margin build and kernel cost, outside counts and prune (baseline: margin 0, mask pass)."""
    fx, fy, fh = float(FOCAL_XY[0]), float(FOCAL_XY[1]), float(FOCAL_HEADING)
    b0, _ = timeit(lambda: map_area_with_margin(vmap, args.resolution, 0.0), 3)
    bm, _ = timeit(lambda: map_area_with_margin(vmap, args.resolution, args.margin), 3)
    strict = map_area_with_margin(vmap, args.resolution, 0.0)
    grown = map_area_with_margin(vmap, args.resolution, args.margin)
    r = args.repeats
    m0, _ = timeit(lambda: dac_mask_exact_at_pose(strict, local, fx, fy, fh, arc), r)
    mm, _ = timeit(lambda: dac_mask_exact_at_pose(grown, local, fx, fy, fh, arc), r)
    cm, _ = timeit(lambda: outside_counts_at_pose(grown, local, fx, fy, fh, arc), r)
    rule = PruneRule(min_kept=args.min_kept)  # the strict area, then the fewest-outside fallback
    pm, _ = timeit(lambda: prune(grown, local, fx, fy, fh, arc, rule), r)
    counts = outside_counts_at_pose(grown, local, fx, fy, fh, arc)
    kept0 = int(dac_mask_exact_at_pose(strict, local, fx, fy, fh, arc).sum())
    keptm = int((counts == 0).sum())
    info: dict[str, object] = {
        "margin_m": args.margin,
        "min_kept": args.min_kept,
        "build_margin0_ms": round(b0, 1),
        "build_margin_ms": round(bm, 1),
        "mask_margin0_ms": round(m0, 4),
        "mask_margin_ms": round(mm, 4),
        "outside_counts_ms": round(cm, 4),
        "prune_ms": round(pm, 4),
        "kept_margin0": kept0,
        "kept_margin": keptm,
        "counts_equal_reference": bool(
            np.array_equal(counts, outside_counts_per_point(grown, local, fx, fy, fh))
        ),
    }
    print(
        f"margin {args.margin:g} m: area build {bm:.1f} ms (margin 0: {b0:.1f} ms); mask "
        f"{mm:.3f} ms (margin 0: {m0:.3f} ms), kept {keptm} (margin 0: {kept0}); outside counts "
        f"{cm:.3f} ms; prune(min_kept {args.min_kept}) {pm:.3f} ms; counts equal reference: "
        f"{info['counts_equal_reference']}"
    )
    return info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--set-size", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--resolution", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--margin", type=float, default=DEFAULT_DAC_MARGIN_M)
    ap.add_argument("--min-kept", type=int, default=DEFAULT_DAC_MIN_KEPT)
    args = ap.parse_args()

    vmap = VectorMap.from_file(MAP_PATH)
    DrivableAreaRaster.from_polygons(vmap.drivable_areas[:1], 1.0)  # JIT warm-up
    t = time.perf_counter()
    raster = DrivableAreaRaster.from_map(vmap, args.resolution)
    build_ms = (time.perf_counter() - t) * 1e3
    build_med, _ = timeit(lambda: DrivableAreaRaster.from_map(vmap, args.resolution), 10)
    print(
        f"fixture map raster {raster.grid.shape} at {args.resolution} m: "
        f"first build {build_ms:.1f} ms, median {build_med:.1f} ms"
    )
    sensor_info: dict[str, object] = {}
    sensor_maps = sorted(SENSOR_MAP_DIR.glob("log_map_archive_*.json"))
    if sensor_maps:
        smap = VectorMap.from_file(sensor_maps[0])
        s_med, _ = timeit(lambda: DrivableAreaRaster.from_map(smap, args.resolution), 3)
        sr = DrivableAreaRaster.from_map(smap, args.resolution)
        sensor_info = {
            "shape": list(sr.grid.shape),
            "polygons": len(smap.drivable_areas),
            "build_ms": round(s_med, 1),
        }
        print(
            f"sensor-log city map raster {sr.grid.shape} ({len(smap.drivable_areas)} "
            f"polygons): build {s_med:.1f} ms"
        )

    local = generate_futures(args.set_size, seed=args.seed)
    traj_map = to_map_frame(local, FOCAL_XY, FOCAL_HEADING)
    print(f"data: {GENERATOR_NAME}: {local.shape} placed at the focal pose")

    exact = dac_mask_shapely(vmap.drivable_areas, traj_map)
    fast = raster.contains(traj_map).all(axis=1)  # the raster's cell-centre rule alone
    disagree = float((fast != exact).mean())
    print(
        f"DAC exact {dac(exact):.4f}, raster cell centres {dac(fast):.4f}; "
        f"disagreement {disagree * 100:.3f}% of trajectories (target <= 0.5%)"
    )

    np_med, _ = timeit(lambda: raster.contains(traj_map).all(axis=1), max(10, args.repeats // 10))

    import shapely

    union = shapely.union_all([shapely.Polygon(p) for p in vmap.drivable_areas])
    shapely.prepare(union)
    xs, ys = traj_map[..., 0].ravel(), traj_map[..., 1].ravel()
    shp_med, _ = timeit(
        lambda: shapely.contains_xy(union, xs, ys).reshape(traj_map.shape[:2]).all(axis=1), 10
    )

    # The node's kernel: exact boundary cells, placement fused, clearance skips; beside the
    # same kernel looking up every point (the masks must be identical).
    area = ExactDrivableArea.from_map(vmap, args.resolution)
    arc = arc_lengths(local)
    fx, fy, fh = float(FOCAL_XY[0]), float(FOCAL_XY[1]), float(FOCAL_HEADING)
    skip_mask = dac_mask_exact_at_pose(area, local, fx, fy, fh, arc)
    per_point_mask = dac_mask_exact_at_pose_per_point(area, local, fx, fy, fh)
    skip_med, _ = timeit(lambda: dac_mask_exact_at_pose(area, local, fx, fy, fh, arc), args.repeats)
    pp_med, _ = timeit(
        lambda: dac_mask_exact_at_pose_per_point(area, local, fx, fy, fh), args.repeats
    )
    exact_info = {
        "skip_median_ms": round(skip_med, 4),
        "per_point_median_ms": round(pp_med, 4),
        "masks_equal": bool(np.array_equal(skip_mask, per_point_mask)),
        "equal_to_shapely": bool(np.array_equal(skip_mask, exact)),
    }
    print(
        f"exact pose kernel (node): clearance skips {skip_med:.3f} ms, every point "
        f"{pp_med:.3f} ms; masks equal: {exact_info['masks_equal']}, "
        f"equal to shapely: {exact_info['equal_to_shapely']}"
    )

    tolerant = tolerant_figures(vmap, local, arc, args)

    av2_info: dict[str, object] = {}
    try:
        from av2.map.map_api import (
            ONLINE_RASTER_RESOLUTION_M,
            ArgoverseStaticMap,
            DrivableAreaMapLayer,
            RasterLayerType,
        )

        amap = ArgoverseStaticMap.from_json(MAP_PATH)
        amap.raster_drivable_area_layer = DrivableAreaMapLayer.from_vector_data(
            list(amap.vector_drivable_areas.values())
        )
        pts = np.concatenate([traj_map.reshape(-1, 2), np.zeros((traj_map[..., 0].size, 1))], 1)

        def av2_mask() -> np.ndarray:
            inside = amap.get_raster_layer_points_boolean(pts, RasterLayerType.DRIVABLE_AREA)
            return np.asarray(inside).reshape(traj_map.shape[:2]).all(axis=1)

        av2_med, _ = timeit(av2_mask, 10)
        av2_dis = float((av2_mask() != exact).mean())
        av2_info = {
            "median_ms": round(av2_med, 2),
            "resolution_m": ONLINE_RASTER_RESOLUTION_M,
            "disagreement": round(av2_dis, 5),
            "note": "layer built with DrivableAreaMapLayer.from_vector_data "
            "(forecasting maps have no raster; from_map_dir(build_raster=True) "
            "needs a ground-height file they lack)",
        }
        print(
            f"av2 get_raster_layer_points_boolean ({ONLINE_RASTER_RESOLUTION_M} m): "
            f"{av2_med:.2f} ms, disagreement {av2_dis * 100:.2f}%"
        )
    except Exception as exc:
        av2_info = {"error": repr(exc)}
        print(f"av2 baseline not usable: {exc!r}")

    print(
        f"exact pose kernel: median {skip_med:.3f} ms over {args.repeats}; "
        f"numpy raster {np_med:.2f} ms; shapely contains_xy {shp_med:.2f} ms"
    )
    print_figures(
        {
            "benchmark": "dac",
            "generator": GENERATOR_NAME,
            "set_shape": list(local.shape),
            "resolution_m": args.resolution,
            "raster_shape": list(raster.grid.shape),
            "raster_build_ms": round(build_med, 2),
            "raster_first_build_ms": round(build_ms, 2),
            "sensor_city_map": sensor_info,
            "dac_exact": round(dac(exact), 5),
            "dac_raster": round(dac(fast), 5),
            "disagreement_fraction": disagree,
            "baseline_numpy_raster_ms": round(np_med, 3),
            "baseline_shapely_contains_xy_ms": round(shp_med, 3),
            "baseline_av2": av2_info,
            "exact_pose_kernel": exact_info,
            "tolerant": tolerant,
            "cores": os.cpu_count(),
        }
    )


if __name__ == "__main__":
    main()
