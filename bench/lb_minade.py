"""Benchmark: exact LB.minADE of a 5,000-trajectory set over 200,000 queries.

Same-run baselines: numba brute force (every pair, parallel) on a query subsample, and the
plain-numpy reference on a smaller subsample, both extrapolated to the full query count.
Data: support.motion_profiles (vehicle-like futures); the set is a seeded random
sample of the query pool (T' subset of T_full, as in the paper's LB.minADE).

Usage: .venv/bin/python bench/lb_minade.py [--queries 200000] [--set-size 5000]
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time
from pathlib import Path

import numba
import numpy as np
from _figures import print_figures

from trajset_ros.sets import metrics, nearest, reference

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # test/support/
from support.motion_profiles import GENERATOR_NAME, generate_futures


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--queries", type=int, default=200_000)
    ap.add_argument("--set-size", type=int, default=5_000)
    ap.add_argument("--baseline-queries", type=int, default=20_000)
    ap.add_argument("--numpy-queries", type=int, default=400)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()

    t0 = time.perf_counter()
    pool = generate_futures(args.queries, seed=args.seed)
    gen_s = time.perf_counter() - t0
    rng = np.random.default_rng(args.seed + 1)
    tset = pool[rng.permutation(len(pool))[: args.set_size]]
    print(f"data: {GENERATOR_NAME}: {len(pool)} futures in {gen_s:.2f} s; set {len(tset)}")
    print(f"cores: {os.cpu_count()}, numba threads: {numba.get_num_threads()}")

    nearest.nearest_ade(tset[:50], pool[:50])  # JIT warm-up (cached after the first run)
    reference.nearest_ade_bruteforce(tset[:50], pool[:50])

    times = []
    cpu = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        c = time.process_time()
        res = nearest.nearest_ade(tset, pool)
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    fast_s = float(np.median(times))
    lb = float(res.distance.mean())
    print(
        f"exact search: LB.minADE = {lb:.6f} m over {len(pool)} queries, "
        f"median {fast_s:.3f} s of {args.repeats} (min {min(times):.3f} s)"
    )

    sub = pool[rng.permutation(len(pool))[: args.baseline_queries]]
    t = time.perf_counter()
    c = time.process_time()
    brute = reference.nearest_ade_bruteforce(tset, sub)
    brute_s = time.perf_counter() - t
    brute_cpu = time.process_time() - c
    brute_full = brute_s * len(pool) / len(sub)
    fast_sub = nearest.nearest_ade(tset, sub)
    max_diff = float(np.abs(fast_sub.distance - brute.distance).max())
    print(
        f"numba brute force: {len(sub)} queries in {brute_s:.2f} s "
        f"({len(sub) * len(tset) / brute_s:.3g} pairs/s) -> {brute_full:.1f} s extrapolated"
    )
    print(
        f"exact search vs brute force on the subsample: max |diff| = {max_diff:.2e} m, "
        f"index mismatches {int((fast_sub.index != brute.index).sum())}"
    )

    nsub = pool[: args.numpy_queries]
    t = time.perf_counter()
    ref = reference.nearest_ade_reference(tset, nsub)
    numpy_s = time.perf_counter() - t
    numpy_full = numpy_s * len(pool) / len(nsub)
    ref_diff = float(np.abs(ref.distance - nearest.nearest_ade(tset, nsub).distance).max())
    print(
        f"plain numpy: {len(nsub)} queries in {numpy_s:.2f} s -> {numpy_full:.0f} s "
        f"extrapolated; max |diff| vs exact search {ref_diff:.2e} m"
    )

    t = time.perf_counter()
    sm = metrics.set_metrics(tset, pool)
    sm_s = time.perf_counter() - t
    print(
        f"set_metrics (LB.minADE, LB.minFDE, miss rate): {sm.lb_min_ade:.4f} / "
        f"{sm.lb_min_fde:.4f} / {sm.miss_rate:.4f} in {sm_s:.3f} s"
    )
    ratio = brute_full / fast_s
    print(f"speed-up over numba brute force: {ratio:.1f}x (target: <= 5 s)")
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print_figures(
        {
            "benchmark": "lb_minade",
            "generator": GENERATOR_NAME,
            "queries": len(pool),
            "set_size": len(tset),
            "lb_min_ade_m": round(lb, 6),
            "exact_search_s": round(fast_s, 3),
            "exact_search_min_s": round(min(times), 3),
            "exact_search_cpu_s": round(float(np.median(cpu)), 3),
            "numba_bruteforce_subsample_queries": len(sub),
            "numba_bruteforce_subsample_s": round(brute_s, 3),
            "numba_bruteforce_extrapolated_s": round(brute_full, 2),
            "numba_bruteforce_extrapolated_cpu_s": round(brute_cpu * len(pool) / len(sub), 2),
            "numpy_reference_extrapolated_s": round(numpy_full, 1),
            "speedup_vs_numba_bruteforce": round(ratio, 2),
            "max_abs_diff_vs_bruteforce_m": max_diff,
            "set_metrics_s": round(sm_s, 3),
            "peak_rss_mb": round(peak_mb, 1),
            "cores": os.cpu_count(),
        }
    )


if __name__ == "__main__":
    main()
