"""Benchmark: ``trajset evaluate`` throughput, the cost of each part, memory vs scene count.

Scenes: the real AV2 forecasting fixture scenario (a forecasting-sized map: 71 lanes, 2
drivable areas) linked into N scenario folders (``--data ROOT`` evaluates a root of your own
instead, e.g. synthetic scenes), scored against K=1000 sets per cluster (motion-profile futures,
builder-named, with a provenance record that does not overlap). Each run is a fresh process
(so peak RSS is its own), with the map-state cache off (every AV2 scenario has its own map;
the replicas would otherwise share one): the full evaluation (load map, build map state,
answer, score every method, summarize with bootstrap, write no files) with 1 and with
``--workers`` processes.

The same full evaluation also runs on every window of the real fixture sensor log at stride 5
(``trajset av2 from-sensor-log --stride 5``: real tracks on the whole log map, the windows
``trajset evaluate`` is judged on), with the map caches on as ``trajset evaluate`` runs them
(windows of one log share one parsed map and one built map state per worker).

Figures: scenes/s, the per-scene time of each part (map load, map state, answer - the serving
core alone, the same-run baseline - and scoring of the baselines), the projection for 25,000
scenes, and peak RSS at N/4, N/2 and N scenes (flat: the records are a few floats per scene).

Usage: .venv/bin/python bench/evaluate.py [--scenes 400] [--workers 2] [--data ROOT]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from _figures import last_line_figures, print_figures

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # test/support/

ROOT = Path(__file__).resolve().parents[1]
PROJECTED_SCENES = 25_000
K = 1000


def _sets(root: Path) -> Path:
    from support.sets import write_builder_named_sets

    from trajset_ros.sets.provenance import BuildScenes

    pairs = [
        (c, s) for s in ("rids", "covernet") for c in ("intersection", "non_intersection", "all")
    ]
    return write_builder_named_sets(root, pairs, K, "rids", BuildScenes.of(["bench-none"]))


def _replicated(root: Path, n: int) -> Path:
    from trajset_ros.core.resources import fixtures_root

    src = next((fixtures_root() / "forecasting").iterdir())
    for i in range(n):
        d = root / f"{i:06d}"
        d.mkdir(parents=True)
        for f in src.iterdir():
            (d / f.name).symlink_to(f)
    return root


def _windows(root: Path) -> Path:
    from trajset_ros.argoverse.sensor_convert import convert_sensor_log
    from trajset_ros.core.resources import fixtures_root

    log_dir = next(p for p in sorted((fixtures_root() / "sensor").iterdir()) if p.is_dir())
    convert_sensor_log(log_dir, root, stride=5)
    return root


def one_run(
    manifest: str, data: str, n: int, workers: int, map_cache: bool = False
) -> dict[str, Any]:
    """Evaluate the first ``n`` scenes of ``data`` in this process; figures as a dict."""
    from trajset_ros.evaluate.run import EvalConfig, evaluate_scenes
    from trajset_ros.evaluate.scenes import av2_scene_refs

    refs = av2_scene_refs([data])[:n]
    t0 = time.perf_counter()
    res = evaluate_scenes(
        EvalConfig(manifest=Path(manifest), workers=workers, progress=False, map_cache=map_cache),
        refs,
    )
    wall = time.perf_counter() - t0
    scored = max(1, len(res.records))
    rss_self = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    rss_children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return {
        "scenes": len(refs),
        "scored": len(res.records),
        "skipped": res.skipped,
        "workers": workers,
        "wall_s": round(wall, 3),
        "scenes_per_s": round(len(refs) / wall, 2),
        "ms_per_scene": {
            k: round(1e3 * v / scored, 3) for k, v in res.seconds.items() if k != "wall"
        },
        "peak_rss_mb": round(max(rss_self, rss_children) / 1024, 1),
    }


def _run(
    manifest: Path, data: Path, n: int, workers: int, map_cache: bool = False
) -> dict[str, Any]:
    one = [str(manifest), str(data), str(n), str(workers), str(int(map_cache))]
    out = subprocess.run(
        [sys.executable, __file__, "--one", *one],
        check=True,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    result: dict[str, Any] = last_line_figures(out.stdout)
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", type=int, default=400)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--data", type=Path, default=None, help="an AV2 root to evaluate instead")
    ap.add_argument("--one", nargs=5, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one is not None:
        m, d, n, w, c = args.one
        print_figures(one_run(m, d, int(n), int(w), bool(int(c))))
        return
    with tempfile.TemporaryDirectory() as tmp:
        manifest = _sets(Path(tmp) / "sets")
        data = args.data or _replicated(Path(tmp) / "data", args.scenes)
        n = args.scenes
        _run(manifest, data, min(n, 8), 1)  # warm the numba cache
        single = _run(manifest, data, max(1, n // 4), 1)
        runs = {q: _run(manifest, data, max(1, n * q // 4), args.workers) for q in (1, 2, 4)}
        windows = _windows(Path(tmp) / "windows")
        log_one = _run(manifest, windows, 10**6, 1, map_cache=True)
        log_runs = _run(manifest, windows, 10**6, args.workers, map_cache=True)
    full = runs[4]
    rate = full["scenes_per_s"]
    projected = PROJECTED_SCENES / rate if rate > 0 else float("inf")
    print(
        f"scenes: {full['scenes']} ({'fixture scenario x N' if args.data is None else args.data})"
    )
    print(f"1 worker : {single['scenes_per_s']:.1f} scenes/s ({single['scenes']} scenes)")
    print(f"{args.workers} workers: {rate:.1f} scenes/s (target >= 50)")
    print(
        "per scene (ms, summed over workers): "
        + ", ".join(f"{k} {v:.2f}" for k, v in full["ms_per_scene"].items())
        + "  (answer = the serving core alone, the node's work)"
    )
    print(f"projected {PROJECTED_SCENES} scenes: {projected / 60:.1f} min (target <= 10)")
    print(
        f"sensor-log windows ({log_runs['scenes']}, stride 5, whole log map, map caches on): "
        f"1 worker {log_one['scenes_per_s']:.1f} windows/s, {args.workers} workers "
        f"{log_runs['scenes_per_s']:.1f} windows/s (target >= 50); per window (ms): "
        + ", ".join(f"{k} {v:.2f}" for k, v in log_runs["ms_per_scene"].items())
    )
    print(
        "peak RSS vs scenes: "
        + ", ".join(f"{r['scenes']}: {r['peak_rss_mb']:.0f} MB" for r in runs.values())
    )
    print_figures(
        {
            "bench": "evaluate",
            "scenes": full["scenes"],
            "workers": args.workers,
            "scenes_per_s": rate,
            "scenes_per_s_1_worker": single["scenes_per_s"],
            "ms_per_scene": full["ms_per_scene"],
            "projected_25k_minutes": round(projected / 60, 2),
            "peak_rss_mb_by_scenes": {str(r["scenes"]): r["peak_rss_mb"] for r in runs.values()},
            "sensor_log_windows": log_runs["scenes"],
            "sensor_log_windows_per_s": log_runs["scenes_per_s"],
            "sensor_log_windows_per_s_1_worker": log_one["scenes_per_s"],
            "sensor_log_ms_per_window": log_runs["ms_per_scene"],
            "cores": os.cpu_count(),
        }
    )


if __name__ == "__main__":
    main()
