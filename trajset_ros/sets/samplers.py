# ruff: noqa: RUF046  (numba needs the explicit int() around math.floor / math.ceil)
"""The five set samplers of SPEC section 4, seeded and deterministic.

Each ``sample_<name>(trajs, k, seed, tau, params) -> SampleResult`` takes a checked pool; the
registry (:mod:`trajset_ros.sets.registry`) names them, validates the arguments and is what
callers use (``registry.sample``). The same inputs and seed always give the same indices
(numpy ``default_rng(seed)``; numba kernels are deterministic: the parallel parts reduce in a
fixed order). See docs/sets.md for definitions, determinism and tie-breaking rules.

- ``random``: uniform sample of k without replacement, in draw order.
- ``random-threshold`` (Ran-Samp@tau): ``random``, then the ordered greedy de-duplication of
  :mod:`trajset_ros.sets.dedup` in draw order (earlier draw kept): fewer than k remain.
- ``rids`` (Recursive In-Distribution Subsampling): Ran-Samp@tau, then refill the deficit with
  fresh random draws (without replacement) from the rest of the pool and de-duplicate again,
  recursively, until exactly k remain with no pair closer than tau.
- ``covernet``: greedy epsilon-cover under the max pointwise distance (CoverNet's set
  construction) on a seeded universe sample of the pool.
- ``metric``: minADE-driven greedy facility location (each step adds the candidate that most
  lowers the mean min-ADE over a bagged query sample), with stochastic-greedy candidate subsets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Final

import numba as nb
import numpy as np

from trajset_ros.core.array_types import NDArrayFloat64, NDArrayInt
from trajset_ros.core.validation import (
    TrajectoryArrayError,
    check_count,
    check_positive,
)
from trajset_ros.sets.dedup import _greedy
from trajset_ros.sets.nearest import _SLACK, _SLACK2, _ade_bounded, segment_summary

DEFAULT_TAU_M: Final[float] = 0.2
DEFAULT_COVER_EPS_M: Final[float] = 2.0
DEFAULT_METRIC_QUERIES: Final[int] = 10_000
DEFAULT_COVER_UNIVERSE: Final[int] = 20_000
DEFAULT_STOCHASTIC_DELTA: Final[float] = 0.05
_INITIAL_COST_M: Final[float] = 1.0e3
_LAZY_BATCH: Final[int] = 4


class SamplerError(TrajectoryArrayError):
    """A sampler that cannot produce the requested set (for example an exhausted pool)."""


@dataclass(frozen=True)
class SampleResult:
    """A sampled set.

    Attributes:
        indices: (k',) int64 indices into the pool, in the sampler's selection order.
        info: sampler facts for the artifact metadata (JSON-serializable): name, seed, tau,
            requested and returned size, counts, timings.
        trajectories: (k', T, 2) anchors that are not pool members (``kmeans`` with
            ``anchors="centroid"``), row i beside ``indices[i]``, its nearest pool member; None:
            the set is ``pool[indices]``.
    """

    indices: NDArrayInt
    info: dict[str, Any] = field(default_factory=dict)
    trajectories: NDArrayFloat64 | None = None


def _random(trajs: NDArrayFloat64, k: int, seed: int) -> SampleResult:
    # The first k entries of a seeded permutation: random, random-threshold and rids with the
    # same seed start from the same draw (the paper's Tables 3-4 report them side by side).
    rng = np.random.default_rng(seed)
    idx = rng.permutation(len(trajs))[:k].astype(np.int64)
    return SampleResult(idx, {})


def _random_threshold(trajs: NDArrayFloat64, k: int, seed: int, tau: float) -> SampleResult:
    drawn = _random(trajs, k, seed).indices
    res = _greedy(trajs, tau, drawn, len(drawn))
    return SampleResult(
        res.kept, {"tau": tau, "drawn": k, "kept": len(res.kept), "removed": k - len(res.kept)}
    )


def _rids(trajs: NDArrayFloat64, k: int, seed: int, tau: float, allow_short: bool) -> SampleResult:
    """RIDS with exact bookkeeping of its rounds.

    One seeded permutation of the pool fixes every draw: round 1 takes its first k
    entries (Ran-Samp@tau), each later round the next ``k - kept`` entries. De-duplicating
    after each round with the ordered greedy equals one ordered greedy pass over the
    permutation that stops at k kept, which is how it is computed; the rounds are counted.
    """
    rng = np.random.default_rng(seed)
    perm = rng.permutation(len(trajs)).astype(np.int64)
    # The greedy pass over a prefix of the permutation gives the same first picks as over the
    # whole permutation, so examine a growing prefix (2k, 4k, ...) until k are kept.
    m = min(len(perm), 2 * k)
    while True:
        res = _greedy(trajs, tau, perm[:m], k)
        if len(res.kept) >= k or m == len(perm):
            break
        m = min(len(perm), 2 * m)
    first_round_kept = len(_greedy(trajs, tau, perm[:k], k).kept)
    # Count the refill rounds of the recursive description.
    kept_flags = np.zeros(len(trajs), dtype=bool)
    kept_flags[res.kept] = True
    flags = kept_flags[perm[: res.processed]]
    rounds, pos, kept = 0, 0, 0
    while kept < k and pos < len(flags):
        take = k - kept
        kept += int(flags[pos : pos + take].sum())
        pos += take
        rounds += 1
    info = {
        "tau": tau,
        "after_threshold": first_round_kept,
        "rounds": rounds,
        "drawn": int(res.processed),
        "kept": len(res.kept),
    }
    if len(res.kept) < k:
        if not allow_short:
            raise SamplerError(
                f"k: rids cannot reach {k} trajectories with no pair closer than tau={tau} m: "
                f"the whole pool of {len(trajs)} yields only {len(res.kept)} "
                "(lower tau or k, or pass allow_short=True to accept the shorter set)"
            )
        info["short"] = True
    return SampleResult(res.kept, info)


# --- covernet -------------------------------------------------------------------------------


@nb.njit(cache=True)
def _max_dist_within(a: NDArrayFloat64, b: NDArrayFloat64, eps2: float) -> bool:
    """Whether max_t ||a_t - b_t|| <= eps (endpoint first: it rejects most pairs)."""
    last = a.shape[0] - 1
    dx = a[last, 0] - b[last, 0]
    dy = a[last, 1] - b[last, 1]
    if dx * dx + dy * dy > eps2:
        return False
    for t in range(last):
        dx = a[t, 0] - b[t, 0]
        dy = a[t, 1] - b[t, 1]
        if dx * dx + dy * dy > eps2:
            return False
    return True


@nb.njit(cache=True, parallel=True)
def _cover_adjacency(
    trajs: NDArrayFloat64,
    mx: NDArrayFloat64,
    my: NDArrayFloat64,
    eps: float,
    offsets: NDArrayInt,
    out: NDArrayInt,
    fill: bool,
) -> NDArrayInt:
    """Neighbours within eps (max pointwise distance) of every item.

    Items are sorted by mean x; the mean point moves by at most the max pointwise distance,
    so a neighbour has |dmx| <= eps.
    """
    n = trajs.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    eps2 = eps * eps
    for i in nb.prange(n):
        lo = np.searchsorted(mx, mx[i] - eps * _SLACK)
        c = 0
        for j in range(lo, n):
            dx = mx[j] - mx[i]
            if dx > eps * _SLACK:
                break
            dy = my[j] - my[i]
            if dx * dx + dy * dy > eps2 * _SLACK2:
                continue
            if _max_dist_within(trajs[i], trajs[j], eps2):
                if fill:
                    out[offsets[i] + c] = j
                c += 1
        counts[i] = c
    return counts


@nb.njit(cache=True)
def _greedy_cover(
    offsets: NDArrayInt, nbrs: NDArrayInt, key: NDArrayInt, k: int
) -> tuple[NDArrayInt, int]:
    """Greedy set cover: pick the item covering most uncovered ones (lowest key on ties)."""
    n = offsets.shape[0] - 1
    gain = np.diff(offsets).copy()
    covered = np.zeros(n, dtype=np.bool_)
    picked = np.zeros(n, dtype=np.bool_)
    out = np.empty(min(k, n), dtype=np.int64)
    num_covered = 0
    m = 0
    while m < out.shape[0] and num_covered < n:
        best = -1
        bg = 0
        for i in range(n):
            if not picked[i] and (
                gain[i] > bg or (gain[i] == bg and bg > 0 and key[i] < key[best])
            ):
                bg = gain[i]
                best = i
        if best < 0:
            break
        picked[best] = True
        out[m] = best
        m += 1
        for p in range(offsets[best], offsets[best + 1]):
            u = nbrs[p]
            if not covered[u]:
                covered[u] = True
                num_covered += 1
                for r in range(offsets[u], offsets[u + 1]):
                    gain[nbrs[r]] -= 1
    return out[:m], num_covered


def _covernet(
    trajs: NDArrayFloat64, k: int, seed: int, eps: float, universe_size: int
) -> SampleResult:
    """Greedy eps-cover of a seeded universe sample; the first k picks in greedy order."""
    rng = np.random.default_rng(seed)
    n = len(trajs)
    uni = np.sort(rng.choice(n, size=min(n, universe_size), replace=False)).astype(np.int64)
    sub = trajs[uni]
    mean = sub.mean(axis=1)
    order = np.argsort(mean[:, 0], kind="stable")
    st = np.ascontiguousarray(sub[order])
    mx, my = np.ascontiguousarray(mean[order, 0]), np.ascontiguousarray(mean[order, 1])
    empty = np.empty(0, np.int64)
    counts = _cover_adjacency(st, mx, my, eps, empty, empty, False)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    nbrs = np.empty(int(offsets[-1]), np.int64)
    _cover_adjacency(st, mx, my, eps, offsets[:-1].copy(), nbrs, True)
    picks, num_covered = _greedy_cover(offsets, nbrs, order.astype(np.int64), k)
    indices = uni[order[picks]]
    info = {
        "eps": eps,
        "universe_size": len(uni),
        "covered": int(num_covered),
        "covered_fraction": round(num_covered / len(uni), 6),
        "cover_complete": bool(num_covered == len(uni)),
    }
    return SampleResult(indices.astype(np.int64), info)


# --- metric ---------------------------------------------------------------------------------


@nb.njit(cache=True)
def _cell_range(v: float, r: float, lo: float, size: float, ncell: int) -> tuple[int, int]:
    a = int(math.floor((v - r - lo) / size))
    b = int(math.floor((v + r - lo) / size))
    return max(a, 0), min(b, ncell - 1)


@nb.njit(cache=True)
def _gain_one(
    c_traj: NDArrayFloat64,
    c_segm: NDArrayFloat64,
    cmx: float,
    cmy: float,
    q_trajs: NDArrayFloat64,
    q_segm: NDArrayFloat64,
    q_mx: NDArrayFloat64,
    q_my: NDArrayFloat64,
    cur: NDArrayFloat64,
    cell_start: NDArrayInt,
    cell_max: NDArrayFloat64,
    grid_lo: NDArrayFloat64,
    cell_size: float,
    ncx: int,
    ncy: int,
    global_max: float,
    starts: NDArrayInt,
    buf: NDArrayFloat64,
    apply: bool,
) -> float:
    """Total reduction of sum_q cur[q] if the candidate joined the set (apply: do it)."""
    gain = 0.0
    x0, x1 = _cell_range(cmx, global_max, grid_lo[0], cell_size, ncx)
    y0, y1 = _cell_range(cmy, global_max, grid_lo[1], cell_size, ncy)
    for gx in range(x0, x1 + 1):
        bx0 = grid_lo[0] + gx * cell_size
        ddx = max(bx0 - cmx, 0.0, cmx - (bx0 + cell_size))
        for gy in range(y0, y1 + 1):
            cell = gx * ncy + gy
            cm = cell_max[cell]
            if ddx >= cm:
                continue
            by0 = grid_lo[1] + gy * cell_size
            ddy = max(by0 - cmy, 0.0, cmy - (by0 + cell_size))
            if ddx * ddx + ddy * ddy >= cm * cm:
                continue
            new_max = 0.0
            for q in range(cell_start[cell], cell_start[cell + 1]):
                cq = cur[q]
                dx = q_mx[q] - cmx
                dy = q_my[q] - cmy
                if dx * dx + dy * dy < cq * cq:
                    d = _ade_bounded(q_trajs[q], c_traj, q_segm[q], c_segm, starts, buf, cq)
                    if d < cq:
                        gain += cq - d
                        if apply:
                            cur[q] = d
                            cq = d
                if apply and cq > new_max:
                    new_max = cq
            if apply:
                cell_max[cell] = new_max
    return gain


@nb.njit(cache=True, parallel=True)
def _gains(
    cand: NDArrayInt,
    p_trajs: NDArrayFloat64,
    p_segm: NDArrayFloat64,
    p_mx: NDArrayFloat64,
    p_my: NDArrayFloat64,
    q_trajs: NDArrayFloat64,
    q_segm: NDArrayFloat64,
    q_mx: NDArrayFloat64,
    q_my: NDArrayFloat64,
    cur: NDArrayFloat64,
    cell_start: NDArrayInt,
    cell_max: NDArrayFloat64,
    grid_lo: NDArrayFloat64,
    cell_size: float,
    ncx: int,
    ncy: int,
    global_max: float,
    starts: NDArrayInt,
) -> NDArrayFloat64:
    out = np.empty(cand.shape[0])
    nseg = starts.shape[0] - 1
    for i in nb.prange(cand.shape[0]):
        buf = np.empty(nseg)
        c = cand[i]
        out[i] = _gain_one(
            p_trajs[c], p_segm[c], p_mx[c], p_my[c], q_trajs, q_segm, q_mx, q_my, cur,
            cell_start, cell_max, grid_lo, cell_size, ncx, ncy, global_max, starts, buf, False,
        )  # fmt: skip
    return out


def _metric(trajs: NDArrayFloat64, k: int, seed: int, params: dict[str, Any]) -> SampleResult:
    """Greedy facility location on a bagged query sample with stochastic-greedy subsets.

    Objective (minimized): F(S) = sum_q min(C, min_{s in S} ADE(q, s)) over the query bag, C a
    large constant (1 km) so the first pick is the bag's 1-medoid among its candidates. Each
    step draws ``candidates_per_step`` not-yet-chosen pool members uniformly (stochastic
    greedy: ``ceil(N / k * ln(1 / delta))``), evaluates their exact gains and adds the best
    (lowest candidate-draw position on ties).
    """
    rng = np.random.default_rng(seed)
    n = len(trajs)
    nq = check_count("num_queries", params.get("num_queries", DEFAULT_METRIC_QUERIES))
    delta = float(params.get("delta", DEFAULT_STOCHASTIC_DELTA))
    if not 0.0 < delta < 1.0:
        raise TrajectoryArrayError(f"delta: must lie in (0, 1), got {delta}")
    default_cps = math.ceil(n / k * math.log(1.0 / delta))
    cps = check_count("candidates_per_step", params.get("candidates_per_step", default_cps))
    starts, p_segm, p_mean = segment_summary(trajs)
    q_idx = np.sort(rng.choice(n, size=min(n, nq), replace=False))
    q_mean = p_mean[q_idx]
    cell_size = 1.0
    grid_lo = q_mean.min(axis=0) - 1e-9
    ncx, ncy = (np.floor((q_mean.max(axis=0) - grid_lo) / cell_size).astype(np.int64) + 1).tolist()
    cx = np.floor((q_mean[:, 0] - grid_lo[0]) / cell_size).astype(np.int64)
    cy = np.floor((q_mean[:, 1] - grid_lo[1]) / cell_size).astype(np.int64)
    cell = cx * ncy + cy
    qord = np.argsort(cell, kind="stable")
    q_idx = q_idx[qord]
    cell = cell[qord]
    cell_start = np.searchsorted(cell, np.arange(ncx * ncy + 1)).astype(np.int64)
    q_trajs = np.ascontiguousarray(trajs[q_idx])
    q_segm = np.ascontiguousarray(p_segm[q_idx])
    q_mx = np.ascontiguousarray(p_mean[q_idx, 0])
    q_my = np.ascontiguousarray(p_mean[q_idx, 1])
    p_mx = np.ascontiguousarray(p_mean[:, 0])
    p_my = np.ascontiguousarray(p_mean[:, 1])
    cur = np.full(len(q_idx), _INITIAL_COST_M)
    cell_max = np.where(np.diff(cell_start) > 0, _INITIAL_COST_M, 0.0)
    available = np.ones(n, dtype=bool)
    chosen = np.empty(k, dtype=np.int64)
    # Lazy evaluation: a gain never grows as the set grows (the objective is submodular), so
    # the last computed gain of a candidate bounds its current gain. Candidates are evaluated
    # in decreasing order of that bound and the rest skipped once the bound falls below the
    # best gain found: the pick is the same as evaluating every candidate of the subset.
    bound = np.full(n, np.inf)
    buf = np.empty(len(starts) - 1)
    evaluated = 0
    for step in range(k):
        avail_idx = np.flatnonzero(available)
        if len(avail_idx) <= cps:
            cand = avail_idx.astype(np.int64)
        else:
            cand = np.sort(rng.choice(len(avail_idx), size=cps, replace=False))
            cand = avail_idx[cand].astype(np.int64)
        gmax = float(cell_max.max())
        args = (p_mx, p_my, q_trajs, q_segm, q_mx, q_my, cur, cell_start, cell_max, grid_lo)
        by_bound = np.argsort(-bound[cand], kind="stable")
        best_gain, best_pos = -1.0, -1
        b0 = 0
        while b0 < len(by_bound):
            top = bound[cand[by_bound[b0]]]
            if best_pos >= 0 and top * (1.0 + 1e-9) < best_gain:
                break
            # Never-evaluated candidates (bound inf) go in one batch, the others by few.
            b1 = b0 + (int(np.isinf(bound[cand[by_bound[b0:]]]).sum()) or _LAZY_BATCH)
            block = by_bound[b0:b1]
            gains = _gains(cand[block], trajs, p_segm, *args, cell_size, ncx, ncy, gmax, starts)
            evaluated += len(block)
            bound[cand[block]] = gains
            for pos, g in zip(block.tolist(), gains.tolist(), strict=True):
                if g > best_gain or (g == best_gain and pos < best_pos):
                    best_gain, best_pos = g, pos
            b0 = b1
        best = int(cand[best_pos])
        _gain_one(  # apply the pick: lower cur and cell_max
            trajs[best], p_segm[best], p_mx[best], p_my[best], *args[2:],
            cell_size, ncx, ncy, gmax, starts, buf, True,
        )  # fmt: skip
        chosen[step] = best
        available[best] = False
    info = {
        "num_queries": len(q_idx),
        "candidates_per_step": int(cps),
        "delta": delta,
        "bag_lb_min_ade": round(float(cur.mean()), 6),
        "gain_evaluations": int(evaluated),
    }
    return SampleResult(chosen, info)


# --------------------------------------------------------------------------------------------
# The registry's entry points: one signature (pool, k, seed, tau, checked params) for all five.


def sample_random(
    trajs: NDArrayFloat64, k: int, seed: int, tau: float, params: dict[str, Any]
) -> SampleResult:
    """``random``: the first k entries of a seeded permutation (``tau`` unused)."""
    return _random(trajs, k, seed)


def sample_random_threshold(
    trajs: NDArrayFloat64, k: int, seed: int, tau: float, params: dict[str, Any]
) -> SampleResult:
    """``random-threshold`` (Ran-Samp@tau): ``random``, then drop near-duplicates (< tau)."""
    return _random_threshold(trajs, k, seed, tau)


def sample_rids(
    trajs: NDArrayFloat64, k: int, seed: int, tau: float, params: dict[str, Any]
) -> SampleResult:
    """``rids``: Ran-Samp@tau refilled recursively to exactly k (``allow_short``: may stop)."""
    return _rids(trajs, k, seed, tau, bool(params.get("allow_short", False)))


def sample_covernet(
    trajs: NDArrayFloat64, k: int, seed: int, tau: float, params: dict[str, Any]
) -> SampleResult:
    """``covernet``: greedy ``eps``-cover of a seeded ``universe_size`` sample (``tau`` unused)."""
    eps = check_positive("eps", params.get("eps", DEFAULT_COVER_EPS_M))
    universe = check_count("universe_size", params.get("universe_size", DEFAULT_COVER_UNIVERSE))
    return _covernet(trajs, k, seed, eps, universe)


def sample_metric(
    trajs: NDArrayFloat64, k: int, seed: int, tau: float, params: dict[str, Any]
) -> SampleResult:
    """``metric``: minADE-driven greedy facility location (``tau`` unused)."""
    return _metric(trajs, k, seed, params)
