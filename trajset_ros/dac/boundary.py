# ruff: noqa: RUF046  (numba needs the explicit int() around math.floor / math.ceil)
"""Cell states of the exact drivable area: which cells an edge comes near, and their clearance.

:func:`edge_cells` finds the raster cells a polygon edge comes within half a cell diagonal of
(the boundary cells, decided per point by ``trajset_ros.dac.exact``); :func:`make_skip_code` packs
each cell's state and its chessboard clearance into the one byte the skipping DAC kernel reads.
"""

from __future__ import annotations

import math
from typing import Final

import numba as nb
import numpy as np

from trajset_ros.core.array_types import NDArrayFloat64, NDArrayInt, NDArrayUInt8

STATE_OFF: Final[int] = 0
STATE_ON: Final[int] = 1
STATE_BOUNDARY: Final[int] = 2
CODE_OFF: Final[int] = 0
CODE_BOUNDARY: Final[int] = 1
CLEARANCE_CAP: Final[int] = 254  # clearance D is stored as D + 1 in a uint8


@nb.njit(cache=True, nogil=True)
def edge_cells(
    edges: NDArrayFloat64,
    x0: float,
    y0: float,
    res: float,
    height: int,
    width: int,
    fill: bool,
    out_cell: NDArrayInt,
    out_edge: NDArrayInt,
) -> int:  # pragma: no cover - numba
    """Cells whose centre is within half a diagonal (+ slack) of each edge: count or fill."""
    rad = res * 0.7072
    rad2 = rad * rad
    n = 0
    for e in range(edges.shape[0]):
        ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        c0 = max(0, int(math.ceil((min(ax, bx) - rad - x0) / res - 0.5)))
        c1 = min(width - 1, int(math.floor((max(ax, bx) + rad - x0) / res - 0.5)))
        r0 = max(0, int(math.ceil((min(ay, by) - rad - y0) / res - 0.5)))
        r1 = min(height - 1, int(math.floor((max(ay, by) + rad - y0) / res - 0.5)))
        dx, dy = bx - ax, by - ay
        len2 = dx * dx + dy * dy
        for r in range(r0, r1 + 1):
            cy = y0 + (r + 0.5) * res
            for c in range(c0, c1 + 1):
                cx = x0 + (c + 0.5) * res
                t = 0.0
                if len2 > 0.0:
                    t = ((cx - ax) * dx + (cy - ay) * dy) / len2
                    t = min(1.0, max(0.0, t))
                ex = ax + t * dx - cx
                ey = ay + t * dy - cy
                if ex * ex + ey * ey <= rad2:
                    if fill:
                        out_cell[n] = r * width + c
                        out_edge[n] = e
                    n += 1
    return n


@nb.njit(cache=True, nogil=True)
def make_skip_code(state: NDArrayUInt8) -> NDArrayUInt8:  # pragma: no cover - numba
    """Per cell: 0 off-road, 1 boundary, else 1 + chessboard distance to a non-drivable cell.

    The distance (cells, capped at :data:`CLEARANCE_CAP`) is to the nearest cell whose state is
    not ``STATE_ON``; cells outside the grid count as not drivable. Two raster passes (forward
    and backward) of the 8-neighbour chamfer with unit weights, exact for the chessboard metric.
    The passes keep the distance capped at ``CLEARANCE_CAP + 1`` in one byte per cell (capping
    commutes with ``min(d + 1)``, so the capped result is exact): the scratch costs one byte
    per cell, not eight.
    """
    h, w = state.shape
    cap = CLEARANCE_CAP + 1
    d = np.empty((h, w), dtype=np.uint8)
    for r in range(h):
        for c in range(w):
            if state[r, c] != STATE_ON:
                d[r, c] = 0
                continue
            # distance to the grid's outside
            v = min(min(r, c), min(h - 1 - r, w - 1 - c)) + 1
            v = min(v, cap)
            if r > 0:
                v = min(v, int(d[r - 1, c]) + 1)
                if c > 0:
                    v = min(v, int(d[r - 1, c - 1]) + 1)
                if c < w - 1:
                    v = min(v, int(d[r - 1, c + 1]) + 1)
            if c > 0:
                v = min(v, int(d[r, c - 1]) + 1)
            d[r, c] = v
    for r in range(h - 1, -1, -1):
        for c in range(w - 1, -1, -1):
            v = int(d[r, c])
            if v == 0:
                continue
            if r < h - 1:
                v = min(v, int(d[r + 1, c]) + 1)
                if c > 0:
                    v = min(v, int(d[r + 1, c - 1]) + 1)
                if c < w - 1:
                    v = min(v, int(d[r + 1, c + 1]) + 1)
            if c < w - 1:
                v = min(v, int(d[r, c + 1]) + 1)
            d[r, c] = v
    out = d  # rewritten in place: each cell reads only its own distance
    for r in range(h):
        for c in range(w):
            if state[r, c] == STATE_ON:
                out[r, c] = min(int(d[r, c]), CLEARANCE_CAP) + 1
            else:
                out[r, c] = CODE_OFF if state[r, c] == STATE_OFF else CODE_BOUNDARY
    return out
