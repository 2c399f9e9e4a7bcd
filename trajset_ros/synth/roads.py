"""Building one road of a synthetic network: its axis, lanes, segment cuts and lane ids.

Lanes along a road are split into segments of 12-60 m at cuts shared by all lanes of the road,
so neighbours line up; lane ids are sequential nine-digit AV2-like ids from a random base.
"""

from __future__ import annotations

import itertools
import math
from typing import Final

import numpy as np

from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat64, NDArrayInt
from trajset_ros.synth.network import LaneDraft, Road

AXIS_STEP_M: Final[float] = 4.0


MIN_SEGMENT_M: Final[float] = 20.0


MAX_SEGMENT_M: Final[float] = 60.0


class LaneIds:
    """Sequential AV2-like lane ids (nine digits) from a random base."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.next = int(rng.integers(100_000_000, 400_000_000))

    def take(self) -> int:
        """The next id."""
        self.next += 1
        return self.next


def road_axis(
    start: NDArrayFloat64,
    heading0: float,
    length: float,
    curvature_sections: list[tuple[float, float]],
) -> tuple[NDArrayFloat64, NDArrayFloat64, NDArrayFloat64]:
    """Sample a road axis.

    Args:
        start: (2,) first axis point.
        heading0: heading at the start.
        length: total length in metres.
        curvature_sections: (start arclength, curvature) pairs; curvature holds until the next.

    Returns:
        (N, 2) points, (N,) headings, (N,) curvature per sample.
    """
    n = math.ceil(length / AXIS_STEP_M) + 1
    s = np.arange(n, dtype=np.float64) * AXIS_STEP_M
    kappa = np.zeros(n, dtype=np.float64)
    for s_start, k in curvature_sections:
        kappa[s >= s_start] = k
    # heading integrates curvature between samples (midpoint rule keeps the offsets parallel)
    dpsi = np.concatenate([[0.0], 0.5 * (kappa[1:] + kappa[:-1]) * AXIS_STEP_M])
    psi = heading0 + np.cumsum(dpsi)
    mid = psi[:-1] + 0.5 * np.diff(psi)
    steps = AXIS_STEP_M * np.stack([np.cos(mid), np.sin(mid)], axis=1)
    pts = np.vstack([start[None, :], start[None, :] + np.cumsum(steps, axis=0)])
    return pts, psi, kappa


def _cuts(n_samples: int, rng: np.random.Generator, first_max: float | None = None) -> NDArrayInt:
    """Segment cut indices along an axis of ``n_samples`` samples (pieces of 12-60 m)."""
    lo = int(MIN_SEGMENT_M / AXIS_STEP_M)
    hi = int(MAX_SEGMENT_M / AXIS_STEP_M)
    cuts = [0]
    while cuts[-1] < n_samples - 1:
        top = hi
        if first_max is not None and len(cuts) == 1:
            top = max(lo + 1, int(first_max / AXIS_STEP_M))
        cuts.append(cuts[-1] + int(rng.integers(lo, top + 1)))
    cuts[-1] = n_samples - 1
    if len(cuts) > 2 and cuts[-1] - cuts[-2] < lo:  # split the last two pieces evenly
        cuts[-2] = (cuts[-3] + cuts[-1]) // 2
    return np.asarray(cuts, dtype=np.int64)


def thin_boundary(curvature: NDArrayFloat64) -> NDArrayBool:
    """Which samples of a boundary to keep (AV2 boundaries are sparse on straight runs).

    Kept: the ends, curve samples (every other one on gentle curves), curve starts and ends,
    and a vertex every 60 m on straight runs.
    """
    n = len(curvature)
    idx = np.arange(n)
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    curved = curvature != 0.0
    sharp = np.abs(curvature) > 1.0 / 50.0
    keep |= sharp | (curved & (idx % 2 == 0))
    change = np.flatnonzero(np.diff(curved.astype(np.int8)) != 0)
    keep[change] = True
    keep[np.minimum(change + 1, n - 1)] = True
    keep |= ~curved & (idx % int(60.0 / AXIS_STEP_M) == 0)
    return keep


def build_road(
    lanes: dict[int, LaneDraft],
    ids: LaneIds,
    road_index: int,
    axis: tuple[NDArrayFloat64, NDArrayFloat64, NDArrayFloat64],
    n_fwd: int,
    n_bwd: int,
    lane_width: float,
    bike_width: float,
    median: float,
    rng: np.random.Generator,
    first_piece_max: float | None = None,
) -> Road:
    """Create the lane segments of one road and return the road."""
    pts, psi, kappa = axis
    cuts = _cuts(len(pts), rng, first_piece_max)
    n_pieces = len(cuts) - 1
    half_med = 0.5 * median
    fwd_ids = tuple(tuple(ids.take() for _ in range(n_pieces)) for _ in range(n_fwd))
    bwd_ids = tuple(tuple(ids.take() for _ in range(n_pieces)) for _ in range(n_bwd))
    fwd_bike = tuple(ids.take() for _ in range(n_pieces)) if bike_width > 0 and n_fwd else ()
    bwd_bike = tuple(ids.take() for _ in range(n_pieces)) if bike_width > 0 and n_bwd else ()
    half_right = half_med + n_fwd * lane_width + (bike_width if fwd_bike else 0.0)
    half_left = half_med + n_bwd * lane_width + (bike_width if bwd_bike else 0.0)
    road = Road(
        axis=pts,
        headings=psi,
        curvature=kappa,
        cuts=cuts,
        lane_width=lane_width,
        bike_width=bike_width,
        median=median,
        fwd=fwd_ids,
        bwd=bwd_ids,
        fwd_bike=fwd_bike,
        bwd_bike=bwd_bike,
        half_right=half_right,
        half_left=half_left,
    )
    nrm = road.normals()
    center_mark = "DOUBLE_SOLID_YELLOW" if median < 0.5 else "SOLID_YELLOW"
    if n_fwd == 0 or n_bwd == 0:
        center_mark = "NONE"
    for p in range(n_pieces):
        i0, i1 = int(cuts[p]), int(cuts[p + 1])
        ax = pts[i0 : i1 + 1]
        nn = nrm[i0 : i1 + 1]
        keep = thin_boundary(kappa[i0 : i1 + 1])
        # forward lanes: offsets to the right, inner lane 0
        for direction in (1, -1):
            n_dir = n_fwd if direction == 1 else n_bwd
            id_table = fwd_ids if direction == 1 else bwd_ids
            bike_ids = fwd_bike if direction == 1 else bwd_bike
            other = bwd_ids if direction == 1 else fwd_ids
            for i in range(n_dir):
                d_c = direction * (half_med + (i + 0.5) * lane_width)
                d_in = direction * (half_med + i * lane_width)
                d_out = direction * (half_med + (i + 1) * lane_width)
                center = ax + d_c * nn
                inner = (ax + d_in * nn)[keep]
                outer = (ax + d_out * nn)[keep]
                if direction == 1:  # driving along the axis: right is outward
                    left_b, right_b = inner, outer
                else:  # driving against the axis: reverse, right is still outward
                    center, left_b, right_b = center[::-1], inner[::-1], outer[::-1]
                lane_id = id_table[i][p]
                left_nb = id_table[i - 1][p] if i > 0 else (other[0][p] if other else None)
                right_nb = (
                    id_table[i + 1][p] if i + 1 < n_dir else (bike_ids[p] if bike_ids else None)
                )
                left_mark = "DASHED_WHITE" if i > 0 else center_mark
                if i + 1 < n_dir:
                    right_mark = "DASHED_WHITE"
                else:
                    right_mark = "SOLID_WHITE" if bike_ids else "NONE"
                lanes[lane_id] = LaneDraft(
                    id=lane_id,
                    lane_type="VEHICLE",
                    is_intersection=False,
                    centerline=center,
                    left=left_b,
                    right=right_b,
                    road=road_index,
                    piece=p,
                    lane_index=i,
                    forward=direction == 1,
                    left_neighbor=left_nb,
                    right_neighbor=right_nb,
                    left_mark=left_mark,
                    right_mark=right_mark,
                )
            if bike_ids:
                base = half_med + n_dir * lane_width
                d_c = direction * (base + 0.5 * bike_width)
                center = ax + d_c * nn
                inner = (ax + direction * base * nn)[keep]
                outer = (ax + direction * (base + bike_width) * nn)[keep]
                if direction == 1:
                    left_b, right_b = inner, outer
                else:
                    center, left_b, right_b = center[::-1], inner[::-1], outer[::-1]
                lanes[bike_ids[p]] = LaneDraft(
                    id=bike_ids[p],
                    lane_type="BIKE",
                    is_intersection=False,
                    centerline=center,
                    left=left_b,
                    right=right_b,
                    road=road_index,
                    piece=p,
                    lane_index=-1,
                    forward=direction == 1,
                    left_neighbor=id_table[n_dir - 1][p],
                    left_mark="SOLID_WHITE",
                    right_mark="NONE",
                )
    # chain the pieces: forward p -> p + 1, backward p + 1 -> p
    for table in (*fwd_ids, fwd_bike):
        _chain_lanes(lanes, list(table))
    for table in (*bwd_ids, bwd_bike):
        _chain_lanes(lanes, list(table)[::-1])
    return road


def _chain_lanes(lanes: dict[int, LaneDraft], seq: list[int]) -> None:
    """Link consecutive lanes of ``seq`` as successor and predecessor."""
    for a, b in itertools.pairwise(seq):
        lanes[a].successors.append(b)
        lanes[b].predecessors.append(a)
