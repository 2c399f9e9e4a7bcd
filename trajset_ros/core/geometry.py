"""The actor frame (SPEC section 2) and small planar helpers.

The actor frame has its origin at the focal position at t=49 and its x axis along the heading
at t=49: ``local = (xy - p49) @ R(h49)`` and back ``xy = local @ R(h49).T + p49``, with ``R`` the
counter-clockwise rotation by the heading. This is the normalization "to FT's last observation
state using the rotation matrix R" of Algorithm 1 (lines 3-4).
"""

import math
from typing import Final

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat, NDArrayFloat64

MIN_QUATERNION_NORM: Final[float] = 1e-6  # below this an orientation has no usable yaw


def rotation_matrix(heading_rad: float) -> NDArrayFloat64:
    """Counter-clockwise rotation by ``heading_rad`` (Algorithm 1, line 4).

    Args:
        heading_rad: Heading in radians.

    Returns:
        (2, 2) rotation matrix ``[[cos, -sin], [sin, cos]]``.
    """
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    return np.array([[c, -s], [s, c]], dtype=np.float64)


def to_actor_frame(xy: NDArrayFloat, origin: NDArrayFloat, heading_rad: float) -> NDArrayFloat64:
    """Express map-frame points in the actor frame.

    Args:
        xy: (..., 2) points in the map (city) frame.
        origin: (2,) focal position at t=49.
        heading_rad: focal heading at t=49.

    Returns:
        (..., 2) points in the actor frame, float64.
    """
    pts = np.asarray(xy, dtype=np.float64)
    return (pts - np.asarray(origin, dtype=np.float64)) @ rotation_matrix(heading_rad)


def to_map_frame(local: NDArrayFloat, origin: NDArrayFloat, heading_rad: float) -> NDArrayFloat64:
    """Place actor-frame points at a pose in the map frame (inverse of :func:`to_actor_frame`).

    Args:
        local: (..., 2) points in the actor frame (for a set: (K, 60, 2)).
        origin: (2,) position of the pose.
        heading_rad: yaw of the pose.

    Returns:
        (..., 2) points in the map frame, float64.
    """
    pts = np.asarray(local, dtype=np.float64)
    return pts @ rotation_matrix(heading_rad).T + np.asarray(origin, dtype=np.float64)


def wrap_angle(angle_rad: float | NDArrayFloat) -> float | NDArrayFloat:
    """Wrap angles to [-pi, pi).

    Args:
        angle_rad: scalar or array of angles in radians.

    Returns:
        The wrapped angles, same shape.
    """
    return (np.asarray(angle_rad) + np.pi) % (2.0 * np.pi) - np.pi


def yaw_from_quaternion(qx: float, qy: float, qz: float, qw: float) -> float:
    """Yaw (rotation about z) of an orientation quaternion, normalized first.

    The components are scaled by a power of two (exact) so that the largest is in [0.5, 1)
    before they are squared: a huge finite quaternion neither overflows nor loses its yaw, and
    for every quaternion whose squares stay finite the result is bit-identical to normalizing
    by ``sqrt(qx^2 + qy^2 + qz^2 + qw^2)`` directly.

    Args:
        qx: quaternion x.
        qy: quaternion y.
        qz: quaternion z.
        qw: quaternion w.

    Returns:
        Yaw in radians, in [-pi, pi]; NaN when a component is non-finite or the norm is below
        :data:`MIN_QUATERNION_NORM`.
    """
    q = (qx, qy, qz, qw)
    if not all(math.isfinite(v) for v in q):
        return math.nan
    peak = max(abs(v) for v in q)
    if 2.0 * peak < MIN_QUATERNION_NORM:  # norm <= 2 * peak: too short (zero, denormal)
        return math.nan
    exponent = math.frexp(peak)[1]
    qx, qy, qz, qw = (math.ldexp(v, -exponent) for v in q)
    scaled_norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if scaled_norm < math.ldexp(MIN_QUATERNION_NORM, -exponent):  # compared scaled: no overflow
        return math.nan
    qx, qy, qz, qw = (v / scaled_norm for v in (qx, qy, qz, qw))
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def yaw_from_rotations(rotations: NDArrayFloat64) -> NDArrayFloat64:
    """Yaw of rotation matrices: the angle of the rotated body x axis in the xy plane.

    Args:
        rotations: (n, 3, 3) rotation matrices.

    Returns:
        (n,) yaw in radians, in [-pi, pi].
    """
    return np.arctan2(rotations[:, 1, 0], rotations[:, 0, 0])


def quaternion_from_yaw(yaw_rad: float) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation about z.

    Args:
        yaw_rad: yaw in radians.

    Returns:
        (qx, qy, qz, qw).
    """
    half = 0.5 * yaw_rad
    return (0.0, 0.0, float(np.sin(half)), float(np.cos(half)))
