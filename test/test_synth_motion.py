"""Kinematics of synthetic tracks: the controller, the curve limit, lane-change blending."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from trajset_ros.synth.motion import (
    DT,
    MAX_BRAKE_MPS2,
    MAX_JERK_MPS3,
    StopPoint,
    catmull_rom,
    curve_speed_limit,
    make_path,
    quintic_blend,
    simulate_longitudinal,
    states_from_motion,
)


def _arc_path(radius: float, straight: float = 100.0) -> object:
    """Straight, then a quarter circle of ``radius``, then straight (vertices 3 m apart)."""
    a = np.stack([np.arange(0.0, straight, 3.0), np.zeros(int(np.ceil(straight / 3.0)))], axis=1)
    th = np.linspace(0.0, np.pi / 2, max(4, int(radius * np.pi / 2 / 3.0)))
    arc = np.stack([straight + radius * np.sin(th), radius * (1 - np.cos(th))], axis=1)
    b = np.stack([np.full(34, straight + radius), radius + np.arange(1, 35) * 3.0], axis=1)
    return make_path([np.vstack([a, arc, b])], [1], [False])


@settings(max_examples=25, deadline=None)
@given(
    radius=st.floats(6.0, 200.0),
    v0=st.floats(0.0, 24.0),
    cruise=st.floats(0.5, 24.0),
    accel=st.floats(0.5, 3.0),
    gain=st.floats(0.5, 1.2),
)
def test_controller_respects_bounds(
    radius: float, v0: float, cruise: float, accel: float, gain: float
) -> None:
    path = _arc_path(radius)
    prof = simulate_longitudinal(path, 5.0, v0, cruise, accel=accel, gain=gain)
    assert prof.v.min() >= 0.0 and prof.v.max() <= max(v0, min(cruise, 24.0)) + 0.3
    assert np.all(np.diff(prof.s) >= 0.0)
    assert prof.a.max() <= accel + 1e-9 and prof.a.min() >= -MAX_BRAKE_MPS2 - 1e-9
    jerk = np.abs(np.diff(prof.a)) / DT
    # the jerk limit holds except where a standstill clamps the acceleration to zero
    moving = (prof.v[1:] > 0.0) & (prof.v[:-1] > 0.0)
    assert (jerk[moving] <= MAX_JERK_MPS3 + 1e-6).all()
    assert prof.s[-1] <= path.length  # never runs off its path


def test_curve_limit_keeps_lateral_acceleration_low() -> None:
    for radius in (8.0, 15.0, 40.0):
        path = _arc_path(radius)
        prof = simulate_longitudinal(path, 5.0, 15.0, 15.0, lateral_accel=2.5)
        xy, _ = path.sample(prof.s)
        v = np.gradient(xy, DT, axis=0)
        speed = np.linalg.norm(v, axis=1)
        h = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
        lat = speed * np.abs(np.gradient(h, DT))
        assert lat.max() <= 4.0, (radius, lat.max())
        v_lim = curve_speed_limit(path, 2.5, 1.5)
        in_arc = (path.points[:, 0] > 101.0) & (path.points[:, 1] < radius - 1.0)
        assert v_lim[in_arc].max() <= np.sqrt(2.5 * radius) * 1.15


def test_stop_point_stops_and_waits_then_goes() -> None:
    path = _arc_path(500.0)
    stop = StopPoint(s=50.0, wait_s=2.0, decel=2.5)
    prof = simulate_longitudinal(path, 5.0, 10.0, 10.0, [stop])
    k = int(np.flatnonzero(prof.v < 0.1)[0])
    assert 46.0 <= prof.s[k] <= 50.5  # stops at the line
    assert prof.stopped_steps >= int(2.0 / DT)
    assert prof.v[-1] > 2.0  # released and going again
    stay = simulate_longitudinal(path, 5.0, 10.0, 10.0, [StopPoint(s=50.0)])
    assert stay.v[-20:].max() < 0.1 and stay.s[-1] <= 50.5
    roll = simulate_longitudinal(path, 5.0, 10.0, 10.0, [StopPoint(s=80.0, pass_speed=3.0)])
    k80 = int(np.searchsorted(roll.s, 80.0))
    assert 2.0 <= roll.v[k80] <= 4.5 and roll.v.min() > 1.5


def test_catmull_rom_passes_through_vertices() -> None:
    pts = np.array([[0.0, 0.0], [3.0, 0.0], [6.0, 1.0], [8.0, 4.0], [9.0, 7.0]])
    out = catmull_rom(pts, 6)
    np.testing.assert_allclose(out[::6], pts, atol=1e-12)
    assert len(out) == 4 * 6 + 1


def test_quintic_blend_and_heading_follow_motion() -> None:
    t = np.arange(110) * DT
    a = quintic_blend(t, 2.0, 4.0)
    assert a[0] == 0.0 and a[-1] == 1.0 and np.all(np.diff(a) >= 0)
    xy = np.stack([5.0 * t, 3.5 * a], axis=1)  # a lane change at 5 m/s
    st_ = states_from_motion(xy, np.zeros(110), np.random.default_rng(0), 0.0, 0.0, 0.0)
    motion = np.arctan2(np.gradient(xy[:, 1]), np.gradient(xy[:, 0]))
    np.testing.assert_allclose(st_.headings, motion, atol=1e-9)
    standing = states_from_motion(
        np.zeros((110, 2)), np.full(110, 0.7), np.random.default_rng(0), 0.0, 0.0, 0.0
    )
    np.testing.assert_allclose(standing.headings, 0.7)


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_stops=st.integers(0, 3),
    v0=st.floats(0.0, 24.0),
    cruise=st.floats(0.0, 24.0),
    gain=st.floats(0.5, 1.2),
)
def test_numba_controller_equals_the_python_reference(
    seed: int, n_stops: int, v0: float, cruise: float, gain: float
) -> None:
    from trajset_ros.synth.motion import _longitudinal_kernel, longitudinal_reference

    rng = np.random.default_rng(seed)
    lim = np.minimum(25.0, rng.uniform(2.0, 30.0, size=400))
    stops = np.array(
        [
            (rng.uniform(0, 300), rng.choice([0.0, 3.0]), rng.choice([np.inf, 2.0]), 2.0)
            for _ in range(n_stops)
        ]
        + [(398.0, 0.0, np.inf, 2.5)]
    )
    out_nb, out_py = np.empty((110, 3)), np.empty((110, 3))
    n_nb = _longitudinal_kernel(lim, stops, 3.0, v0, cruise, 2.0, gain, out_nb)
    n_py = longitudinal_reference(lim, stops, 3.0, v0, cruise, 2.0, gain, out_py)
    assert n_nb == n_py
    np.testing.assert_allclose(out_nb, out_py, rtol=0, atol=1e-9)
