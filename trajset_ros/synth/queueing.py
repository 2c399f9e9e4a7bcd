"""Standing, queued and starting focal vehicles: the longitudinal set-up of a vehicle at rest.

Half of the focal vehicles of a real log stand still at t=49 (parked, queued at a red light or
behind another car). :func:`standing_start` places such a vehicle on its lane path: at a
junction in a queue behind the stop line (stop line 0.5-5 m before the junction, one car
length of 6.5-8.5 m per vehicle ahead of it), elsewhere anywhere in its lane. It stands from
t=0 or arrives and stops during the observed steps, then stays or is released (the queue
moves) during the observed or the future steps. The controller
(:func:`trajset_ros.synth.motion.simulate_longitudinal`) does the rest; labels are derived from
the realized motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from trajset_ros.synth.motion import LanePath, StopPoint

RELEASE_WEIGHTS: Final[dict[str, float]] = {"stays": 0.84, "future": 0.1, "observed": 0.06}
"""When a standing vehicle goes again: never, during t = 5-8 s (the future), during t = 2-4.8 s."""


ARRIVES_SHARE: Final[float] = 0.35
"""Share of standing vehicles that drive up and stop during the observed steps."""


QUEUE_POSITION_WEIGHTS: Final[tuple[float, ...]] = (0.45, 0.3, 0.15, 0.1)
"""Probability of 0, 1, 2, 3 vehicles ahead in a junction queue."""


@dataclass(frozen=True)
class StandingStart:
    """Where and how a standing vehicle starts.

    Attributes:
        s0: arclength at step 0.
        v0: speed at step 0.
        v_cruise: speed it drives at once released.
        stop: the stop it waits at (its ``wait_s`` counts from the moment it stops).
    """

    s0: float
    v0: float
    v_cruise: float
    stop: StopPoint


def _release_wait(rng: np.random.Generator, stop_time_s: float) -> float:
    when = list(RELEASE_WEIGHTS)[
        int(rng.choice(len(RELEASE_WEIGHTS), p=np.fromiter(RELEASE_WEIGHTS.values(), float)))
    ]
    if when == "stays":
        return math.inf
    t_go = float(rng.uniform(5.0, 8.0)) if when == "future" else float(rng.uniform(2.0, 4.8))
    return max(0.5, t_go - stop_time_s)


def standing_start(
    path: LanePath, rng: np.random.Generator, stop_line_s: float | None
) -> StandingStart:
    """Set up a vehicle that is at rest at (or shortly before) t=49.

    Args:
        path: its lane path.
        rng: random generator.
        stop_line_s: arclength of the junction stop line on the path, or None (standing in
            its lane: traffic ahead or parked).

    Returns:
        The start and the stop it waits at.
    """
    if stop_line_s is None:
        s_stop = float(rng.uniform(40.0, max(41.0, path.length - 140.0)))
    else:
        ahead = int(rng.choice(len(QUEUE_POSITION_WEIGHTS), p=QUEUE_POSITION_WEIGHTS))
        s_stop = stop_line_s - sum(float(rng.uniform(6.5, 8.5)) for _ in range(ahead))
    s_stop = max(s_stop, 12.0)
    v_cruise = float(rng.uniform(6.0, 12.0))
    decel = float(rng.uniform(1.5, 3.0))
    if rng.random() < ARRIVES_SHARE:  # drives up and stops during the observed steps
        v0 = float(rng.uniform(3.0, 10.0))
        t_stop = float(rng.uniform(0.5, 3.0))
        s0 = max(1.0, s_stop - 1.0 - v0 * t_stop - v0 * v0 / (2.0 * decel))
        stop_time = t_stop + v0 / decel
    else:
        v0, s0, stop_time = 0.0, s_stop, 0.0  # at the line: the controller holds it
    stop = StopPoint(s=s_stop, wait_s=_release_wait(rng, stop_time), decel=decel)
    return StandingStart(s0=s0, v0=v0, v_cruise=v_cruise, stop=stop)
