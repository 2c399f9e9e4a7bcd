"""Benchmark of the offline builder (issue 6).

1. Stage 1 (scan, classify, extract) throughput on synthetic AV2-format scenes with the local
   process pool, against the same-run baseline of av2's object loaders (one core:
   ``load_argoverse_scenario_parquet`` + ``ArgoverseStaticMap.from_json``; the rate on N cores
   is at best N times that).
2. A full build (all samplers, the sizes, both taus) on ``--scenes`` synthetic scenes: wall time
   per stage and the peak resident memory of the build (this process plus its workers, sampled
   every 0.1 s).
   With ``--clusters both`` (the default) the full build runs twice on the same scenes: the
   two-cluster ``paper`` scheme (the figure of the builder before state clusters, the same-run
   baseline) and the default ``state`` scheme (scene type x speed bin).
3. Optionally (``--memory-scenes N``) a second full build on N scenes for the peak-memory figure
   of a 50k-scene build (the target is <= 2 GB).

Usage: ``.venv/bin/python bench/build.py [--scenes 20000] [--workers 2] [--memory-scenes 50000]``.
Quick look: ``--scenes 2000 --sizes 100 200 --dac-scenes 20``. Synthetic scenes are generated
with ``trajset synth`` into ``--data`` (kept and reused between runs). The last line printed is
one JSON object with the figures.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import psutil
from _figures import print_figures

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from trajset_ros.build.builder import POOL_PRELOAD, Builder  # noqa: E402
from trajset_ros.build.cache import open_cache  # noqa: E402
from trajset_ros.build.config import BuildConfig  # noqa: E402
from trajset_ros.build.scan import ScanTask, scan_chunk  # noqa: E402
from trajset_ros.classify.settings import ClassifierSettings  # noqa: E402
from trajset_ros.core.process_pool import TaskRunner  # noqa: E402
from trajset_ros.sets.clusters import (  # noqa: E402
    SCHEME_PAPER,
    SCHEME_SPEED,
    SCHEME_STATE,
    ClusterScheme,
)
from trajset_ros.sets.registry import SAMPLERS, SET_SIZES  # noqa: E402


class PeakRss:
    """Peak of the summed RSS of this process and its children, sampled in a thread."""

    def __init__(self, interval: float = 0.1) -> None:
        self.interval = interval
        self.peak = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        me = psutil.Process()
        while not self._stop.is_set():
            total = 0
            procs = [me]
            with contextlib.suppress(psutil.Error):
                procs += me.children(recursive=True)
            for p in procs:
                with contextlib.suppress(psutil.Error):
                    total += p.memory_info().rss
            self.peak = max(self.peak, total)
            self._stop.wait(self.interval)

    def __enter__(self) -> PeakRss:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


def ensure_scenes(data: Path, n: int, seed: int) -> Path:
    """``data/synth_<n>_<seed>`` holding n synthetic scenes (generated once)."""
    root = data / f"synth_{n}_{seed}"
    marker = root / ".complete"
    if marker.exists():
        return root
    t0 = time.perf_counter()
    subprocess.run(
        [
            sys.executable,
            "-m",
            "trajset_ros.cli.main",
            "synth",
            str(root),
            "--scenes",
            str(n),
            "--seed",
            str(seed),
            "--workers",
            "0",
        ],
        check=True,
    )
    marker.write_text(f"{time.perf_counter() - t0:.1f} s\n")
    print(f"generated {n} synthetic scenes in {time.perf_counter() - t0:.1f} s -> {root}")
    return root


def av2_baseline(root: Path, n: int) -> dict[str, float]:
    """av2's object-loader path (scenario + static map objects) on n scenes, one core."""
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )
    from av2.map.map_api import ArgoverseStaticMap

    from trajset_ros.argoverse.scenarios import find_scenarios

    files = find_scenarios(root)[:n]
    t0 = time.perf_counter()
    for f in files:
        scenario = load_argoverse_scenario_parquet(f.parquet_path)
        ArgoverseStaticMap.from_json(f.map_path)
        assert scenario.focal_track_id
    dt = time.perf_counter() - t0
    return {"scenes": len(files), "seconds": dt, "scenes_per_s_per_core": len(files) / dt}


def scan_one_core(root: Path, n: int) -> dict[str, float]:
    """Our stage-1 worker (``scan_chunk``) on the same n scenes as the baseline, one core."""
    from trajset_ros.argoverse.scenarios import find_scenarios

    items = tuple(find_scenarios(root)[:n])
    params = ClassifierSettings()
    scan_chunk(ScanTask(items[:5], params))  # imports and JIT outside the timing
    t0 = time.perf_counter()
    out = scan_chunk(ScanTask(items, params))
    dt = time.perf_counter() - t0
    return {
        "scenes": len(items),
        "kept": int(out["kept"].sum()),
        "seconds": dt,
        "scenes_per_s_per_core": len(items) / dt,
    }


def scan_only(root: Path, out: Path, workers: int, chunk: int) -> dict[str, float]:
    """Stage 1 alone on a fresh cache: scenes/s with the local pool."""
    b = Builder(
        BuildConfig(data_root=root, out=out, workers=workers, chunk_size=chunk, progress=False)
    )
    b.check_output_folder()
    open_cache(b.cache)
    t0 = time.perf_counter()
    with TaskRunner(workers, None, POOL_PRELOAD) as runner:
        index, _ = b.stage_scan(runner)
    dt = time.perf_counter() - t0
    found = int(index.counts["found"])
    return {
        "scenes": found,
        "kept": int(index.counts["kept"]),
        "seconds": dt,
        "scenes_per_s": found / dt,
        "compute_seconds": b.times.seconds.get("scan_compute", dt),
    }


def full_build(
    root: Path, out: Path, args: argparse.Namespace, clusters: ClusterScheme | None = None
) -> dict[str, Any]:
    cfg = BuildConfig(
        clusters=ClusterScheme() if clusters is None else clusters,
        data_root=root,
        out=out,
        sizes=tuple(args.sizes),
        samplers=tuple(args.samplers),
        taus=(0.2, 0.5),
        workers=args.workers,
        dac_scenes=args.dac_scenes,
        progress=not args.no_progress,
        force=True,
    )
    t0 = time.perf_counter()
    with PeakRss() as mem:
        result = Builder(cfg).run()
    wall = time.perf_counter() - t0
    return {
        "scenes": result.counts.get("found"),
        "kept": result.counts.get("kept"),
        "clusters": result.counts.get("clusters"),
        "sets": len(result.sets),
        "sets_not_built": len(result.skipped_sets),
        "stage_seconds": {k: round(v, 3) for k, v in result.times.seconds.items()},
        "wall_seconds": round(wall, 3),
        "peak_rss_mb": round(mem.peak / 2**20, 1),
        "serve": result.serve,
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", type=int, default=20000, help="scenes of the full build")
    p.add_argument("--scan-scenes", type=int, default=None, help="scenes of the stage-1 run")
    p.add_argument("--baseline-scenes", type=int, default=200)
    p.add_argument("--memory-scenes", type=int, default=0, help="e.g. 50000 (0 = skip)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--chunk-size", type=int, default=256)
    p.add_argument("--sizes", type=int, nargs="+", default=list(SET_SIZES))
    p.add_argument("--samplers", nargs="+", default=list(SAMPLERS))
    p.add_argument("--dac-scenes", type=int, default=200)
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--data", type=Path, default=Path(tempfile.gettempdir()) / "trajset_bench")
    p.add_argument(
        "--clusters",
        choices=["both", SCHEME_STATE, SCHEME_SPEED, SCHEME_PAPER],
        default="both",
        help="both: the paper build (the baseline), then the speed and state builds",
    )
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args()
    print(f"cores: {os.cpu_count()} (shared machine: timings are noisy)")

    scan_n = args.scan_scenes or args.scenes
    scan_root = ensure_scenes(args.data, scan_n, args.seed)
    baseline = av2_baseline(scan_root, args.baseline_scenes)
    ours_1 = scan_one_core(scan_root, args.baseline_scenes)
    print(
        f"av2 object loaders (1 core): {baseline['scenes_per_s_per_core']:.1f} scenes/s "
        f"({1000 / baseline['scenes_per_s_per_core']:.1f} ms/scene); stage 1 worker on the same "
        f"scenes (1 core, load + check + map + classify + extract): "
        f"{ours_1['scenes_per_s_per_core']:.1f} scenes/s"
    )
    with tempfile.TemporaryDirectory() as tmp:
        scan = scan_only(scan_root, Path(tmp) / "scan", args.workers, args.chunk_size)
    print(
        f"stage 1 on {scan['scenes']} scenes, {args.workers} workers: "
        f"{scan['scenes_per_s']:.0f} scenes/s ({scan['seconds']:.1f} s)"
    )

    root = ensure_scenes(args.data, args.scenes, args.seed)
    state_full = speed_full = None
    schemes = {
        "state": [SCHEME_STATE],
        "speed": [SCHEME_SPEED],
        "paper": [SCHEME_PAPER],
        "both": [SCHEME_PAPER, SCHEME_SPEED, SCHEME_STATE],
    }
    for name in schemes[args.clusters]:
        with tempfile.TemporaryDirectory() as tmp:
            one = full_build(root, Path(tmp) / "sets", args, ClusterScheme.named(name))
        print(
            f"full build ({name} clusters) on {one['scenes']} scenes: {one['stage_seconds']} s, "
            f"wall {one['wall_seconds']} s, peak RSS {one['peak_rss_mb']} MB"
        )
        if name == SCHEME_STATE and args.clusters == "both":
            state_full = one
        elif name == SCHEME_SPEED and args.clusters == "both":
            speed_full = one
        else:
            full = one
    for label, other in (("speed", speed_full), ("state", state_full)):
        if other is not None:
            print(f"{label} / paper wall time: {other['wall_seconds'] / full['wall_seconds']:.2f}")
    memory = None
    if args.memory_scenes:
        mroot = ensure_scenes(args.data, args.memory_scenes, args.seed)
        with tempfile.TemporaryDirectory() as tmp:
            memory = full_build(mroot, Path(tmp) / "sets", args)
        print(f"full build on {memory['scenes']} scenes: peak RSS {memory['peak_rss_mb']} MB")

    figures = {
        "bench": "build",
        "workers": args.workers,
        "stage1_scenes_per_s": round(scan["scenes_per_s"], 1),
        "stage1_scenes": scan["scenes"],
        "stage1_target_scenes_per_s": 400,
        "baseline_av2_object_loader_scenes_per_s_per_core": round(
            baseline["scenes_per_s_per_core"], 1
        ),
        "baseline_av2_scenes_per_s_on_workers": round(
            baseline["scenes_per_s_per_core"] * args.workers, 1
        ),
        "stage1_scenes_per_s_per_core_same_scenes": round(ours_1["scenes_per_s_per_core"], 1),
        "per_core_speedup_vs_av2_loaders": round(
            ours_1["scenes_per_s_per_core"] / baseline["scenes_per_s_per_core"], 2
        ),
        "speedup_vs_av2": round(
            scan["scenes_per_s"] / (baseline["scenes_per_s_per_core"] * args.workers), 2
        ),
        "full_build": full,
        "clusters": args.clusters,
        "state_full_build": state_full,
        "state_over_paper_wall": (
            round(state_full["wall_seconds"] / full["wall_seconds"], 3) if state_full else None
        ),
        "speed_full_build": speed_full,
        "speed_over_paper_wall": (
            round(speed_full["wall_seconds"] / full["wall_seconds"], 3) if speed_full else None
        ),
        "memory_build": memory,
        "peak_rss_target_mb": 2048,
    }
    print_figures(figures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
