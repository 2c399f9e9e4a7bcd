"""The DAC kernel at a pose: test a set's anchors and write the kept ones, in one pass.

One numba kernel (:func:`_pose_kernel`) visits rows of an actor-frame set, places each anchor at
the pose (``trajset_ros.dac.placement``, SPEC section 2) and, as asked:

- tests it against the exact drivable area (``trajset_ros.dac.exact``; SPEC section 4): the
  final point first, then from the first point on, stopping at the first off-road point, and
  skipping the points a looked-up point's clearance vouches for. Per cell the clearance D is the
  chessboard distance (cells) to the nearest cell that is not fully drivable, packed with the
  state in one byte (0 off-road, 1 boundary, v >= 2 drivable with D = v - 1), so a point p_t in
  a cell of clearance D vouches for every later point p_t' with
  ``arc(t') - arc(t) < (D - 1) * res`` (the chord never exceeds the arc, the chessboard distance
  never the Euclidean one). The pose's own cell vouches the same way for whole anchors, looked up
  once per pass: an anchor whose reach bound ``|p_0| + arc(T - 1)`` (actor frame: the largest
  distance any of its points can have from the pose) is below ``(D_pose - 1) * res`` lies in
  fully drivable cells and is kept without a lookup. The answer is unchanged:
  ``trajset_ros.dac.reference`` looks up every point;
- writes each kept anchor (every visited one when not testing) straight into flat output
  buffers: x, y float32 pairs (M x T x 2, row-major) in the map frame or the actor frame, and
  optionally the 16-byte cloud points (x, y, z = 0 float32, anchor id uint32).

:func:`dac_mask_exact_at_pose` and :func:`outside_counts_at_pose` test only (the builder, the
evaluation and the pruning rule); :func:`kept_at_pose` tests and writes (the serving core, through
``trajset_ros.dac.prune.prune_place``); :func:`place_kept` writes given anchors.
"""

from __future__ import annotations

import array
import math
import threading
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Final

import numba as nb
import numpy as np
import numpy.typing as npt

from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat, NDArrayFloat32, NDArrayUInt8
from trajset_ros.core.kernel_threads import run_split
from trajset_ros.core.validation import TrajectoryArrayError
from trajset_ros.dac.boundary import CODE_BOUNDARY, CODE_OFF
from trajset_ros.dac.exact import (
    BoundaryIndex,
    ExactDrivableArea,
    NDArrayInt32,
    boundary_on_road,
    point_cell,
)
from trajset_ros.dac.placement import place_point

NDArrayUInt32 = npt.NDArray[np.uint32]

# Slack on the skip distance (m): covers float32 rounding of the stored arc lengths (about
# 1e-5 m at 100 m) and of the cell index at a cell edge, by two orders of magnitude.
SKIP_SLACK_M: Final[float] = 1e-3
CLOUD_POINT_STEP: Final[int] = 16  # bytes per cloud point: x, y, z float32, anchor id uint32
CLOUD_WORDS: Final[int] = CLOUD_POINT_STEP // 4


def arc_lengths(trajectories: NDArrayFloat) -> NDArrayFloat32:
    """Cumulative length along each trajectory, from its first point.

    Args:
        trajectories: (K, T, 2) trajectories (any frame: lengths are rotation invariant).

    Returns:
        (K, T) float32, ``arc[:, 0] = 0``, non-decreasing along each row.
    """
    arr = np.asarray(trajectories, dtype=np.float64)
    seg = np.sqrt(np.sum(np.diff(arr, axis=1) ** 2, axis=-1))
    arc = np.zeros(arr.shape[:2], dtype=np.float64)
    np.cumsum(seg, axis=1, out=arc[:, 1:])
    return arc.astype(np.float32)


@nb.njit(cache=True, nogil=True)
def _pose_kernel(
    local: NDArrayFloat,
    arc: NDArrayFloat32,
    rows: NDArrayUInt32,
    ox: float,
    oy: float,
    c: float,
    s: float,
    place: bool,
    code: NDArrayUInt8,
    x0: float,
    y0: float,
    res: float,
    index: BoundaryIndex,
    test: bool,
    count_all: bool,
    counts: NDArrayInt32,
    write: bool,
    out_xy: NDArrayFloat32,
    with_cloud: bool,
    cloud_f32: NDArrayFloat32,
    cloud_u32: NDArrayUInt32,
    out_ids: NDArrayUInt32,
) -> int:  # pragma: no cover - numba
    """Visit ``rows``: test each (``counts[j]`` off-road points), write the kept ones.

    Without ``count_all`` the test stops at the first off-road point (``counts[j]`` is 0 or 1).
    Without ``test`` every visited anchor is kept. Returns how many were written.
    """
    h, w = code.shape
    inv = 1.0 / res
    n_steps = local.shape[1]
    m = 0
    # The pose's clearance: an anchor all of whose points lie within it is inside (no lookup).
    vouch = -1.0
    if test:
        r0, c0 = point_cell(ox, oy, x0, y0, inv, h, w)
        if r0 >= 0 and int(code[r0, c0]) > CODE_BOUNDARY:
            vouch = (float(code[r0, c0]) - 2.0) * res - SKIP_SLACK_M
    for j in range(rows.shape[0]):
        i = rows[j]
        off = 0
        if test and vouch > 0.0:
            l0x = float(local[i, 0, 0])
            l0y = float(local[i, 0, 1])
            if math.sqrt(l0x * l0x + l0y * l0y) + float(arc[i, n_steps - 1]) < vouch:
                counts[j] = 0
                test_this = False
            else:
                test_this = True
        else:
            test_this = test
        if test_this:
            # Stopping at the first off-road point: the final point first (most leavers fail
            # there), then from the first point on.
            first = not count_all
            t = 0 if count_all else n_steps - 1
            while t < n_steps:
                px, py = place_point(float(local[i, t, 0]), float(local[i, t, 1]), c, s, ox, oy)
                row, col = point_cell(px, py, x0, y0, inv, h, w)
                v = 0
                if row >= 0:
                    v = int(code[row, col])
                    if v == CODE_BOUNDARY:
                        # On the road: clearance 1, vouches for no other point.
                        on = boundary_on_road(px, py, row, col, w, x0, y0, res, index)
                        v = 2 if on else CODE_OFF
                if v == CODE_OFF:
                    off += 1
                    if not count_all:
                        break
                    t += 1
                    continue
                if first:
                    first = False
                    t = 0
                    continue
                reach = arc[i, t] + (float(v) - 2.0) * res - SKIP_SLACK_M
                t += 1
                while t < n_steps and arc[i, t] < reach:  # vouched for by this clearance
                    t += 1
            counts[j] = off
        if write and off == 0:
            for t in range(n_steps):
                lx = np.float64(local[i, t, 0])
                ly = np.float64(local[i, t, 1])
                if place:  # the placement of trajset_ros.dac.placement (one home)
                    mx, my = place_point(lx, ly, c, s, ox, oy)
                    x = np.float32(mx)
                    y = np.float32(my)
                else:
                    x = np.float32(lx)
                    y = np.float32(ly)
                k = m * n_steps + t
                out_xy[2 * k] = x
                out_xy[2 * k + 1] = y
                if with_cloud:
                    cloud_f32[4 * k] = x
                    cloud_f32[4 * k + 1] = y
                    cloud_f32[4 * k + 2] = 0.0
                    cloud_u32[4 * k + 3] = i
            out_ids[m] = i
            m += 1
    return m


@dataclass(frozen=True)
class KeptAnchors:
    """Kept anchors written into flat buffers (:func:`kept_at_pose`, :func:`place_kept`).

    Attributes:
        ids: (M,) uint32 ascending indices of the kept anchors in the set.
        xy: ``array.array('f')`` of M * T * 2 floats (row-major anchor, step, x/y) in the output
            frame (the map frame when placed, else the actor frame).
        cloud: ``array.array('B')`` of M * T * 16 bytes, points (x, y, z = 0, anchor id), or
            None when not asked for.
    """

    ids: NDArrayUInt32
    xy: array.array[float]
    cloud: array.array[int] | None


_NO_COUNTS: Final = np.zeros(0, np.int32)
_NO_U32: Final = np.zeros(0, np.uint32)
_NO_F32: Final = np.zeros(0, np.float32)
# The test's arguments when only writing (not read; the real ones' types, one compilation).
_NO_ARC: Final = np.zeros((1, 1), np.float32)
_NO_CODE: Final = np.zeros((1, 1), np.uint8)
_NO_INDEX: Final[BoundaryIndex] = (
    np.zeros(0, np.int64),
    np.zeros(0, np.uint8),
    np.zeros(1, np.int64),
    np.zeros(0, np.uint8),
    np.zeros(1, np.int64),
    np.zeros((0, 4), np.float64),
)


class _Scratch(threading.local):
    """Per-thread scratch buffers of the written rows, kept between calls.

    A buffer of a few MB allocated per answer comes back as fresh pages, and touching them
    costs a page fault per 4 KiB (more than the kernel pass itself); the kept rows are copied
    out of the scratch into buffers of exactly M anchors.
    """

    def __init__(self) -> None:
        self.words: dict[str, NDArrayFloat32] = {}

    def get(self, name: str, n: int) -> NDArrayFloat32:
        """A float32 buffer of at least ``n`` words (its first ``n``)."""
        buf = self.words.get(name)
        if buf is None or buf.shape[0] < n:
            buf = np.empty(n, np.float32)
            self.words[name] = buf
        return buf[:n]


_SCRATCH: Final = _Scratch()


def _run(
    area: ExactDrivableArea | None,
    local: NDArrayFloat,
    arc: NDArrayFloat32 | None,
    rows: NDArrayUInt32,
    pose: tuple[float, float, float],
    *,
    place: bool,
    test: bool,
    count_all: bool,
    write: bool,
    cloud: bool,
    pool: Executor | None,
    parts: int,
) -> tuple[NDArrayInt32, KeptAnchors]:
    """Split ``rows`` into chunks, run the kernel on each; counts and the written anchors."""
    n, t_steps = int(rows.shape[0]), int(local.shape[1])
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    if area is not None:
        code, r, index = area.skip_code, area.raster, area.index
        x0, y0, res = r.x0, r.y0, r.resolution_m
    else:  # writing only: the test's arguments are not read
        code, x0, y0, res, index = _NO_CODE, 0.0, 0.0, 1.0, _NO_INDEX
    lengths = arc if arc is not None else _NO_ARC
    counts = np.zeros(n, np.int32) if test else _NO_COUNTS
    ids = _SCRATCH.get("ids", n).view(np.uint32) if write else _NO_U32
    xy = _SCRATCH.get("xy", n * t_steps * 2) if write else _NO_F32
    points = _SCRATCH.get("cloud", n * t_steps * CLOUD_WORDS) if write and cloud else _NO_F32
    points_u32 = points.view(np.uint32)
    w = CLOUD_WORDS if cloud else 0

    def chunk(lo: int, hi: int) -> tuple[int, int]:  # rows lo..hi, written from row lo
        m: int = _pose_kernel(
            local, lengths, rows[lo:hi], float(x), float(y), c, s, place,
            code, x0, y0, res, index, test, count_all, counts[lo:hi] if test else counts,
            write, xy[lo * t_steps * 2 : hi * t_steps * 2] if write else xy,
            write and cloud,
            points[lo * t_steps * w : hi * t_steps * w] if cloud else points,
            points_u32[lo * t_steps * w : hi * t_steps * w] if cloud else points_u32,
            ids[lo:hi] if write else ids,
        )  # fmt: skip
        return lo, m

    written = run_split(pool, parts, n, chunk)
    if not write:
        return counts, KeptAnchors(ids=_NO_U32, xy=array.array("f"), cloud=None)
    # The chunks' kept rows, in order, into buffers of exactly M anchors.
    out_xy = array.array("f")
    out_cloud = array.array("B") if cloud else None
    kept_ids = []
    for lo, m in written:
        out_xy.frombytes(xy[lo * t_steps * 2 : (lo + m) * t_steps * 2].view(np.uint8).data)
        if out_cloud is not None:
            part = points[lo * t_steps * w : (lo + m) * t_steps * w]
            out_cloud.frombytes(part.view(np.uint8).data)
        kept_ids.append(ids[lo : lo + m])
    kept = kept_ids[0].copy() if len(kept_ids) == 1 else np.concatenate(kept_ids)
    return counts, KeptAnchors(ids=kept, xy=out_xy, cloud=out_cloud)


def _all_rows(k: int) -> NDArrayUInt32:
    return np.arange(k, dtype=np.uint32)


def _test_run(
    area: ExactDrivableArea,
    trajectories_local: NDArrayFloat,
    x: float,
    y: float,
    yaw: float,
    arc: NDArrayFloat32 | None,
    pool: Executor | None,
    parts: int,
    count_all: bool,
) -> NDArrayInt32:
    arr = kernel_input(trajectories_local)
    counts, _ = _run(
        area, arr, _checked_arcs(arr, arc), _all_rows(int(arr.shape[0])), (x, y, yaw),
        place=True, test=True, count_all=count_all, write=False, cloud=False,
        pool=pool, parts=parts,
    )  # fmt: skip
    return counts


def _checked_arcs(arr: NDArrayFloat, arc: NDArrayFloat32 | None) -> NDArrayFloat32:
    lengths = arc_lengths(arr) if arc is None else np.ascontiguousarray(arc, dtype=np.float32)
    if lengths.shape != arr.shape[:2]:
        raise TrajectoryArrayError(f"arc: expected shape {arr.shape[:2]}, got {lengths.shape}")
    return lengths


def dac_mask_exact_at_pose(
    area: ExactDrivableArea,
    trajectories_local: NDArrayFloat,
    x: float,
    y: float,
    yaw: float,
    arc: NDArrayFloat32 | None = None,
    pool: Executor | None = None,
    parts: int = 1,
) -> NDArrayBool:
    """Exact per-anchor compliance of an actor-frame set placed at a pose (the paper's DAC).

    The placement ``xy = local @ R(yaw).T + p`` (SPEC section 2) is fused into the kernel, which
    tests an anchor's final point first, stops at its first off-road point, and skips the points
    that a looked-up point's clearance vouches for (module docstring).

    Args:
        area: the map's exact drivable area.
        trajectories_local: (K, T, 2) float32 or float64 set in the actor frame (finite).
        x: pose x.
        y: pose y.
        yaw: pose heading in radians.
        arc: (K, T) :func:`arc_lengths` of the set (computed here when None; a caller that
            tests one set many times computes it once).
        pool: helper threads to split the anchors over (``core.kernel_threads``), or None.
        parts: number of chunks with a pool (the calling thread runs the first).

    Returns:
        (K,) bool, True where all T placed points lie in the drivable area.
    """
    counts = _test_run(area, trajectories_local, x, y, yaw, arc, pool, parts, False)
    mask: NDArrayBool = counts == 0
    return mask


def outside_counts_at_pose(
    area: ExactDrivableArea,
    trajectories_local: NDArrayFloat,
    x: float,
    y: float,
    yaw: float,
    arc: NDArrayFloat32 | None = None,
    pool: Executor | None = None,
    parts: int = 1,
) -> NDArrayInt32:
    """How many of each anchor's T placed points lie outside the drivable area.

    The same kernel as :func:`dac_mask_exact_at_pose`, with the same arguments (same placement,
    same exact test, same clearance skips), without stopping at the first off-road point:
    ``counts == 0`` is that function's mask.

    Returns:
        (K,) int32 in [0, T].
    """
    return _test_run(area, trajectories_local, x, y, yaw, arc, pool, parts, True)


def kept_at_pose(
    area: ExactDrivableArea,
    trajectories_local: NDArrayFloat,
    x: float,
    y: float,
    yaw: float,
    arc: NDArrayFloat32 | None = None,
    *,
    place: bool = True,
    cloud: bool = False,
    pool: Executor | None = None,
    parts: int = 1,
) -> KeptAnchors:
    """The anchors :func:`dac_mask_exact_at_pose` keeps, written into flat buffers (one pass).

    Args:
        area: the map's exact drivable area.
        trajectories_local: (K, T, 2) float32 or float64 set in the actor frame (finite).
        x: pose x.
        y: pose y.
        yaw: pose heading in radians.
        arc: (K, T) :func:`arc_lengths` of the set (None: computed here).
        place: write the anchors placed at the pose (map frame), else in the actor frame (the
            test is at the pose either way).
        cloud: also write the cloud points.
        pool: helper threads to split the anchors over, or None.
        parts: number of chunks with a pool.

    Returns:
        The kept anchors; ``ids`` equals ``flatnonzero(dac_mask_exact_at_pose(...))`` and the
        buffers equal :func:`place_kept` of those ids.
    """
    arr = kernel_input(trajectories_local)
    _, kept = _run(
        area, arr, _checked_arcs(arr, arc), _all_rows(int(arr.shape[0])), (x, y, yaw),
        place=place, test=True, count_all=False, write=True, cloud=cloud,
        pool=pool, parts=parts,
    )  # fmt: skip
    return kept


def place_kept(
    local_set: NDArrayFloat,
    anchor_ids: npt.ArrayLike,
    pose: tuple[float, float, float],
    placed: bool,
    *,
    cloud: bool = False,
    pool: Executor | None = None,
    parts: int = 1,
) -> KeptAnchors:
    """Given anchors of a set in the output frame, straight into flat buffers (no test).

    Args:
        local_set: (K, T, 2) float32 or float64 set in the actor frame.
        anchor_ids: (M,) indices of the anchors in the set, in the order to write them.
        pose: (x, y, yaw) to place at (``xy = local @ R(yaw).T + p``, SPEC section 2).
        placed: place at the pose (output frame ``map``) or keep the actor frame.
        cloud: also write the cloud points.
        pool: helper threads to split the anchors over, or None.
        parts: number of chunks with a pool.

    Returns:
        The anchors' buffers (``ids`` as uint32).

    Raises:
        ValueError: a set of the wrong shape or an index outside it.
    """
    arr = kernel_input(local_set)
    if arr.ndim != 3 or arr.shape[2] != 2:
        raise TrajectoryArrayError(f"anchors: expected shape (K, T, 2), got {arr.shape}")
    ids = np.ascontiguousarray(anchor_ids, dtype=np.int64).reshape(-1)
    if ids.size and (int(ids.max()) >= arr.shape[0] or int(ids.min()) < 0):
        raise TrajectoryArrayError(f"anchor_ids: an index outside a set of {arr.shape[0]}")
    _, kept = _run(
        None, arr, None, ids.astype(np.uint32), pose,
        place=placed, test=False, count_all=False, write=True, cloud=cloud,
        pool=pool, parts=parts,
    )  # fmt: skip
    return kept


def kernel_input(trajectories_local: NDArrayFloat) -> NDArrayFloat:
    """A set as the pose kernels take it: C-contiguous float32 or float64 (no other check)."""
    arr = np.asarray(trajectories_local)
    if arr.dtype not in (np.float32, np.float64):
        arr = arr.astype(np.float64)
    return np.ascontiguousarray(arr)
