"""De-duplication of trajectory sets within an ADE threshold tau (Ran-Samp@tau, RIDS).

Two trajectories are duplicates when ``ADE(a, b) < tau`` (strict). The rule that removes "one of
every pair" is the greedy in a given order (default: index order):

    walk the trajectories in order; keep one unless it is a duplicate of one already kept.

So the kept set has no pair closer than tau, every removed trajectory has a kept duplicate that
came earlier in the order, and the earlier member of a pair wins. For a random draw order this is
the paper's "arbitrarily remove one of them"; with a seeded draw it is deterministic.

The test ``ADE < tau`` is exact: candidates come from a hash grid of cell size tau on the mean
points (a duplicate's mean point is closer than tau: the mean-point bound of
:mod:`trajset_ros.sets.nearest`), are filtered by the segment-mean bound, and are decided by an
early-abandoning exact ADE. :func:`duplicate_pairs` lists every pair with ``ADE < tau``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from trajset_ros.core.array_types import NDArrayFloat, NDArrayFloat64, NDArrayInt
from trajset_ros.core.validation import TrajectoryArrayError, check_positive, check_trajectories
from trajset_ros.sets.nearest import _SLACK, _SLACK2, _ade_bounded, segment_summary


@dataclass(frozen=True)
class GreedyResult:
    """Outcome of the ordered greedy de-duplication.

    Attributes:
        kept: indices kept, in processing order.
        processed: how many entries of the order were examined (all, unless ``limit`` hit).
    """

    kept: NDArrayInt
    processed: int


@nb.njit(cache=True)
def _greedy_kernel(
    trajs: NDArrayFloat64,
    segm: NDArrayFloat64,
    mx: NDArrayFloat64,
    my: NDArrayFloat64,
    cx: NDArrayInt,
    cy: NDArrayInt,
    mult: int,
    ukeys: NDArrayInt,
    order: NDArrayInt,
    limit: int,
    tau: float,
    starts: NDArrayInt,
) -> tuple[NDArrayInt, int]:
    n_items = trajs.shape[0]
    nseg = starts.shape[0] - 1
    buf = np.empty(nseg, dtype=np.float64)
    head = np.full(ukeys.shape[0], -1, dtype=np.int64)
    nxt = np.full(n_items, -1, dtype=np.int64)
    kept = np.empty(min(limit, order.shape[0]), dtype=np.int64)
    nk = 0
    processed = 0
    tau2 = tau * tau * _SLACK2  # slack: rounding never hides a pair (final test: ADE < tau)
    for p in range(order.shape[0]):
        processed = p + 1
        i = order[p]
        dup = False
        for ox in range(-1, 2):
            if dup:
                break
            for oy in range(-1, 2):
                key = (cx[i] + ox) * mult + (cy[i] + oy)
                c = np.searchsorted(ukeys, key)
                if c >= ukeys.shape[0] or ukeys[c] != key:
                    continue
                j = head[c]
                while j >= 0:
                    dx = mx[j] - mx[i]
                    dy = my[j] - my[i]
                    if dx * dx + dy * dy < tau2:
                        d = _ade_bounded(trajs[i], trajs[j], segm[i], segm[j], starts, buf, tau)
                        if d < tau:
                            dup = True
                            break
                    j = nxt[j]
                if dup:
                    break
        if not dup:
            kept[nk] = i
            nk += 1
            c = np.searchsorted(ukeys, cx[i] * mult + cy[i])
            nxt[i] = head[c]
            head[c] = i
            if nk >= limit:
                break
    return kept[:nk], processed


def greedy_dedup(
    trajectories: NDArrayFloat,
    tau: float,
    order: NDArrayInt | None = None,
    limit: int | None = None,
) -> GreedyResult:
    """Ordered greedy de-duplication (the rule of the module docstring).

    Args:
        trajectories: (N, T, 2) pool.
        tau: duplicate threshold in metres (> 0): ``ADE < tau`` is a duplicate.
        order: (M,) distinct indices into the pool, the processing order (default 0..N-1).
        limit: stop once this many are kept (RIDS); default no limit.

    Returns:
        Kept indices in processing order and the number of order entries examined.

    Raises:
        TrajectoryArrayError: bad trajectories, tau <= 0, a bad order or limit.
    """
    trajs = check_trajectories("trajectories", trajectories, allow_empty=True)
    tau = check_positive("tau", tau)
    n = len(trajs)
    if order is None:
        order_arr = np.arange(n, dtype=np.int64)
    else:
        order_arr = np.asarray(order, dtype=np.int64).ravel()
        if order_arr.size and (order_arr.min() < 0 or order_arr.max() >= n):
            raise TrajectoryArrayError(f"order: indices must lie in [0, {n})")
        if len(np.unique(order_arr)) != len(order_arr):
            raise TrajectoryArrayError("order: indices must be distinct")
    lim = len(order_arr) if limit is None else int(limit)
    if lim < 0:
        raise TrajectoryArrayError(f"limit: must be >= 0, got {limit}")
    return _greedy(trajs, tau, order_arr, lim)


def _greedy(trajs: NDArrayFloat64, tau: float, order: NDArrayInt, limit: int) -> GreedyResult:
    """:func:`greedy_dedup` on validated input; only the ordered items are touched."""
    if len(trajs) == 0 or len(order) == 0 or limit == 0:
        return GreedyResult(np.empty(0, np.int64), 0)
    sub = np.ascontiguousarray(trajs[order], dtype=np.float64)
    starts, segm, mean = segment_summary(sub)
    cells = np.floor(mean / tau).astype(np.int64)
    cells -= cells.min(axis=0) - 1  # >= 1 so that neighbours (-1) stay >= 0
    mult = int(cells[:, 1].max()) + 2
    ukeys = np.unique(cells[:, 0] * mult + cells[:, 1])
    kept, processed = _greedy_kernel(
        sub,
        segm,
        np.ascontiguousarray(mean[:, 0]),
        np.ascontiguousarray(mean[:, 1]),
        np.ascontiguousarray(cells[:, 0]),
        np.ascontiguousarray(cells[:, 1]),
        mult,
        ukeys,
        np.arange(len(sub), dtype=np.int64),
        limit,
        tau,
        starts,
    )
    return GreedyResult(order[kept], int(processed))


@nb.njit(cache=True, parallel=True)
def _pairs_kernel(
    trajs: NDArrayFloat64,
    segm: NDArrayFloat64,
    mx: NDArrayFloat64,
    my: NDArrayFloat64,
    tau: float,
    starts: NDArrayInt,
    out_a: NDArrayInt,
    out_b: NDArrayInt,
    offsets: NDArrayInt,
    fill: bool,
) -> NDArrayInt:
    n = trajs.shape[0]
    nseg = starts.shape[0] - 1
    counts = np.zeros(n, dtype=np.int64)
    tau2 = tau * tau * _SLACK2  # slack: rounding never hides a pair (final test: ADE < tau)
    for i in nb.prange(n):
        buf = np.empty(nseg, dtype=np.float64)
        c = 0
        for j in range(i + 1, n):
            dx = mx[j] - mx[i]
            if dx >= tau * _SLACK:
                break
            dy = my[j] - my[i]
            if dx * dx + dy * dy >= tau2:
                continue
            d = _ade_bounded(trajs[i], trajs[j], segm[i], segm[j], starts, buf, tau)
            if d < tau:
                if fill:
                    out_a[offsets[i] + c] = i
                    out_b[offsets[i] + c] = j
                c += 1
        counts[i] = c
    return counts


def duplicate_pairs(trajectories: NDArrayFloat, tau: float) -> NDArrayInt:
    """Every pair of trajectories with ``ADE < tau``, exactly.

    Args:
        trajectories: (N, T, 2) set.
        tau: threshold in metres (> 0).

    Returns:
        (P, 2) int64 index pairs (i < j), sorted lexicographically.

    Raises:
        TrajectoryArrayError: bad trajectories or tau <= 0.
    """
    trajs = check_trajectories("trajectories", trajectories, allow_empty=True)
    tau = check_positive("tau", tau)
    if len(trajs) < 2:
        return np.empty((0, 2), np.int64)
    starts, segm, mean = segment_summary(trajs)
    order = np.argsort(mean[:, 0], kind="stable")
    st, sm = np.ascontiguousarray(trajs[order]), np.ascontiguousarray(segm[order])
    mx, my = np.ascontiguousarray(mean[order, 0]), np.ascontiguousarray(mean[order, 1])
    empty = np.empty(0, np.int64)
    counts = _pairs_kernel(st, sm, mx, my, tau, starts, empty, empty, empty, False)
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    total = int(counts.sum())
    out_a = np.empty(total, np.int64)
    out_b = np.empty(total, np.int64)
    _pairs_kernel(st, sm, mx, my, tau, starts, out_a, out_b, offsets, True)
    a, b = order[out_a], order[out_b]
    pairs = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
