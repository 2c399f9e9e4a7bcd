"""One focal-track state as the service takes it, and the rule a track id must satisfy.

A track id (``child_frame_id`` of the ``nav_msgs/Odometry`` message, SPEC section 6) is
1 to :data:`TRACK_ID_MAX_CHARS` printable characters, not all whitespace
(:func:`track_id_problem`). The yaw of a pose comes from its orientation quaternion through
``trajset_ros.core.geometry.yaw_from_quaternion`` (scaled before squaring, NaN when unusable).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from trajset_ros.core.geometry import yaw_from_quaternion
from trajset_ros.serve.causes import REJECT_BAD_TRACK_ID, REJECT_NO_TRACK_ID

TRACK_ID_MAX_CHARS: Final[int] = 256
"""Longest track id answered; a longer one is rejected (``bad_track_id``)."""
ACTOR_FRAME_SUFFIX: Final[str] = "/actor"
"""The actor frame of track ``T`` is ``T/actor`` (output_frame ``actor``), not the bare id."""


def actor_frame_id(track_id: str) -> str:
    """The frame id of a track's actor frame: ``<track_id>/actor``."""
    return f"{track_id}{ACTOR_FRAME_SUFFIX}"


def track_id_problem(track_id: str) -> str | None:
    """The reject cause of a track id, or None when it is usable.

    Args:
        track_id: the id (``child_frame_id``).

    Returns:
        ``no_track_id`` for an empty or all-whitespace id, ``bad_track_id`` for one longer
        than :data:`TRACK_ID_MAX_CHARS` characters or with a non-printable character (a control
        character, a line break), else None. The length is checked first, so a 1 MB id costs
        nothing more than a short one.
    """
    if len(track_id) > TRACK_ID_MAX_CHARS:
        return REJECT_BAD_TRACK_ID
    if not track_id.strip():
        return REJECT_NO_TRACK_ID
    if not track_id.isprintable():
        return REJECT_BAD_TRACK_ID
    return None


def shown_track_id(track_id: str) -> str:
    """A track id as echoed in an answer: clipped to :data:`TRACK_ID_MAX_CHARS` characters."""
    return track_id if len(track_id) <= TRACK_ID_MAX_CHARS else track_id[:TRACK_ID_MAX_CHARS]


@dataclass(frozen=True)
class TrackQuery:
    """One focal-track state (what a ``nav_msgs/Odometry`` message carries).

    Attributes:
        track_id: the track's id (``child_frame_id``).
        frame_id: the frame of the pose (``header.frame_id``).
        stamp_ns: the input's stamp in nanoseconds (-1: no time, refused as ``bad_stamp``).
        x: position x in the map frame.
        y: position y in the map frame.
        yaw: heading in radians (NaN for an unusable orientation).
        speed: speed in m/s (used only by a speed-dependent goal bound of the classifier).
    """

    track_id: str
    frame_id: str
    stamp_ns: int
    x: float
    y: float
    yaw: float
    speed: float = math.nan

    @classmethod
    def from_pose(
        cls,
        track_id: str,
        frame_id: str,
        stamp_ns: int,
        position: tuple[float, float],
        orientation: tuple[float, float, float, float],
        velocity: tuple[float, float] = (math.nan, math.nan),
    ) -> TrackQuery:
        """The query of a pose with an orientation quaternion (how an Odometry message reads).

        Args:
            track_id: the track id.
            frame_id: the pose's frame.
            stamp_ns: the stamp in nanoseconds.
            position: (x, y) in ``frame_id``.
            orientation: (qx, qy, qz, qw), any finite scale (normalized here; NaN yaw when it
                has no usable direction, which the service rejects as ``nan_pose``).
            velocity: (vx, vy) of the twist, m/s (the speed is their norm).

        Returns:
            The query.
        """
        return cls(
            track_id=track_id,
            frame_id=frame_id,
            stamp_ns=int(stamp_ns),
            x=float(position[0]),
            y=float(position[1]),
            yaw=yaw_from_quaternion(*(float(q) for q in orientation)),
            speed=math.hypot(float(velocity[0]), float(velocity[1])),
        )
