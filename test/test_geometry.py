from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from trajset_ros.core.geometry import (
    MIN_QUATERNION_NORM,
    quaternion_from_yaw,
    rotation_matrix,
    to_actor_frame,
    to_map_frame,
    wrap_angle,
    yaw_from_quaternion,
    yaw_from_rotations,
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


@given(
    yaw=st.floats(-3.14159, 3.14159), scale=st.sampled_from([1e-5, 0.3, 7.0, 1e150, 1e200, 1e300])
)
def test_quaternion_yaw_is_scale_free_and_never_overflows(yaw: float, scale: float) -> None:
    q = quaternion_from_yaw(yaw)
    got = yaw_from_quaternion(*(scale * v for v in q))
    assert math.isfinite(got)
    assert abs(wrap_angle(got - yaw)) < 1e-9


def test_huge_quaternion_keeps_its_yaw() -> None:
    q = quaternion_from_yaw(1.0)
    assert abs(yaw_from_quaternion(*(1e200 * v for v in q)) - 1.0) < 1e-12
    assert abs(yaw_from_quaternion(0.0, 0.0, 1e308, 1e308) - math.pi / 2) < 1e-12


def test_normal_quaternions_match_direct_normalization_bit_for_bit() -> None:
    rng = np.random.default_rng(0)
    for q in rng.normal(size=(500, 4)) * rng.uniform(1e-3, 1e3, size=(500, 1)):
        n = math.sqrt(sum(float(v) * float(v) for v in q))
        x, y, z, w = (float(v) / n for v in q)
        want = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        assert yaw_from_quaternion(*(float(v) for v in q)) == want


@pytest.mark.parametrize(
    "q",
    [
        (0.0, 0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0, 9e-7),
        (1e-7, -2e-7, 3e-7, 1e-7),
        (math.nan, 0.0, 0.0, 1.0),
        (0.0, 0.0, math.inf, 1.0),
        (0.0, -math.inf, 0.0, 1.0),
    ],
)
def test_unusable_quaternion_gives_nan(q: tuple[float, float, float, float]) -> None:
    assert math.isnan(yaw_from_quaternion(*q))


def test_quaternion_at_the_norm_floor_is_usable() -> None:
    assert yaw_from_quaternion(0.0, 0.0, 0.0, MIN_QUATERNION_NORM) == 0.0


def test_yaw_from_rotations_matches_the_rotation_matrix() -> None:
    yaws = np.linspace(-3.0, 3.0, 13)
    rot = np.zeros((len(yaws), 3, 3))
    rot[:, :2, :2] = np.stack([rotation_matrix(float(h)) for h in yaws])
    rot[:, 2, 2] = 1.0
    np.testing.assert_allclose(yaw_from_rotations(rot), yaws, atol=1e-15)


def test_yaw_from_quaternion_near_the_float_limit_does_not_overflow() -> None:
    big = 1.7976931348623157e308
    assert yaw_from_quaternion(0.0, 0.0, big, big) == pytest.approx(math.pi / 2)
    assert yaw_from_quaternion(big, big, big, big) == pytest.approx(math.pi / 2)
