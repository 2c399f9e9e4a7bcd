"""Kinematics of synthetic tracks along lane paths.

A track follows a :class:`LanePath` (the concatenated centerlines of a lane sequence). Its
progress along the path comes from a jerk-limited longitudinal controller
(:func:`simulate_longitudinal`): it tracks a cruise speed, slows before curves so that lateral
acceleration stays under a limit, and obeys stop points (stop and wait, or roll through slowly).
A lane change blends two parallel paths with a quintic lateral profile. Headings follow the
direction of motion; position, heading and velocity get small, smooth noise, as the output of
AV2's tracker.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
from numba import njit

from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.constants import NUM_TOTAL_STEPS, SAMPLE_RATE_HZ

DT: Final[float] = 1.0 / SAMPLE_RATE_HZ
MAX_SPEED_MPS: Final[float] = 25.0
MAX_ACCEL_MPS2: Final[float] = 3.0
MAX_BRAKE_MPS2: Final[float] = 4.0
DRIFT_WIDTH_STEPS: Final[float] = 30.0
WANDER_WIDTH_STEPS: Final[float] = 40.0
MAX_JERK_MPS3: Final[float] = 5.0


@dataclass(frozen=True)
class LanePath:
    """A drivable path: lane centerlines joined in driving order.

    Attributes:
        lane_ids: the lanes, in order.
        points: (N, 2) path points.
        s: (N,) arclength at each point.
        headings: (N,) unwrapped tangent heading at each point.
        curvature: (N,) absolute curvature estimate at each point (1/m).
        lane_start_s: (len(lane_ids),) arclength where each lane begins.
        in_intersection: (len(lane_ids),) whether each lane is a junction connector.
    """

    lane_ids: tuple[int, ...]
    points: NDArrayFloat64
    s: NDArrayFloat64
    headings: NDArrayFloat64
    curvature: NDArrayFloat64
    lane_start_s: NDArrayFloat64
    in_intersection: tuple[bool, ...]

    @property
    def length(self) -> float:
        """Total arclength."""
        return float(self.s[-1])

    def junction_span(self) -> tuple[float, float] | None:
        """(start, end) arclength of the first run of connector lanes, if any."""
        flags = self.in_intersection
        if not any(flags):
            return None
        k0 = flags.index(True)
        k1 = k0
        while k1 + 1 < len(flags) and flags[k1 + 1]:
            k1 += 1
        end = self.lane_start_s[k1 + 1] if k1 + 1 < len(flags) else self.length
        return float(self.lane_start_s[k0]), float(end)

    def sample(self, s: NDArrayFloat64) -> tuple[NDArrayFloat64, NDArrayFloat64]:
        """Positions (T, 2) and tangent headings (T,) at arclengths ``s`` (clamped to the path)."""
        x = np.interp(s, self.s, self.points[:, 0])
        y = np.interp(s, self.s, self.points[:, 1])
        h = np.interp(s, self.s, self.headings)
        return np.stack([x, y], axis=1), h


def make_path(
    centerlines: Sequence[NDArrayFloat64], lane_ids: Sequence[int], in_intersection: Sequence[bool]
) -> LanePath:
    """Join lane centerlines into a :class:`LanePath`.

    Args:
        centerlines: (N_i, 2) centerlines in driving order; consecutive lanes touch.
        lane_ids: their ids.
        in_intersection: whether each is a junction connector.

    Returns:
        The path (duplicate joint points dropped).
    """
    parts = [centerlines[0]] + [c[1:] for c in centerlines[1:]]
    raw = np.concatenate(parts)
    seg = np.linalg.norm(np.diff(raw, axis=0), axis=1)
    raw = raw[np.concatenate([[True], seg > 0.3])]
    pts = catmull_rom(raw, PATH_SUBDIVISIONS)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    d = np.diff(pts, axis=0)
    h_seg = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    headings = np.concatenate([[h_seg[0]], 0.5 * (h_seg[1:] + h_seg[:-1]), [h_seg[-1]]])
    dh = np.abs(np.diff(h_seg))
    ds = 0.5 * (seg[1:] + seg[:-1])
    kappa_mid = dh / np.maximum(ds, 1e-6)
    curvature = np.concatenate([[0.0], kappa_mid, [0.0]])
    # smooth the curvature estimate over about 3 m so the speed limit sees whole curves
    kern = np.ones(2 * PATH_SUBDIVISIONS + 1) / (2 * PATH_SUBDIVISIONS + 1)
    curvature = np.maximum(curvature, np.convolve(curvature, kern, mode="same"))
    lens = [float(np.linalg.norm(np.diff(c, axis=0), axis=1).sum()) for c in centerlines]
    starts = np.concatenate([[0.0], np.cumsum(lens)[:-1]])
    return LanePath(
        lane_ids=tuple(lane_ids),
        points=pts,
        s=s,
        headings=headings,
        curvature=curvature,
        lane_start_s=starts,
        in_intersection=tuple(bool(v) for v in in_intersection),
    )


PATH_SUBDIVISIONS: Final[int] = 6


def catmull_rom(points: NDArrayFloat64, subdivisions: int) -> NDArrayFloat64:
    """Uniform Catmull-Rom spline through ``points`` (it passes through every vertex).

    Lane centerlines are polylines with vertices 2-4 m apart; a track moving along the raw
    polyline would turn abruptly at each vertex. The spline keeps the vertices and rounds the
    corners between them.

    Args:
        points: (N, 2) vertices, N >= 2.
        subdivisions: samples per polyline segment.

    Returns:
        ((N - 1) * subdivisions + 1, 2) spline samples.
    """
    n = len(points)
    if n < 3:
        t = np.linspace(0.0, 1.0, subdivisions + 1)[:, None]
        line: NDArrayFloat64 = points[0] + t * (points[-1] - points[0])
        return line
    pad = np.vstack([2 * points[0] - points[1], points, 2 * points[-1] - points[-2]])
    p0, p1, p2, p3 = pad[:-3], pad[1:-2], pad[2:-1], pad[3:]
    t = (np.arange(subdivisions, dtype=np.float64) / subdivisions)[None, :, None]
    a = 2.0 * p1
    b = p2 - p0
    c = 2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3
    d = -p0 + 3.0 * p1 - 3.0 * p2 + p3
    out = 0.5 * (a[:, None] + b[:, None] * t + c[:, None] * t**2 + d[:, None] * t**3)
    return np.vstack([out.reshape(-1, 2), points[-1:]])


@dataclass(frozen=True)
class StopPoint:
    """A point on the path where the track slows down.

    Attributes:
        s: arclength of the stop line.
        pass_speed: speed at which to cross it (0: stop).
        wait_s: how long to wait once stopped before going again (inf: stay).
        decel: planned deceleration towards the stop (m/s^2).
    """

    s: float
    pass_speed: float = 0.0
    wait_s: float = math.inf
    decel: float = 2.0


@dataclass(frozen=True)
class LongitudinalProfile:
    """Progress of a track along its path.

    Attributes:
        s: (T,) arclength per step.
        v: (T,) speed per step.
        a: (T,) acceleration per step.
        stopped_steps: number of steps at (near) standstill.
    """

    s: NDArrayFloat64
    v: NDArrayFloat64
    a: NDArrayFloat64
    stopped_steps: int


def curve_speed_limit(path: LanePath, lateral_accel: float, decel: float) -> NDArrayFloat64:
    """Speed allowed at each path point so that curves ahead can be taken comfortably.

    ``v_curve = sqrt(a_lat / kappa)`` at each point, then propagated backward with a constant
    deceleration so the track starts braking in time:
    ``v_lim(s) = sqrt(min_{p >= s}(v_curve(p)^2 + 2 b s_p) - 2 b s)``.

    Args:
        path: the path.
        lateral_accel: lateral-acceleration limit (m/s^2).
        decel: braking used to meet the limit (m/s^2).

    Returns:
        (N,) speed limit per path point.
    """
    k = np.maximum(path.curvature, 1e-6)
    v_curve2 = np.minimum(lateral_accel / k, MAX_SPEED_MPS**2)
    q = v_curve2 + 2.0 * decel * path.s
    q_min = np.minimum.accumulate(q[::-1])[::-1]
    return np.sqrt(np.maximum(q_min - 2.0 * decel * path.s, 0.0))


def simulate_longitudinal(
    path: LanePath,
    s0: float,
    v0: float,
    v_cruise: float,
    stops: Sequence[StopPoint] = (),
    lateral_accel: float = 2.5,
    accel: float = 2.0,
    gain: float = 0.8,
    num_steps: int = NUM_TOTAL_STEPS,
) -> LongitudinalProfile:
    """Jerk-limited speed-tracking controller along a path.

    At each 10 Hz step the desired speed is the cruise speed capped by the curve limit and by
    each active stop point (``sqrt(pass^2 + 2 b d)`` at distance ``d`` before it); the
    commanded acceleration ``gain * (v_des - v)`` is clipped to [-MAX_BRAKE, accel] and the
    actual acceleration moves toward it by at most ``MAX_JERK * dt`` per step. The path end is
    a stop point, so a track never runs off its path.

    Args:
        path: the path.
        s0: arclength at step 0.
        v0: speed at step 0.
        v_cruise: cruise speed (capped at 25 m/s).
        stops: stop points along the path.
        lateral_accel: lateral-acceleration limit for curves.
        accel: acceleration limit (<= MAX_ACCEL_MPS2).
        gain: speed-error gain (1/s).
        num_steps: number of steps.

    Returns:
        The profile.
    """
    v_cruise = min(v_cruise, MAX_SPEED_MPS - 1.0)
    accel = min(accel, MAX_ACCEL_MPS2)
    v_lim = curve_speed_limit(path, lateral_accel, 1.5)
    end_stop = StopPoint(s=path.length - 2.0, decel=2.5)
    all_stops = [*stops, end_stop]
    stop_arr = np.array(
        [(st.s, st.pass_speed, st.wait_s, st.decel) for st in all_stops], dtype=np.float64
    )
    # the limit on a uniform 1 m grid (min over each cell), read in O(1) per step
    n_cells = int(path.length) + 2
    grid_s = np.arange(n_cells + 1, dtype=np.float64)
    at = np.interp(grid_s, path.s, v_lim)
    lim = np.minimum(at[:-1], at[1:])
    out = np.empty((num_steps, 3), dtype=np.float64)
    n_stopped = _longitudinal_kernel(
        lim, stop_arr, float(s0), float(max(v0, 0.0)), v_cruise, accel, gain, out
    )
    return LongitudinalProfile(out[:, 0].copy(), out[:, 1].copy(), out[:, 2].copy(), n_stopped)


def longitudinal_reference(
    lim: NDArrayFloat64,
    stops: NDArrayFloat64,
    s0: float,
    v0: float,
    v_cruise: float,
    accel: float,
    gain: float,
    out: NDArrayFloat64,
) -> int:
    """The controller loop of :func:`simulate_longitudinal` (plain Python; numba compiles it).

    Args:
        lim: (C,) speed limit per 1 m cell of the path.
        stops: (S, 4) stop points: arclength, pass speed, wait time, planned deceleration.
        s0: arclength at step 0.
        v0: speed at step 0.
        v_cruise: cruise speed.
        accel: acceleration limit.
        gain: speed-error gain (1/s).
        out: (T, 3) filled with arclength, speed and acceleration per step.

    Returns:
        The number of steps at standstill (speed < 0.1 m/s).
    """
    n_stops = stops.shape[0]
    released = np.zeros(n_stops, dtype=np.bool_)
    braking = np.zeros(n_stops, dtype=np.bool_)
    stopped_at = np.full(n_stops, -1.0)
    s, v, a = s0, v0, 0.0
    n_stopped = 0
    jmax = MAX_JERK_MPS3 * DT
    last = lim.shape[0] - 1
    lag = 1.0 / gain
    for k in range(out.shape[0]):
        out[k, 0] = s
        out[k, 1] = v
        out[k, 2] = a
        if v < 0.1:
            n_stopped += 1
        t = k * DT
        # the limit here and ahead by the distance the speed loop lags (v / gain)
        i_now = min(max(int(s), 0), last)
        i_look = min(max(int(s + v * lag), 0), last)
        v_here = min(lim[i_now], lim[min(i_now + 1, last)], lim[i_look])
        v_des = min(v_cruise, v_here)
        a_ff = math.inf  # feed-forward braking that reaches a stop line's speed at the line
        for j in range(n_stops):
            if released[j]:
                continue
            st_s, st_pass, st_wait, st_decel = stops[j, 0], stops[j, 1], stops[j, 2], stops[j, 3]
            gap = st_s - s
            if st_pass > 0.0:
                if gap < 0.0:
                    released[j] = True
                    continue
                v_des = min(v_des, math.sqrt(st_pass * st_pass + 2.0 * st_decel * gap))
            else:
                if gap < 8.0 and v < 0.15:
                    if stopped_at[j] < 0.0:
                        stopped_at[j] = t
                    if t - stopped_at[j] >= st_wait:
                        released[j] = True
                        continue
                v_des = min(v_des, math.sqrt(2.0 * st_decel * max(gap, 0.0)))
            if v > st_pass:
                margin = 1.0 if st_pass == 0.0 else 0.0  # aim 1 m before a stop line
                a_req = -(v * v - st_pass * st_pass) / (2.0 * max(gap - margin, 0.3))
                if braking[j] or a_req < -0.8 * st_decel:
                    braking[j] = True
                    if st_pass == 0.0 and gap - margin < 0.5:
                        a_req = -MAX_BRAKE_MPS2  # at the line: come to a halt, no creeping
                    a_ff = min(a_ff, a_req)
        a_cmd = min(max(min(gain * (v_des - v), a_ff), -MAX_BRAKE_MPS2), accel)
        a = a + min(max(a_cmd - a, -jmax), jmax)  # jerk limit
        v_next = v + a * DT
        if v_next < 0.0:
            v_next = 0.0
            a = 0.0
        s += 0.5 * (v + v_next) * DT
        v = v_next
    return n_stopped


_longitudinal_kernel = njit(cache=True)(longitudinal_reference)


def quintic_blend(t: NDArrayFloat64, t0: float, duration: float) -> NDArrayFloat64:
    """Smooth 0 -> 1 step (minimum-jerk quintic) starting at ``t0`` over ``duration`` s."""
    u = np.clip((t - t0) / duration, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def smooth_noise(
    rng: np.random.Generator, n: int, sigma: float, width: float, dims: int = 1
) -> NDArrayFloat64:
    """Low-frequency Gaussian noise: std ``sigma``, correlation ``width`` steps, (n, dims)."""
    if sigma <= 0.0:
        return np.zeros((n, dims))
    pad = int(3 * width)
    white = rng.standard_normal((n + 2 * pad, dims))
    x = np.arange(-pad, pad + 1, dtype=np.float64)
    kern = np.exp(-0.5 * (x / width) ** 2)
    kern /= np.sqrt((kern**2).sum())
    out = np.stack([np.convolve(white[:, d], kern, mode="valid") for d in range(dims)], axis=1)
    return sigma * out[:n]


@dataclass(frozen=True)
class TrackStates:
    """Observed states of one track (the av2 ``ObjectState`` fields as arrays).

    Attributes:
        timesteps: (T,) step indices in 0..109.
        positions: (T, 2) positions in the city frame.
        headings: (T,) headings (rad, wrapped to [-pi, pi)).
        velocities: (T, 2) velocities (m/s).
    """

    timesteps: NDArrayFloat64
    positions: NDArrayFloat64
    headings: NDArrayFloat64
    velocities: NDArrayFloat64

    def window(self, t0: int, t1: int) -> TrackStates:
        """The states of steps t0..t1 (inclusive)."""
        m = (self.timesteps >= t0) & (self.timesteps <= t1)
        return TrackStates(
            self.timesteps[m], self.positions[m], self.headings[m], self.velocities[m]
        )


def states_from_motion(
    xy: NDArrayFloat64,
    tangent: NDArrayFloat64,
    rng: np.random.Generator,
    pos_sigma: float = 0.04,
    heading_sigma: float = 0.01,
    vel_sigma: float = 0.05,
    drift_sigma: float = 0.0,
    wander_sigma: float = 0.0,
) -> TrackStates:
    """Turn clean positions into tracker-like states.

    The heading follows the direction of motion (finite differences) while the speed is above
    1 m/s, blends into the path tangent below it (a standing car keeps its heading), and gets
    smooth noise; positions and velocities get smooth noise of a few centimetres.

    Args:
        xy: (T, 2) clean positions at 10 Hz.
        tangent: (T,) path tangent heading (used at standstill).
        rng: random generator.
        pos_sigma: position-noise std (m).
        heading_sigma: heading-noise std (rad).
        vel_sigma: velocity-noise std (m/s).
        drift_sigma: std (m) of a slow position drift (correlation 3 s), as an annotated box
            centre wanders about a standing car.
        wander_sigma: std (m) of a slow lateral offset from the path while moving (a driver
            does not hold the lane centre; correlation 4 s, faded in above 2 m/s).

    Returns:
        States for steps 0..T-1.
    """
    n = len(xy)
    if wander_sigma > 0.0:
        speed0 = np.linalg.norm(np.gradient(xy, DT, axis=0), axis=1)
        off = smooth_noise(rng, n, wander_sigma, WANDER_WIDTH_STEPS)[:, 0]
        off *= np.clip(0.5 * (speed0 - 2.0), 0.0, 1.0)
        nrm = np.stack([-np.sin(tangent), np.cos(tangent)], axis=1)
        xy = xy + off[:, None] * nrm
    vel = np.gradient(xy, DT, axis=0)
    speed = np.linalg.norm(vel, axis=1)
    h_motion = np.arctan2(vel[:, 1], vel[:, 0])
    tangent_w = np.asarray(tangent, dtype=np.float64)
    diff = (h_motion - tangent_w + np.pi) % (2 * np.pi) - np.pi
    w = np.clip(speed - 0.5, 0.0, 1.0)
    heading = tangent_w + w * diff
    heading = heading + smooth_noise(rng, n, heading_sigma, 6.0)[:, 0]
    heading = (heading + np.pi) % (2 * np.pi) - np.pi
    pos = xy + smooth_noise(rng, n, pos_sigma, 5.0, 2)
    if drift_sigma > 0.0:
        pos = pos + smooth_noise(rng, n, drift_sigma, DRIFT_WIDTH_STEPS, 2)
    vel_out = vel + smooth_noise(rng, n, vel_sigma, 4.0, 2)
    return TrackStates(np.arange(n, dtype=np.float64), pos, heading, vel_out)


def lane_change_motion(
    path_a: LanePath,
    path_b: LanePath,
    profile: LongitudinalProfile,
    t_start: float,
    duration: float,
) -> tuple[NDArrayFloat64, NDArrayFloat64]:
    """Positions and tangents of a lane change from ``path_a`` to the parallel ``path_b``.

    Both paths start side by side (same road, same cut), so equal arclength means abreast; the
    track moves across with a minimum-jerk blend ``alpha(t)``.

    Args:
        path_a: the lane the track starts on.
        path_b: the neighbour lane it ends on.
        profile: progress along the paths.
        t_start: start of the lane change (s from step 0).
        duration: duration of the lane change (s).

    Returns:
        (T, 2) positions and (T,) tangent headings.
    """
    t = np.arange(len(profile.s), dtype=np.float64) * DT
    alpha = quintic_blend(t, t_start, duration)
    xa, ha = path_a.sample(profile.s)
    xb, hb = path_b.sample(profile.s)
    xy = (1.0 - alpha)[:, None] * xa + alpha[:, None] * xb
    dh = (hb - ha + np.pi) % (2 * np.pi) - np.pi
    return xy, ha + alpha * dh
