"""Benchmark: each sampler at 5k (and the other paper sizes) from a 200k-trajectory cluster.

Reports time and peak memory per sampler and size, the kept count of random-threshold, RIDS
rounds, covernet coverage, and LB.minADE of every set over the whole pool (exact), so that
``metric`` can be checked against ``random`` at every size.
Data: support.motion_profiles.

Usage: .venv/bin/python bench/samplers.py [--pool 200000] [--sizes 1000,...,5000]
       [--samplers metric,random,...] [--no-metrics]
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from pathlib import Path

import psutil
from _figures import figures_line, print_figures

from trajset_ros.sets import metrics, registry

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # test/support/
from support.motion_profiles import GENERATOR_NAME, generate_futures


class PeakRss:
    """Sample the process RSS in a thread; ``peak_mb`` is the max seen since ``reset``."""

    def __init__(self) -> None:
        self._proc = psutil.Process()
        self._peak = 0
        self._stop = False
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop:
            self._peak = max(self._peak, self._proc.memory_info().rss)
            time.sleep(0.02)

    def reset(self) -> None:
        self._peak = self._proc.memory_info().rss

    @property
    def peak_mb(self) -> float:
        return max(self._peak, self._proc.memory_info().rss) / 2**20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--pool", type=int, default=200_000)
    ap.add_argument("--sizes", default="5000")
    ap.add_argument("--samplers", default=",".join(registry.SAMPLERS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tau", type=float, default=0.2)
    ap.add_argument("--no-metrics", action="store_true")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    names = args.samplers.split(",")

    t0 = time.perf_counter()
    pool = generate_futures(args.pool, seed=args.seed)
    print(f"data: {GENERATOR_NAME}: {len(pool)} futures in {time.perf_counter() - t0:.2f} s")
    print(f"cores: {os.cpu_count()}; note: timings on a shared machine are noisy")
    warm = generate_futures(3000, seed=99)
    for name in names:  # JIT warm-up (cached on disk after the first run)
        registry.sample(name, warm, 50, seed=0)
    metrics.lb_min_ade(warm[:50], warm)
    mem = PeakRss()
    rows = []
    for name in names:
        for k in sizes:
            mem.reset()
            base_mb = mem.peak_mb
            t = time.perf_counter()
            c = time.process_time()
            res = registry.sample(name, pool, k, seed=args.seed, tau=args.tau)
            secs = time.perf_counter() - t
            cpu = time.process_time() - c
            row = {
                "sampler": name,
                "k": k,
                "size": len(res.indices),
                "seconds": round(secs, 3),
                "cpu_seconds": round(cpu, 3),
                "peak_rss_mb": round(mem.peak_mb, 1),
                "peak_extra_mb": round(mem.peak_mb - base_mb, 1),
            }
            for key in ("kept", "rounds", "drawn", "covered_fraction", "candidates_per_step"):
                if key in res.info:
                    row[key] = res.info[key]
            if not args.no_metrics:
                t = time.perf_counter()
                row["lb_min_ade"] = round(metrics.lb_min_ade(pool[res.indices], pool), 4)
                row["metric_eval_s"] = round(time.perf_counter() - t, 2)
            rows.append(row)
            print(f"row: {figures_line(row)}", flush=True)
    lb = {(r["sampler"], r["k"]): r.get("lb_min_ade") for r in rows}
    beats = None
    if not args.no_metrics and "metric" in names and "random" in names:
        beats = all(lb[("metric", k)] < lb[("random", k)] for k in sizes)  # type: ignore[operator]
        print(f"metric lower LB.minADE than random at every size: {beats}")
    print_figures(
        {
            "benchmark": "samplers",
            "generator": GENERATOR_NAME,
            "pool": len(pool),
            "tau": args.tau,
            "results": rows,
            "metric_beats_random_at_every_size": beats,
            "baseline": "random (uniform draw) in the same run",
            "cores": os.cpu_count(),
        }
    )


if __name__ == "__main__":
    main()
