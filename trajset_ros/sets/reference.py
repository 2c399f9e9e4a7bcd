"""Plain references of the set kernels (tests and benches only).

Each computes what a fast kernel of ``trajset_ros.sets`` computes, the obvious way: the nearest
search (numpy, and numba brute force as the speed baseline), the pairwise ADE matrix, the
ordered greedy de-duplication and the set metrics.
"""

from __future__ import annotations

import math
from typing import Final

import numba as nb
import numpy as np

from trajset_ros.core.array_types import NDArrayFloat, NDArrayFloat64, NDArrayInt
from trajset_ros.core.validation import check_positive, check_trajectories
from trajset_ros.sets.metrics import MISS_THRESHOLD_M, SetMetrics, ade, fde, require_queries
from trajset_ros.sets.nearest import NearestResult, prepare_queries

REFERENCE_CHUNK_PAIRS: Final[int] = 100_000


@nb.njit(cache=True, parallel=True)
def _bruteforce_kernel(
    trajectory_set: NDArrayFloat64, queries: NDArrayFloat64
) -> tuple[NDArrayInt, NDArrayFloat64]:
    num_q = queries.shape[0]
    out_idx = np.empty(num_q, dtype=np.int64)
    out_d = np.empty(num_q, dtype=np.float64)
    for qi in nb.prange(num_q):
        best = math.inf
        bi = 0
        q = queries[qi]
        for j in range(trajectory_set.shape[0]):
            b = trajectory_set[j]
            acc = 0.0  # the ADE written out (no call) so the baseline is as fast as numba gets
            for t in range(q.shape[0]):
                dx = q[t, 0] - b[t, 0]
                dy = q[t, 1] - b[t, 1]
                acc += math.sqrt(dx * dx + dy * dy)
            d = acc / q.shape[0]
            if d < best:
                best = d
                bi = j
        out_idx[qi] = bi
        out_d[qi] = best
    return out_idx, out_d


def nearest_ade_bruteforce(trajectory_set: NDArrayFloat, queries: NDArrayFloat) -> NearestResult:
    """``nearest_ade`` by numba brute force over every pair (the speed baseline of the benches)."""
    tset, q = prepare_queries(trajectory_set, queries)
    if len(q) == 0:
        return NearestResult.empty()
    idx, dist = _bruteforce_kernel(tset, q)
    return NearestResult(idx, dist)


def nearest_ade_reference(trajectory_set: NDArrayFloat, queries: NDArrayFloat) -> NearestResult:
    """``nearest_ade`` in plain numpy (``np.argmin``: the lowest index on ties)."""
    tset, q = prepare_queries(trajectory_set, queries)
    chunk = max(1, REFERENCE_CHUNK_PAIRS // len(tset))
    idx = np.empty(len(q), np.int64)
    dist = np.empty(len(q), np.float64)
    for lo in range(0, len(q), chunk):
        d = np.linalg.norm(q[lo : lo + chunk, None] - tset[None], axis=-1).mean(axis=-1)
        idx[lo : lo + chunk] = d.argmin(axis=1)
        dist[lo : lo + chunk] = d.min(axis=1)
    return NearestResult(idx, dist)


def pairwise_ade_reference(trajectories: NDArrayFloat) -> NDArrayFloat64:
    """Plain-numpy (N, N) ADE matrix, one row at a time."""
    trajs = check_trajectories("trajectories", trajectories, allow_empty=True)
    n = len(trajs)
    out = np.empty((n, n))
    for i in range(n):
        out[i] = np.linalg.norm(trajs - trajs[i], axis=-1).mean(axis=-1)
    return out


def greedy_dedup_reference(
    trajectories: NDArrayFloat,
    tau: float,
    order: NDArrayInt | None = None,
    limit: int | None = None,
) -> NDArrayInt:
    """``greedy_dedup`` in plain numpy (same arguments); returns the kept indices in order."""
    trajs = check_trajectories("trajectories", trajectories, allow_empty=True)
    tau = check_positive("tau", tau)
    order_arr = np.arange(len(trajs)) if order is None else np.asarray(order, np.int64)
    lim = len(order_arr) if limit is None else limit
    kept: list[int] = []
    for i in order_arr:
        if len(kept) >= lim:
            break
        if kept:
            d = np.linalg.norm(trajs[kept] - trajs[i], axis=-1).mean(axis=-1)
            if (d < tau).any():
                continue
        kept.append(int(i))
    return np.asarray(kept, dtype=np.int64)


def set_metrics_reference(
    trajectory_set: NDArrayFloat,
    queries: NDArrayFloat,
    miss_threshold_m: float = MISS_THRESHOLD_M,
) -> SetMetrics:
    """``set_metrics`` by plain-numpy brute force (same arguments)."""
    tset = check_trajectories("trajectory_set", trajectory_set)
    q = require_queries(queries, tset.shape[1])
    min_ade = np.empty(len(q))
    min_fde = np.empty(len(q))
    for i in range(len(q)):
        min_ade[i] = ade(tset, q[i]).min()
        min_fde[i] = fde(tset, q[i]).min()
    return SetMetrics.from_minima(min_ade, min_fde, len(tset), miss_threshold_m)
