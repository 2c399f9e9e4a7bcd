"""Focal-future features that compare synthetic scenes with real windows.

One row per scenario, from the focal track's 110 steps (SPEC section 9, issue 17): speed at
t=49, path length and heading change over the 6 s future, lateral offset at t=109 in the actor
frame (x along the t=49 heading, y to the left), and the straight-line displacement
``||p_109 - p_49||`` that selects the *moving* windows (``>= 5 m``). ``bench/synth_realism.py``
prints the distributions of real and synthetic rows side by side with a KS statistic per
feature.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.constants import CURRENT_STEP, NUM_TOTAL_STEPS
from trajset_ros.core.errors import ArgumentError
from trajset_ros.core.geometry import to_actor_frame, wrap_angle

FEATURES: Final[tuple[str, ...]] = (
    "speed_t49_mps",
    "path_6s_m",
    "heading_change_6s_rad",
    "lateral_t109_m",
)
"""The compared features (columns 0-3 of :func:`focal_features`)."""


DISPLACEMENT_COLUMN: Final[int] = len(FEATURES)
"""Column of ``||p_109 - p_49||`` in :func:`focal_features`."""


MOVING_MIN_DISPLACEMENT_M: Final[float] = 5.0
"""A window is *moving* when the focal track covers at least this over the future."""


def focal_features(
    positions: NDArrayFloat64, headings: NDArrayFloat64, velocities: NDArrayFloat64
) -> NDArrayFloat64:
    """The features of one focal track.

    Args:
        positions: (110, 2) positions, metres.
        headings: (110,) headings, radians.
        velocities: (110, 2) velocities, m/s.

    Returns:
        (5,) :data:`FEATURES` then the displacement ``||p_109 - p_49||``.

    Raises:
        ValueError: arrays that do not hold 110 steps.
    """
    if len(positions) != NUM_TOTAL_STEPS or len(headings) != NUM_TOTAL_STEPS:
        raise ArgumentError("positions", f"expected {NUM_TOTAL_STEPS} steps, got {len(positions)}")
    p = np.asarray(positions, dtype=np.float64)[:, :2]
    now, end = p[CURRENT_STEP], p[NUM_TOTAL_STEPS - 1]
    h49 = float(headings[CURRENT_STEP])
    future = p[CURRENT_STEP:]
    path = float(np.hypot(*np.diff(future, axis=0).T).sum())
    lateral = float(to_actor_frame(end[None, :], now, h49)[0, 1])
    return np.array(
        [
            float(np.hypot(*np.asarray(velocities, dtype=np.float64)[CURRENT_STEP, :2])),
            path,
            float(wrap_angle(float(headings[NUM_TOTAL_STEPS - 1]) - h49)),
            lateral,
            float(np.hypot(*(end - now))),
        ]
    )


def moving(rows: NDArrayFloat64) -> NDArrayFloat64:
    """The rows of (N, 5) feature rows whose displacement is at least 5 m."""
    return rows[rows[:, DISPLACEMENT_COLUMN] >= MOVING_MIN_DISPLACEMENT_M]
