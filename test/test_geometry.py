from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from trajset_ros.core.geometry import (
    quaternion_from_yaw,
    rotation_matrix,
    to_actor_frame,
    to_map_frame,
    wrap_angle,
    yaw_from_quaternion,
)

finite = st.floats(-1e4, 1e4, allow_nan=False)


def test_heading_direction_maps_to_positive_x() -> None:
    origin = np.array([10.0, -5.0])
    heading = 0.7
    ahead = origin + 3.0 * np.array([np.cos(heading), np.sin(heading)])
    left = origin + 2.0 * np.array([-np.sin(heading), np.cos(heading)])
    np.testing.assert_allclose(to_actor_frame(ahead, origin, heading), [3.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(to_actor_frame(left, origin, heading), [0.0, 2.0], atol=1e-12)


@given(x=finite, y=finite, h=st.floats(-10, 10), seed=st.integers(0, 2**31))
def test_round_trip_below_a_micrometre(x: float, y: float, h: float, seed: int) -> None:
    pts = np.random.default_rng(seed).normal(scale=50.0, size=(7, 60, 2)) + np.array([x, y])
    back = to_map_frame(to_actor_frame(pts, np.array([x, y]), h), np.array([x, y]), h)
    assert np.abs(back - pts).max() < 1e-6


def test_rotation_is_orthonormal() -> None:
    r = rotation_matrix(1.234)
    np.testing.assert_allclose(r @ r.T, np.eye(2), atol=1e-15)


@given(yaw=st.floats(-3.14159, 3.14159))
def test_quaternion_yaw_round_trip(yaw: float) -> None:
    assert abs(wrap_angle(yaw_from_quaternion(*quaternion_from_yaw(yaw)) - yaw)) < 1e-9
