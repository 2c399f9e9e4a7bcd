"""Exact nearest-set search under ADE (and FDE) for LB.minADE, LB.minFDE and miss rate.

For every query trajectory q the search returns ``argmin_t ADE(q, t)`` over a trajectory set
and that ADE, exactly (equal to brute force up to float64 rounding), much faster than brute
force. It rests on lower bounds of ADE that are cheap to evaluate:

- segment-mean bound: split the T steps into S segments of lengths L_s with means m_s; by
  the triangle inequality (Jensen) ``sum_{t in s} ||a_t - b_t|| >= L_s ||m_s(a) - m_s(b)||``, so
  ``ADE(a, b) >= LB_S(a, b) = (1/T) sum_s L_s ||m_s(a) - m_s(b)||``;
- mean-point bound (S = 1): ``ADE(a, b) >= ||mean(a) - mean(b)||``, which implies
  ``|mean_x(a) - mean_x(b)| <= ADE(a, b)``.

Search per query (numba, parallel over queries):

1. a first candidate from a KD-tree (scipy ``cKDTree``) on the set's scaled segment means
   (near-nearest under an RMS-like distance); its exact ADE is the radius r;
2. every set member that can beat r has ``|mean_x - mean_x(q)| < r``: a binary search in the set
   sorted by mean x gives that slab; members are then rejected by the mean-point bound, the
   segment-mean bound, and finally by an early-abandoning ADE that adds the exact error of the
   segments done so far to the segment bound of the remaining ones (abandon when the sum
   exceeds the current best);
3. r shrinks whenever a member beats it. When the slab is exhausted, no member outside the
   examined ones can have ADE below r (the radius certificate), so the result is exact.

Ties: among members at exactly the same ADE the lowest index wins, as ``np.argmin`` does.
All arithmetic is float64 (float32 inputs are widened exactly).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numba as nb
import numpy as np
from scipy.spatial import cKDTree

from trajset_ros.core.array_types import NDArrayFloat, NDArrayFloat64, NDArrayInt
from trajset_ros.core.validation import check_trajectories

NUM_SEGMENTS: Final[int] = 6
_SLACK: Final[float] = 1.0 + 1e-12
_SLACK2: Final[float] = _SLACK * _SLACK


@dataclass(frozen=True)
class NearestResult:
    """Nearest set member of every query.

    Attributes:
        index: (Q,) index into the trajectory set of the nearest member.
        distance: (Q,) its distance (ADE or FDE, metres), float64.
    """

    index: NDArrayInt
    distance: NDArrayFloat64

    @classmethod
    def empty(cls) -> NearestResult:
        """The result for no query."""
        return cls(np.empty(0, np.int64), np.empty(0, np.float64))


def segment_starts(num_steps: int, num_segments: int = NUM_SEGMENTS) -> NDArrayInt:
    """Boundaries of the segments of the segment-mean bound.

    Args:
        num_steps: T.
        num_segments: S (reduced to T when T < S).

    Returns:
        (S + 1,) int64 step indices, first 0, last T, as equal as possible.
    """
    s = max(1, min(num_segments, num_steps))
    return np.round(np.linspace(0, num_steps, s + 1)).astype(np.int64)


def segment_means(trajectories: NDArrayFloat64, starts: NDArrayInt) -> NDArrayFloat64:
    """Mean point of every segment of every trajectory.

    Args:
        trajectories: (N, T, 2).
        starts: (S + 1,) segment boundaries from :func:`segment_starts`.

    Returns:
        (N, S, 2) float64 segment means.
    """
    return _segment_means_kernel(np.ascontiguousarray(trajectories, dtype=np.float64), starts)


def segment_summary(
    trajectories: NDArrayFloat64, num_segments: int = NUM_SEGMENTS
) -> tuple[NDArrayInt, NDArrayFloat64, NDArrayFloat64]:
    """Segment boundaries, segment means and mean point of every trajectory (the bounds' input).

    Args:
        trajectories: (N, T, 2).
        num_segments: S.

    Returns:
        (S + 1,) :func:`segment_starts`, (N, S, 2) :func:`segment_means` and (N, 2) mean
        points (the segment means weighted by L_s / T).
    """
    num_steps = trajectories.shape[1]
    starts = segment_starts(num_steps, num_segments)
    segm = segment_means(trajectories, starts)
    mean: NDArrayFloat64 = np.einsum("nsk,s->nk", segm, np.diff(starts) / num_steps)
    return starts, segm, mean


@nb.njit(cache=True, parallel=True)
def _segment_means_kernel(trajs: NDArrayFloat64, starts: NDArrayInt) -> NDArrayFloat64:
    nseg = starts.shape[0] - 1
    out = np.empty((trajs.shape[0], nseg, 2), dtype=np.float64)
    for i in nb.prange(trajs.shape[0]):
        for s in range(nseg):
            sx = 0.0
            sy = 0.0
            for t in range(starts[s], starts[s + 1]):
                sx += trajs[i, t, 0]
                sy += trajs[i, t, 1]
            inv = 1.0 / (starts[s + 1] - starts[s])
            out[i, s, 0] = sx * inv
            out[i, s, 1] = sy * inv
    return out


@nb.njit(cache=True)
def _ade_pair(a: NDArrayFloat64, b: NDArrayFloat64) -> float:
    """ADE of two (T, 2) trajectories."""
    acc = 0.0
    for t in range(a.shape[0]):
        dx = a[t, 0] - b[t, 0]
        dy = a[t, 1] - b[t, 1]
        acc += math.sqrt(dx * dx + dy * dy)
    return float(acc / a.shape[0])


@nb.njit(cache=True)
def _ade_bounded(
    a: NDArrayFloat64,
    b: NDArrayFloat64,
    sa: NDArrayFloat64,
    sb: NDArrayFloat64,
    starts: NDArrayInt,
    buf: NDArrayFloat64,
    bound: float,
) -> float:
    """ADE of a and b, or +inf as soon as it provably exceeds ``bound``.

    ``sa``/``sb`` are the (S, 2) segment means. The abandon tests use a limit inflated by a
    relative 1e-12 so that rounding never abandons a pair at exactly ``bound``: the caller makes
    the final comparison on the returned ADE (``< bound`` for dedup, ``<=`` to keep ties in the
    nearest search).
    """
    nseg = starts.shape[0] - 1
    num_steps = a.shape[0]
    limit = bound * num_steps * _SLACK
    rem = 0.0
    for s in range(nseg):
        dx = sa[s, 0] - sb[s, 0]
        dy = sa[s, 1] - sb[s, 1]
        v = (starts[s + 1] - starts[s]) * math.sqrt(dx * dx + dy * dy)
        buf[s] = v
        rem += v
    if rem > limit:
        return math.inf
    acc = 0.0
    for s in range(nseg):
        rem -= buf[s]
        for t in range(starts[s], starts[s + 1]):
            dx = a[t, 0] - b[t, 0]
            dy = a[t, 1] - b[t, 1]
            acc += math.sqrt(dx * dx + dy * dy)
        if s < nseg - 1 and acc + max(rem, 0.0) > limit:
            return math.inf
    return float(acc / num_steps)


@nb.njit(cache=True, parallel=True)
def _nearest_kernel(
    set_sorted: NDArrayFloat64,
    set_segm: NDArrayFloat64,
    set_mx: NDArrayFloat64,
    set_my: NDArrayFloat64,
    order: NDArrayInt,
    queries: NDArrayFloat64,
    q_segm: NDArrayFloat64,
    guess_pos: NDArrayInt,
    starts: NDArrayInt,
) -> tuple[NDArrayInt, NDArrayFloat64]:
    num_q = queries.shape[0]
    nseg = starts.shape[0] - 1
    w = np.diff(starts).astype(np.float64) / queries.shape[1]
    out_idx = np.empty(num_q, dtype=np.int64)
    out_d = np.empty(num_q, dtype=np.float64)
    for qi in nb.prange(num_q):
        buf = np.empty(nseg, dtype=np.float64)
        q = queries[qi]
        qs = q_segm[qi]
        qmx = 0.0
        qmy = 0.0
        for s in range(nseg):
            qmx += w[s] * qs[s, 0]
            qmy += w[s] * qs[s, 1]
        gp = guess_pos[qi]
        best = _ade_pair(q, set_sorted[gp])
        best_idx = order[gp]
        # Bounds are compared with a relative slack of 1e-12 so that rounding never rejects a
        # member whose ADE equals the current best (ties must reach the index comparison).
        lo = np.searchsorted(set_mx, qmx - best * _SLACK)
        for p in range(lo, set_mx.shape[0]):
            dx = set_mx[p] - qmx
            if dx > best * _SLACK:
                break
            if p == gp:
                continue
            dy = set_my[p] - qmy
            if dx * dx + dy * dy > best * best * _SLACK2:
                continue
            d = _ade_bounded(q, set_sorted[p], qs, set_segm[p], starts, buf, best)
            if d < best or (d == best and order[p] < best_idx):
                best = d
                best_idx = order[p]
        out_idx[qi] = best_idx
        out_d[qi] = best
    return out_idx, out_d


def prepare_queries(
    trajectory_set: object, queries: object
) -> tuple[NDArrayFloat64, NDArrayFloat64]:
    """Checked (K >= 1, T, 2) set and (Q >= 0, T, 2) queries with the same T, as float64."""
    tset = check_trajectories("trajectory_set", trajectory_set)
    q = check_trajectories("queries", queries, allow_empty=True, num_steps=tset.shape[1])
    return tset, q


def _feature(segm: NDArrayFloat64, starts: NDArrayInt, num_steps: int) -> NDArrayFloat64:
    """KD-tree features: segment means scaled by sqrt(L_s / T), flattened to (N, 2S)."""
    scale = np.sqrt(np.diff(starts) / num_steps)
    out: NDArrayFloat64 = (segm * scale[None, :, None]).reshape(len(segm), -1)
    return out


def nearest_ade(
    trajectory_set: NDArrayFloat, queries: NDArrayFloat, *, workers: int = -1
) -> NearestResult:
    """Exact ADE-nearest member of ``trajectory_set`` for every query (see module docstring).

    Args:
        trajectory_set: (K, T, 2) set T' (K >= 1).
        queries: (Q, T, 2) query trajectories (Q may be 0).
        workers: threads of the KD-tree query (-1: all cores).

    Returns:
        The nearest member index (Q,) and its ADE (Q,) for every query.

    Raises:
        TrajectoryArrayError: empty set, wrong shapes, step counts that differ, NaN values.
    """
    tset, q = prepare_queries(trajectory_set, queries)
    if len(q) == 0:
        return NearestResult.empty()
    num_steps = tset.shape[1]
    starts, s_segm, s_mean = segment_summary(tset)
    q_segm = segment_means(q, starts)
    order = np.argsort(s_mean[:, 0], kind="stable").astype(np.int64)
    inverse = np.empty_like(order)
    inverse[order] = np.arange(len(order))
    tree = cKDTree(_feature(s_segm, starts, num_steps))
    _, guess = tree.query(_feature(q_segm, starts, num_steps), k=1, workers=workers)
    idx, dist = _nearest_kernel(
        np.ascontiguousarray(tset[order]),
        np.ascontiguousarray(s_segm[order]),
        np.ascontiguousarray(s_mean[order, 0]),
        np.ascontiguousarray(s_mean[order, 1]),
        order,
        q,
        q_segm,
        inverse[np.asarray(guess, dtype=np.int64)],
        starts,
    )
    return NearestResult(idx, dist)


def nearest_fde(
    trajectory_set: NDArrayFloat, queries: NDArrayFloat, *, workers: int = -1
) -> NearestResult:
    """Exact FDE-nearest member (min over the set of the endpoint distance) per query.

    FDE is the Euclidean distance of the final points, so an exact KD-tree query on the set's
    endpoints answers it.

    Args:
        trajectory_set: (K, T, 2) set (K >= 1).
        queries: (Q, T, 2) queries.
        workers: threads of the KD-tree query (-1: all cores).

    Returns:
        Member index with the smallest FDE and that FDE per query.
    """
    tset, q = prepare_queries(trajectory_set, queries)
    if len(q) == 0:
        return NearestResult.empty()
    tree = cKDTree(tset[:, -1, :])
    dist, idx = tree.query(q[:, -1, :], k=1, workers=workers)
    return NearestResult(np.asarray(idx, np.int64), np.asarray(dist, np.float64))
