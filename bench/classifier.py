"""Scene-classifier throughput on a loaded, cached map, against a straightforward baseline.

The classifier (``classify_scene`` on a cached ``LaneGraph``: the reach-bounded default, the
``paper_unbounded`` preset, ``all_candidates``) and a straightforward implementation of the
unbounded Algorithm 1 (per-lane shapely distances, ``networkx`` DFS per call) run on the same
poses of the real AV2 fixture maps (the forecasting map and the sensor log's city map). The
baseline and ``paper_unbounded`` must agree on every pose. Single-threaded (one core).

Usage: .venv/bin/python bench/classifier.py [--poses N] [--repeat R]
The last line printed is a JSON object with the figures.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import networkx as nx
import numpy as np
import shapely
from _figures import print_figures

from trajset_ros.argoverse.vector_map import VEHICLE_LANE_TYPES, VectorMap
from trajset_ros.classify.lane_graph import LaneGraph, clear_lane_graph_cache, get_lane_graph
from trajset_ros.classify.scene_type import classify_scene
from trajset_ros.classify.settings import SETTING_PRESETS, ClassifierSettings
from trajset_ros.core.resources import fixtures_root

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = fixtures_root()


def baseline_classify(
    vm: VectorMap, pos: np.ndarray, heading: float, s: ClassifierSettings
) -> tuple[int | None, int | None]:
    """Straightforward unbounded Algorithm 1: graph per call, shapely per lane, networkx DFS."""
    g = nx.DiGraph()
    usable = {i: ln for i, ln in vm.lanes.items() if ln.lane_type in VEHICLE_LANE_TYPES}
    g.add_nodes_from(usable)
    g.add_edges_from((i, j) for i, ln in usable.items() for j in ln.successors if j in usable)
    u = np.array([math.cos(heading), math.sin(heading)])
    p = shapely.Point(pos)
    cos_t = math.cos(math.radians(s.heading_threshold_deg))
    best: list[tuple[float, int]] = []
    for i, ln in usable.items():
        line = shapely.LineString(ln.centerline)
        if line.distance(p) > s.search_radius_m:
            continue
        along = line.project(p)
        q = np.array(line.interpolate(along).coords[0])
        ahead = np.array(line.interpolate(min(along + 0.01, line.length)).coords[0])
        behind = np.array(line.interpolate(max(along - 0.01, 0.0)).coords[0])
        d = ahead - behind
        if np.linalg.norm(d) == 0 or (d / np.linalg.norm(d)) @ u < cos_t:
            continue
        best.append((float(np.abs(q - pos).sum()), i))
    if not best:
        return None, None
    source = min(best)[1]
    goals = nx.dfs_preorder_nodes(g, source)
    return int(any(vm.lanes[k].is_intersection for k in goals)), source


def make_poses(vm: VectorMap, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Poses on vehicle lanes (jittered position and heading) and 10% anywhere on the map."""
    rng = np.random.default_rng(seed)
    lanes = list(vm.vehicle_lanes().values())
    pos = np.zeros((n, 2))
    head = np.zeros(n)
    lo = np.min([ln.centerline.min(0) for ln in lanes], axis=0)
    hi = np.max([ln.centerline.max(0) for ln in lanes], axis=0)
    for k in range(n):
        if rng.random() < 0.1:
            pos[k] = rng.uniform(lo, hi)
            head[k] = rng.uniform(-math.pi, math.pi)
            continue
        c = lanes[rng.integers(len(lanes))].centerline
        j = rng.integers(len(c) - 1)
        d = c[j + 1] - c[j]
        pos[k] = c[j] + rng.random() * d + rng.normal(0, 1.0, 2)
        head[k] = math.atan2(d[1], d[0]) + rng.normal(0, 0.1)
    return pos, head


def bench_map(vm: VectorMap, n: int, repeat: int, seed: int) -> dict[str, float | int | str]:
    pos, head = make_poses(vm, n, seed)
    speeds = np.random.default_rng(seed + 1).uniform(0, 20, n)
    clear_lane_graph_cache()
    t0 = time.perf_counter()
    get_lane_graph(vm)
    build_ms = (time.perf_counter() - t0) * 1e3
    out: dict[str, float | int | str] = {
        "map": vm.map_id,
        "lanes": len(vm.vehicle_lanes()),
        "segments": len(get_lane_graph(vm).seg_start),
        "poses": n,
        "graph_build_ms": round(build_ms, 2),
    }
    for name in ("paper", "paper_unbounded", "all_candidates"):
        s = SETTING_PRESETS[name]
        classify_scene(get_lane_graph(vm), pos[0], head[0], s)  # warm
        best = math.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            for k in range(n):
                classify_scene(get_lane_graph(vm), pos[k], float(head[k]), s, float(speeds[k]))
            best = min(best, time.perf_counter() - t0)
        out[f"{name}_per_s"] = round(n / best)
    # cold: the graph rebuilt for every call (what no caching would cost)
    m = max(50, n // 20)
    t0 = time.perf_counter()
    for k in range(m):
        classify_scene(LaneGraph.from_map(vm), pos[k], float(head[k]), speed=float(speeds[k]))
    out["uncached_per_s"] = round(m / (time.perf_counter() - t0))
    # baseline: same decisions, straightforward code
    m = max(50, n // 20)
    t0 = time.perf_counter()
    unbounded = SETTING_PRESETS["paper_unbounded"]
    base = [baseline_classify(vm, pos[k], float(head[k]), unbounded) for k in range(m)]
    out["baseline_per_s"] = round(m / (time.perf_counter() - t0))
    ours = [classify_scene(get_lane_graph(vm), pos[k], float(head[k]), unbounded) for k in range(m)]
    agree = sum((r.tag, r.source_lane) == b for r, b in zip(ours, base, strict=True))
    out["baseline_agreement"] = f"{agree}/{m}"
    out["unknown_share"] = round(sum(r.tag is None for r in ours) / m, 3)
    out["speedup_vs_baseline"] = round(
        float(out["paper_unbounded_per_s"]) / float(out["baseline_per_s"]), 1
    )
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=5000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    maps = sorted(FIXTURES.glob("forecasting/*/log_map_archive_*.json")) + sorted(
        FIXTURES.glob("sensor/*/map/log_map_archive_*.json")
    )
    if not maps:
        print(f"no AV2 fixture maps under {FIXTURES}", file=sys.stderr)
        return 1
    results = []
    for path in maps:
        r = bench_map(VectorMap.from_file(path), args.poses, args.repeat, args.seed)
        results.append(r)
        print(
            f"{r['map'][:8]} lanes={r['lanes']} segments={r['segments']} "
            f"build={r['graph_build_ms']} ms | paper {r['paper_per_s']}/s, "
            f"paper_unbounded {r['paper_unbounded_per_s']}/s, "
            f"all_candidates {r['all_candidates_per_s']}/s"
            f" | uncached {r['uncached_per_s']}/s | baseline {r['baseline_per_s']}/s "
            f"(agree {r['baseline_agreement']}) | x{r['speedup_vs_baseline']}"
        )
    summary = {
        "benchmark": "classifier",
        "poses_per_map": args.poses,
        "min_paper_per_s": min(int(r["paper_per_s"]) for r in results),
        "target_per_s": 2000,
        "maps": results,
    }
    print_figures(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
