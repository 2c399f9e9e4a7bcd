"""Placing an actor-frame set at a track's pose: the one home of the placement arithmetic.

``xy = local @ R(yaw).T + p`` (SPEC section 2), the inverse of Algorithm 1's normalization
(lines 3-4). Per point, in float64: ``X = c * lx - s * ly + x``, ``Y = s * lx + c * ly + y``
with ``c, s = cos(yaw), sin(yaw)``. :func:`place_point` is that formula as a numba helper that
every kernel placing points inlines (the DAC pose kernels, :func:`place_set`);
``trajset_ros.core.geometry.to_map_frame`` is its plain-numpy reference in the tests.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from trajset_ros.core.array_types import NDArrayFloat, NDArrayFloat32


@nb.njit(cache=True, inline="always")
def place_point(
    lx: float, ly: float, c: float, s: float, x: float, y: float
) -> tuple[float, float]:  # pragma: no cover - numba
    """One actor-frame point placed at the pose (x, y) with rotation (c, s) = (cos, sin) yaw.

    Args:
        lx: actor-frame x (float64).
        ly: actor-frame y (float64).
        c: cos(yaw).
        s: sin(yaw).
        x: pose x in the map frame.
        y: pose y in the map frame.

    Returns:
        (X, Y) in the map frame, float64.
    """
    return c * lx - s * ly + x, s * lx + c * ly + y


@nb.njit(cache=True)
def _place_kernel(
    local: NDArrayFloat32, c: float, s: float, x: float, y: float, out: NDArrayFloat32
) -> None:  # pragma: no cover - numba
    for i in range(local.shape[0]):
        for j in range(local.shape[1]):
            out[i, j, 0], out[i, j, 1] = place_point(
                np.float64(local[i, j, 0]), np.float64(local[i, j, 1]), c, s, x, y
            )


def place_set(local: NDArrayFloat, x: float, y: float, yaw: float) -> NDArrayFloat32:
    """Place an actor-frame set at a pose (computed in float64 per point, stored as float32).

    Args:
        local: (K, T, 2) anchors in the actor frame (converted to float32).
        x: pose x in the map frame.
        y: pose y in the map frame.
        yaw: pose heading in radians.

    Returns:
        (K, T, 2) float32 anchors in the map frame.
    """
    arr = np.ascontiguousarray(local, dtype=np.float32)
    out = np.empty_like(arr)
    _place_kernel(arr, math.cos(yaw), math.sin(yaw), float(x), float(y), out)
    return out
