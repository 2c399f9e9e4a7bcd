"""Input checks shared by the set kernels (metrics, nearest search, dedup, samplers, DAC).

Every check raises :class:`TrajectoryArrayError` (a ``ValueError``) whose message names the
argument at fault, so a caller sees ``queries: NaN or infinite coordinate in trajectory 17``
rather than a numba type error or a silent NaN result.
"""

from __future__ import annotations

import math
from typing import Any, overload

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat32, NDArrayFloat64
from trajset_ros.core.errors import TrajsetError


class TrajectoryArrayError(TrajsetError):
    """A trajectory array or a set parameter that the set kernels cannot use."""


@overload
def check_trajectories(
    name: str, value: object, *, allow_empty: bool = False, num_steps: int | None = None
) -> NDArrayFloat64: ...


@overload
def check_trajectories(
    name: str,
    value: object,
    *,
    allow_empty: bool = False,
    num_steps: int | None = None,
    dtype: type[np.float32],
) -> NDArrayFloat32: ...


def check_trajectories(
    name: str,
    value: object,
    *,
    allow_empty: bool = False,
    num_steps: int | None = None,
    dtype: Any = np.float64,
) -> Any:
    """Validate an (N, T, 2) trajectory array and return it C-contiguous in ``dtype``.

    Args:
        name: the argument name, used in error messages.
        value: the array (anything ``np.asarray`` accepts).
        allow_empty: whether N = 0 is acceptable.
        num_steps: the required T, if any (for example the other operand's T).
        dtype: the returned float type (float64; float32 for set artifacts); the finiteness
            check is made after the conversion, so a value float32 cannot hold is refused.

    Returns:
        (N, T, 2) ``dtype`` array, C-contiguous (a copy only when needed).

    Raises:
        TrajectoryArrayError: wrong number of dimensions, last axis not 2, T = 0, wrong T,
            empty when not allowed, or a NaN / infinite coordinate.
    """
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise TrajectoryArrayError(f"{name}: not an array of trajectories ({exc})") from exc
    if arr.dtype.kind not in "fiu":
        raise TrajectoryArrayError(f"{name}: expected a numeric array, got dtype {arr.dtype}")
    if arr.ndim != 3 or arr.shape[2] != 2:
        raise TrajectoryArrayError(f"{name}: expected shape (N, T, 2), got {arr.shape}")
    if arr.shape[1] == 0:
        raise TrajectoryArrayError(f"{name}: trajectories need at least one step, got T = 0")
    if num_steps is not None and arr.shape[1] != num_steps:
        raise TrajectoryArrayError(
            f"{name}: expected {num_steps} steps per trajectory, got {arr.shape[1]}"
        )
    if arr.shape[0] == 0 and not allow_empty:
        raise TrajectoryArrayError(f"{name}: the set is empty (shape {arr.shape})")
    out = np.ascontiguousarray(arr, dtype=dtype)
    if out.size and not np.isfinite(out).all():
        bad = int(np.flatnonzero(~np.isfinite(out).reshape(len(out), -1).all(axis=1))[0])
        raise TrajectoryArrayError(f"{name}: NaN or infinite coordinate in trajectory {bad}")
    return out


def check_positive(name: str, value: float) -> float:
    """Validate a strictly positive finite parameter (tau, eps, resolution).

    Args:
        name: the argument name, used in error messages.
        value: the value.

    Returns:
        The value as a float.

    Raises:
        TrajectoryArrayError: not a number, NaN, infinite, or <= 0.
    """
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise TrajectoryArrayError(f"{name}: expected a number, got {value!r}") from exc
    if not math.isfinite(v) or v <= 0.0:
        raise TrajectoryArrayError(f"{name}: must be a finite number > 0, got {value!r}")
    return v


def check_count(name: str, value: object, *, minimum: int = 1) -> int:
    """Validate an integer count such as a set size ``k``.

    Args:
        name: the argument name, used in error messages.
        value: the value.
        minimum: the smallest allowed value.

    Returns:
        The value as an int.

    Raises:
        TrajectoryArrayError: not an integer or below ``minimum``.
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TrajectoryArrayError(f"{name}: expected an integer, got {value!r}")
    v = int(value)
    if v < minimum:
        raise TrajectoryArrayError(f"{name}: must be >= {minimum}, got {v}")
    return v
