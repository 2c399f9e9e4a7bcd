"""Generation rate of ``trajset synth`` (scenes/s), per writer and worker count.

Usage: ``.venv/bin/python bench/synth.py [--scenes 600] [--workers 1 2] [--seed 0]``.

Every configuration writes the same scenes (same seed) to a fresh temporary folder, timed end
to end (generation, parquet, map JSON, sidecar; process pool start-up included). The same-run
baseline is av2's own serializer with one worker. CPU time per scene (in one process) is also
reported: it does not depend on other load on the machine, and ``cpus * 1000 / total_ms`` is
the rate a quiet machine reaches. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
from _figures import print_figures

from trajset_ros.core.summary import quantiles
from trajset_ros.synth import generate_dataset


def _run(out: Path, scenes: int, seed: int, workers: int, writer: str) -> dict[str, float]:
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    summary = generate_dataset(out, scenes, seed, workers=workers, writer=writer)
    dt = time.perf_counter() - t0
    sizes = np.array(
        [
            sum(p.stat().st_size for p in d.iterdir() if not p.name.startswith("synth_meta"))
            for d in out.iterdir()
        ],
        dtype=np.float64,
    )
    map_sizes = np.array([p.stat().st_size for p in out.glob("*/log_map_archive_*.json")])
    return {
        "seconds": round(dt, 3),
        "mean_map_kb": round(float(map_sizes.mean()) / 1000.0, 1),
        "scenes_per_s": round(scenes / dt, 1),
        "mean_kb": round(float(sizes.mean()) / 1000.0, 1),
        "p95_kb": round(float(quantiles(sizes, 95)) / 1000.0, 1),
        "enters_fraction": round(summary["enters_intersection"] / max(1, scenes), 3),
    }


def _cpu_ms(out: Path, scenes: int, seed: int, writer: str) -> dict[str, float]:
    """CPU milliseconds per scene in this process (robust to other load on the machine)."""
    from trajset_ros.synth import generate_scene, write_scene

    write_scene(generate_scene(seed, 0), out, writer)  # warm imports
    gen = wr = 0.0
    for i in range(scenes):
        a = time.process_time()
        scene = generate_scene(seed, i)
        b = time.process_time()
        write_scene(scene, out, writer)
        gen += b - a
        wr += time.process_time() - b
    per = 1000.0 * (gen + wr) / scenes
    return {
        "generate_ms": round(1000.0 * gen / scenes, 2),
        "write_ms": round(1000.0 * wr / scenes, 2),
        "total_ms": round(per, 2),
        "scenes_per_cpu_s": round(1000.0 / per, 1),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenes", type=int, default=600)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    results: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory(prefix="bench_synth_") as tmp:
        for writer in ("av2", "fast"):
            for w in args.workers:
                key = f"{writer}_w{w}"
                results[key] = _run(Path(tmp) / key, args.scenes, args.seed, w, writer)
                print(f"{key:10s} {results[key]}", flush=True)
        cpu = {}
        for writer in ("av2", "fast"):
            cpu[writer] = _cpu_ms(
                Path(tmp) / f"cpu_{writer}", min(args.scenes, 200), args.seed, writer
            )
            print(f"cpu {writer:5s} {cpu[writer]}", flush=True)
    base = results.get("av2_w1")
    print_figures(
        {
            "bench": "synth",
            "scenes": args.scenes,
            "cpus": len(os.sched_getaffinity(0)),
            "load_avg_1m": round(os.getloadavg()[0], 2),
            "results": results,
            "cpu_per_scene": cpu,
            "baseline": {"name": "av2_w1 (av2 serializer, 1 worker)", **(base or {})},
        }
    )


if __name__ == "__main__":
    main()
