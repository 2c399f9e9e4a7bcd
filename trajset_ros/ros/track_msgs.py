"""Focal-track states as ``nav_msgs/Odometry``: built from a state, read into a query.

:func:`odometry_msg` is the one way the package makes a track state (tests, benchmarks, the
demo, the AV2 -> bag converter with :func:`odometry_arrays`); :func:`track_query` is the one way
the node reads one and :func:`track_state` the way a bag's state is read back (SPEC section 6:
``header.frame_id`` the map frame, ``child_frame_id`` the track id, the pose, the twist in the
body frame, as ``nav_msgs/Odometry`` defines it).
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry

from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.geometry import quaternion_from_yaw, yaw_from_quaternion
from trajset_ros.core.stamps import NS_PER_S, join_ns, split_ns
from trajset_ros.serve.query import TrackQuery
from trajset_ros.serve.settings import DEFAULT_MAP_FRAME


def stamp_to_ns(stamp: Time) -> int:
    """Nanoseconds of a ``builtin_interfaces/Time``; -1 for one that is no time.

    ``nanosec`` must lie in [0, 1e9) and the time must not precede the epoch; else -1, which
    the serving core refuses as ``bad_stamp`` (``serve.causes``).
    """
    ns = join_ns(stamp.sec, stamp.nanosec)
    return ns if 0 <= int(stamp.nanosec) < NS_PER_S and ns >= 0 else -1


def set_stamp(stamp: Time, stamp_ns: int) -> None:
    """Write a nanosecond stamp into a ``builtin_interfaces/Time`` in place."""
    stamp.sec, stamp.nanosec = split_ns(stamp_ns)


def odometry_msg(
    track_id: str,
    stamp_ns: int,
    x: float,
    y: float,
    yaw: float,
    vx: float = 0.0,
    vy: float = 0.0,
    frame_id: str = DEFAULT_MAP_FRAME,
    orientation: tuple[float, float, float, float] | None = None,
) -> Odometry:
    """One focal-track state.

    Args:
        track_id: the track id (``child_frame_id``).
        stamp_ns: the stamp in nanoseconds.
        x: position x in ``frame_id``.
        y: position y in ``frame_id``.
        yaw: heading in radians (ignored when ``orientation`` is given).
        vx: twist linear x (child frame, m/s).
        vy: twist linear y (child frame, m/s).
        frame_id: the pose's frame.
        orientation: an explicit (qx, qy, qz, qw), e.g. an unusable one in tests.

    Returns:
        The message.
    """
    m = Odometry()
    m.header.frame_id = frame_id
    set_stamp(m.header.stamp, stamp_ns)
    m.child_frame_id = track_id
    m.pose.pose.position.x, m.pose.pose.position.y = float(x), float(y)
    o = m.pose.pose.orientation
    o.x, o.y, o.z, o.w = orientation if orientation is not None else quaternion_from_yaw(yaw)
    m.twist.twist.linear.x, m.twist.twist.linear.y = float(vx), float(vy)
    return m


def track_query(msg: Odometry) -> TrackQuery:
    """The service's query of one track state (yaw NaN for an unusable orientation)."""
    pose = msg.pose.pose
    q = pose.orientation
    twist = msg.twist.twist.linear
    return TrackQuery(
        track_id=msg.child_frame_id,
        frame_id=msg.header.frame_id,
        stamp_ns=stamp_to_ns(msg.header.stamp),
        x=float(pose.position.x),
        y=float(pose.position.y),
        yaw=yaw_from_quaternion(q.x, q.y, q.z, q.w),
        speed=math.hypot(twist.x, twist.y),
    )


def odometry_arrays(
    headings: NDArrayFloat64, velocities: NDArrayFloat64
) -> tuple[NDArrayFloat64, NDArrayFloat64, NDArrayFloat64]:
    """The orientation and body-frame twist of many states at once (the converter's steps).

    Args:
        headings: (N,) yaw in radians.
        velocities: (N, 2) velocity in the map frame (m/s).

    Returns:
        (N,) quaternion z, (N,) quaternion w (a rotation about z) and (N, 2) the twist in the
        body frame (``child_frame_id``), for :func:`odometry_msg`'s ``orientation`` and
        ``vx``, ``vy``.
    """
    half = 0.5 * headings
    cos_h, sin_h = np.cos(headings), np.sin(headings)
    v = velocities
    body = np.stack([cos_h * v[:, 0] + sin_h * v[:, 1], -sin_h * v[:, 0] + cos_h * v[:, 1]], 1)
    return np.sin(half), np.cos(half), body


def track_state(msg: Odometry) -> tuple[NDArrayFloat64, float, NDArrayFloat64]:
    """The position (2,), yaw (NaN when unusable) and map-frame velocity (2,) of a state.

    The twist is in the body frame (``nav_msgs/Odometry``), rotated here by the yaw.
    """
    pose, twist = msg.pose.pose, msg.twist.twist.linear
    q = pose.orientation
    yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w)
    c, s = math.cos(yaw), math.sin(yaw)
    velocity = np.array([c * twist.x - s * twist.y, s * twist.x + c * twist.y])
    return np.array([pose.position.x, pose.position.y], dtype=np.float64), yaw, velocity
