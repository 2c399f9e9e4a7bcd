"""Turns: the heading change of a path, and the maneuver keys built from turns (issue 23).

A heading change above ``+turn_deg`` is a ``left`` turn, below ``-turn_deg`` a ``right`` one,
else ``straight`` (lane changes and gentle curves included; a U-turn, beyond 90 deg, is a left
or right turn by its sign). A *maneuver key* is a set of turns that always holds ``straight``
(a vehicle may keep its lane, change lanes or stop): ``s``, ``sl``, ``sr`` or ``slr``.

A future (actor frame, x forward at t=49) is labeled by its end heading (:func:`future_turns`):
the direction of its last second, or of its end point when the last second moves too little;
futures that end within ``MIN_TRAVEL_M`` of their start are ``straight``. A key's pool is the
futures whose turn it allows (:func:`allowed_by`). The key Algorithm 1's goal lanes allow is
``trajset_ros.classify.maneuvers.goal_lane_key``; the cluster scheme that splits by it is
``trajset_ros.sets.clusters`` (``maneuver``).
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat, NDArrayInt

TURN_STRAIGHT: Final[int] = 0
TURN_LEFT: Final[int] = 1
TURN_RIGHT: Final[int] = 2
KEY_STRAIGHT: Final[str] = "s"
KEY_LEFT: Final[str] = "sl"
KEY_RIGHT: Final[str] = "sr"
KEY_ANY: Final[str] = "slr"
MANEUVER_KEYS: Final[tuple[str, ...]] = (KEY_STRAIGHT, KEY_LEFT, KEY_RIGHT, KEY_ANY)
"""Maneuver keys in order: straight only, straight or left, straight or right, any."""
DEFAULT_TURN_DEG: Final[float] = 30.0
"""A heading change above this (either sign) is a turn; below, straight (lane changes too)."""
MIN_TRAVEL_M: Final[float] = 2.0
"""A future whose end point lies within this of its start is labeled straight (standing)."""
TAIL_STEPS: Final[int] = 10
"""The end heading of a future: its last second (10 steps at 10 Hz)."""
MIN_TAIL_M: Final[float] = 0.5
"""A last second shorter than this gives no direction: the end point's bearing is used."""


def key_of_turns(left: bool, right: bool) -> str:
    """The maneuver key allowing straight plus the given turns."""
    return KEY_ANY if left and right else KEY_LEFT if left else KEY_RIGHT if right else KEY_STRAIGHT


def turn_of_angle(delta_rad: NDArrayFloat, turn_deg: float = DEFAULT_TURN_DEG) -> NDArrayInt:
    """Turn labels of signed heading changes (N,) in radians (wrapped to (-pi, pi])."""
    d = np.asarray(delta_rad, dtype=np.float64)
    d = np.arctan2(np.sin(d), np.cos(d))  # wrapped to (-pi, pi]
    t = math.radians(turn_deg)
    out = np.full(d.shape, TURN_STRAIGHT, dtype=np.int64)
    out[d > t] = TURN_LEFT
    out[d < -t] = TURN_RIGHT
    return out


def future_turns(futures: NDArrayFloat, turn_deg: float = DEFAULT_TURN_DEG) -> NDArrayInt:
    """Turn labels of futures in the actor frame (x forward at t=49).

    Args:
        futures: (N, T, 2) futures in the actor frame.
        turn_deg: the turn threshold in degrees.

    Returns:
        (N,) :data:`TURN_STRAIGHT`, :data:`TURN_LEFT` or :data:`TURN_RIGHT`.
    """
    f = np.asarray(futures, dtype=np.float64)
    end = f[:, -1, :]
    tail = end - f[:, -1 - TAIL_STEPS, :]
    short = np.hypot(tail[:, 0], tail[:, 1]) < MIN_TAIL_M
    direction = np.where(short[:, None], end, tail)
    turns = turn_of_angle(np.arctan2(direction[:, 1], direction[:, 0]), turn_deg)
    turns[np.hypot(end[:, 0], end[:, 1]) < MIN_TRAVEL_M] = TURN_STRAIGHT
    turns[~np.isfinite(end).all(axis=1)] = TURN_STRAIGHT
    return turns


def future_key(future: NDArrayFloat, turn_deg: float = DEFAULT_TURN_DEG) -> str:
    """The smallest maneuver key holding one future (T, 2) in the actor frame (the oracle)."""
    turn = int(future_turns(np.asarray(future)[None], turn_deg)[0])
    return key_of_turns(turn == TURN_LEFT, turn == TURN_RIGHT)


def allowed_by(key: str, turns: NDArrayInt) -> NDArrayBool:
    """(N,) which futures of the given turn labels a maneuver key's pool holds."""
    t = np.asarray(turns, dtype=np.int64)
    ok: NDArrayBool = t == TURN_STRAIGHT
    if "l" in key:
        ok |= t == TURN_LEFT
    if "r" in key:
        ok |= t == TURN_RIGHT
    return ok
