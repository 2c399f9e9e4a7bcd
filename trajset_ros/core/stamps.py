"""Time stamps: nanoseconds <-> (seconds, nanoseconds) and float seconds, one home.

ROS stamps (``builtin_interfaces/Time``: ``sec``, ``nanosec``), rosbag2 log times and the
scene JSON's ``stamp`` all split an integer nanosecond count the same way; durations in
seconds are ``ns / 1e9``. ``ros/track_msgs.py`` applies these to messages.
"""

from __future__ import annotations

from typing import Final

NS_PER_S: Final[int] = 1_000_000_000
"""Nanoseconds per second."""


def split_ns(stamp_ns: int) -> tuple[int, int]:
    """``(sec, nanosec)`` of a nanosecond count (``nanosec`` in [0, 1e9))."""
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    return sec, nanosec


def join_ns(sec: int, nanosec: int) -> int:
    """The nanosecond count of ``(sec, nanosec)`` (no range check: see ``stamp_to_ns``)."""
    return int(sec) * NS_PER_S + int(nanosec)


def ns_to_s(ns: float) -> float:
    """Seconds of a nanosecond count or duration (``ns / 1e9``)."""
    return ns / 1e9


def s_to_ns(seconds: float) -> int:
    """Whole nanoseconds of a duration in seconds (truncated toward zero)."""
    return int(seconds * 1e9)
