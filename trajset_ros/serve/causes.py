"""Why the service does not answer: the reject causes of a track state and of a map message.

Each cause is one short string, counted per cause in the node's ``/diagnostics``. A rejected
track state comes back as an ``AnchorResult`` with ``valid`` False and its cause; a refused map
raises :class:`MapRejectedError` with its cause, and the previous map (if any) stays in force.
"""

from __future__ import annotations

from typing import Final

from trajset_ros.argoverse.vector_map import MapFormatError

# Why a track state is not answered with anchors.
REJECT_NO_MAP: Final[str] = "no_map"
REJECT_NO_TRACK_ID: Final[str] = "no_track_id"
"""An empty or all-whitespace track id (``child_frame_id``)."""
REJECT_BAD_TRACK_ID: Final[str] = "bad_track_id"
"""A track id longer than ``TRACK_ID_MAX_CHARS`` or with a non-printable character."""
REJECT_WRONG_FRAME: Final[str] = "wrong_frame"
REJECT_NAN_POSE: Final[str] = "nan_pose"
REJECT_BAD_STAMP: Final[str] = "bad_stamp"
"""The stamp is no time: ``nanosec`` of 1e9 or more, or before the epoch (``stamp_ns < 0``)."""
REJECT_OFF_MAP: Final[str] = "off_map"
REJECT_NO_COMPLIANT_ANCHOR: Final[str] = "no_compliant_anchor"
"""With ``dac.min_kept`` 0 (strict), no anchor of the placed set lies in the drivable area."""
REJECT_CAUSES: Final[tuple[str, ...]] = (
    REJECT_NO_MAP,
    REJECT_NO_TRACK_ID,
    REJECT_BAD_TRACK_ID,
    REJECT_WRONG_FRAME,
    REJECT_NAN_POSE,
    REJECT_BAD_STAMP,
    REJECT_OFF_MAP,
    REJECT_NO_COMPLIANT_ANCHOR,
)

# Why a map message is refused (the previous map, if any, stays in force).
MAP_REJECT_MALFORMED_JSON: Final[str] = "malformed_json"
"""Not JSON, or JSON nested deeper than the parser allows."""
MAP_REJECT_INVALID: Final[str] = "invalid_map"
"""JSON that is not a usable AV2 map: a bad field, no or zero-area drivable area, an absurd
extent or coordinate, or any failure while building its state."""
MAP_REJECT_TOO_LARGE: Final[str] = "map_too_large"
"""A drivable area whose raster would take more than ``MAX_MAP_RASTER_BYTES`` to build."""
MAP_REJECT_CAUSES: Final[tuple[str, ...]] = (
    MAP_REJECT_MALFORMED_JSON,
    MAP_REJECT_INVALID,
    MAP_REJECT_TOO_LARGE,
)


class MapRejectedError(MapFormatError):
    """A map message that cannot be used; ``cause`` is one of :data:`MAP_REJECT_CAUSES`."""

    def __init__(self, message: str, cause: str) -> None:
        super().__init__(message)
        self.cause = cause
