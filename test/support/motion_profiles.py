"""Map-free, seeded generator of vehicle-like 6 s futures in the actor frame.

Benchmarks and tests of the set kernels need trajectories shaped like AV2 focal futures (the
real T_full is not on these machines): many near-stationary vehicles, a wide spread of speeds,
turns of various radii, lane changes, stops and accelerations. This generator draws them from a
mixture of simple kinematic manoeuvres, vectorized over chunks of 16,384 futures (200k futures
in a few seconds, with bounded memory).

Each future is (60, 2) in the actor frame (SPEC section 2): the vehicle is at the origin heading
along +x at t=49 and the 60 points are its positions at t=50..109 (0.1 s .. 6.0 s). The speed
profile is integrated with the midpoint rule from a per-trajectory initial speed and an
acceleration schedule; the heading follows the curvature schedule; lateral offsets model lane
changes; a small white noise models tracking jitter (AV2 tracks are not perfectly smooth).

Manoeuvres (default weights):
- ``stationary`` (0.14): parked or waiting, speed 0, jitter only;
- ``cruise`` (0.28): 2..25 m/s, small random acceleration, gentle road curvature;
- ``accelerate`` (0.10) / ``decelerate`` (0.10): |a| 0.5..3 m/s^2 over part of the horizon;
- ``stop`` (0.08): brakes to a standstill at a random time within 1.5..6 s;
- ``turn`` (0.20): left or right, radius 6..80 m (never tighter than v^2 / 4 m/s^2), heading
  change 20..110 deg, starting within 0..2.5 s, at 1..14 m/s;
- ``lane_change`` (0.10): 2.8..3.8 m lateral shift over 2.5..5 s at 5..25 m/s.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat32, NDArrayFloat64
from trajset_ros.core.constants import NUM_FUTURE_STEPS, SAMPLE_RATE_HZ
from trajset_ros.core.validation import TrajectoryArrayError, check_count

GENERATOR_NAME: Final[str] = "motion_profiles.generate_futures (kinematic mixture v1)"
MANEUVERS: Final[tuple[str, ...]] = (
    "stationary",
    "cruise",
    "accelerate",
    "decelerate",
    "stop",
    "turn",
    "lane_change",
)
DEFAULT_WEIGHTS: Final[tuple[float, ...]] = (0.14, 0.28, 0.10, 0.10, 0.08, 0.20, 0.10)
MAX_SPEED_MPS: Final[float] = 25.0
MAX_LATERAL_ACCEL_MPS2: Final[float] = 4.0
JITTER_STD_M: Final[float] = 0.02
CHUNK: Final[int] = 16_384


def generate_futures(
    n: int,
    seed: int = 0,
    *,
    weights: tuple[float, ...] = DEFAULT_WEIGHTS,
    num_steps: int = NUM_FUTURE_STEPS,
    jitter_std_m: float = JITTER_STD_M,
) -> NDArrayFloat32:
    """Draw ``n`` vehicle-like futures in the actor frame.

    Args:
        n: number of futures (>= 0).
        seed: seed of ``numpy.random.default_rng``; the same seed gives the same array.
        weights: probabilities of the manoeuvres in :data:`MANEUVERS` (normalized here).
        num_steps: steps per future (default 60 at 10 Hz).
        jitter_std_m: standard deviation of the white position noise.

    Returns:
        (n, num_steps, 2) float32 futures, x forward and y left of the t=49 pose. Chunk i of
        :data:`CHUNK` futures draws from the i-th child of ``SeedSequence(seed)``.

    Raises:
        TrajectoryArrayError: negative ``n``, bad ``weights`` or ``num_steps``.
    """
    n = check_count("n", n, minimum=0)
    num_steps = check_count("num_steps", num_steps)
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (len(MANEUVERS),) or not np.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
        raise TrajectoryArrayError(f"weights: expected {len(MANEUVERS)} non-negative numbers")
    out = np.empty((n, num_steps, 2), dtype=np.float32)
    num_chunks = -(-n // CHUNK)
    children = np.random.SeedSequence(seed).spawn(num_chunks)
    for i, child in enumerate(children):
        lo, hi = i * CHUNK, min(n, (i + 1) * CHUNK)
        out[lo:hi] = _generate_chunk(
            hi - lo, np.random.default_rng(child), w / w.sum(), num_steps, jitter_std_m
        )
    return out


def _generate_chunk(
    n: int, rng: np.random.Generator, p: NDArrayFloat64, num_steps: int, jitter_std_m: float
) -> NDArrayFloat32:
    """One chunk of :func:`generate_futures`."""
    dt = 1.0 / SAMPLE_RATE_HZ
    t = (np.arange(num_steps, dtype=np.float64) + 1.0) * dt  # (T,) 0.1 .. 6.0 s
    kind = rng.choice(len(MANEUVERS), size=n, p=p)

    # Initial speed: mostly urban speeds, some highway.
    v0 = np.where(rng.random(n) < 0.45, rng.uniform(0.5, 8.0, n), rng.uniform(8.0, 25.0, n))
    accel = np.zeros((n, num_steps))
    curv = np.zeros((n, num_steps))
    heading_cap = np.full(n, np.inf)
    lateral = np.zeros((n, num_steps))

    m = kind == 0  # stationary
    v0[m] = 0.0
    m = kind == 1  # cruise
    accel[m] = rng.normal(0.0, 0.3, (m.sum(), 1))
    curv[m] = rng.normal(0.0, 1.0 / 800.0, (m.sum(), 1))
    for code, sign in ((2, 1.0), (3, -1.0)):  # accelerate / decelerate for part of the horizon
        m = kind == code
        cnt = int(m.sum())
        start = rng.uniform(0.0, 3.0, (cnt, 1))
        dur = rng.uniform(1.5, 6.0, (cnt, 1))
        a = sign * rng.uniform(0.5, 3.0, (cnt, 1))
        accel[m] = np.where((t >= start) & (t < start + dur), a, 0.0)
        curv[m] = rng.normal(0.0, 1.0 / 1500.0, (cnt, 1))
    m = kind == 4  # stop
    cnt = int(m.sum())
    v0[m] = rng.uniform(1.0, 15.0, cnt)
    t_stop = rng.uniform(1.5, 6.0, (cnt, 1))
    t_start = rng.uniform(0.0, 1.0, (cnt, 1)) * (t_stop - 1.0)
    decel = v0[m][:, None] / (t_stop - t_start)
    accel[m] = np.where((t >= t_start) & (t < t_stop), -decel, 0.0)
    m = kind == 5  # turn
    cnt = int(m.sum())
    v0[m] = rng.uniform(1.0, 14.0, cnt)
    accel[m] = rng.normal(0.0, 0.4, (cnt, 1))
    radius = np.maximum(rng.uniform(6.0, 80.0, cnt), v0[m] ** 2 / MAX_LATERAL_ACCEL_MPS2)
    side = np.where(rng.random(cnt) < 0.5, 1.0, -1.0)
    start = rng.uniform(0.0, 2.5, (cnt, 1))
    curv[m] = np.where(t >= start, (side / radius)[:, None], 0.0)
    heading_cap[m] = np.deg2rad(rng.uniform(20.0, 110.0, cnt))
    m = kind == 6  # lane change: smooth (cosine) lateral step
    cnt = int(m.sum())
    v0[m] = rng.uniform(5.0, 25.0, cnt)
    accel[m] = rng.normal(0.0, 0.3, (cnt, 1))
    width = np.where(rng.random(cnt) < 0.5, 1.0, -1.0) * rng.uniform(2.8, 3.8, cnt)
    start = rng.uniform(0.0, 2.0, (cnt, 1))
    dur = rng.uniform(2.5, 5.0, (cnt, 1))
    phase = np.clip((t - start) / dur, 0.0, 1.0)
    lateral[m] = width[:, None] * 0.5 * (1.0 - np.cos(np.pi * phase))

    speed = _integrate_speed(v0, accel, dt)  # (n, T + 1): speeds at 0 .. T steps
    v_mid = 0.5 * (speed[:, 1:] + speed[:, :-1])
    dist = v_mid * dt
    heading = np.cumsum(curv * dist, axis=1)
    heading = np.clip(heading, -heading_cap[:, None], heading_cap[:, None])
    heading += rng.normal(0.0, 0.01, (n, 1))  # heading estimate error at t=49
    h_mid = heading - 0.5 * curv * dist
    xy = np.empty((n, num_steps, 2))
    xy[..., 0] = np.cumsum(dist * np.cos(h_mid), axis=1)
    xy[..., 1] = np.cumsum(dist * np.sin(h_mid), axis=1)
    if lateral.any():
        normal = np.stack([-np.sin(heading), np.cos(heading)], axis=-1)
        xy += lateral[..., None] * normal
    xy += rng.normal(0.0, jitter_std_m, xy.shape)
    return xy.astype(np.float32)


def _integrate_speed(v0: NDArrayFloat64, accel: NDArrayFloat64, dt: float) -> NDArrayFloat64:
    """Speeds at the T + 1 step boundaries, clipped to [0, MAX_SPEED_MPS] (no reversing)."""
    n, steps = accel.shape
    speed = np.empty((n, steps + 1))
    speed[:, 0] = v0
    # Clipping is path dependent (a stopped car stays stopped), so integrate step by step;
    # the loop runs over the 60 steps, each step vectorized over all trajectories.
    for i in range(steps):
        speed[:, i + 1] = np.clip(speed[:, i] + accel[:, i] * dt, 0.0, MAX_SPEED_MPS)
    return speed
