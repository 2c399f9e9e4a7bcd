"""The topics of a scene bag (``trajset bag from-av2``): names, types, QoS and point layout.

Topics (see docs/bags.md):

==================== ============================ ===============================================
topic                type                         content
==================== ============================ ===============================================
``/av2/map``         ``std_msgs/msg/String``      the ``log_map_archive_*.json`` text, once, at the
                                                  first timestamp; QoS reliable, transient-local,
                                                  depth 1 (latched)
``/av2/scenario``    ``std_msgs/msg/String``      JSON: scenario id, city, focal track id, the 110
                                                  timestamps, the track table (index -> id, object
                                                  type, category); once, latched
``/av2/focal_track`` ``nav_msgs/msg/Odometry``    the focal track at each observed step (t=0..49,
                                                  10 Hz): frame ``map``, child frame the track id,
                                                  position, yaw quaternion, twist = velocity in the
                                                  child (body) frame as nav_msgs/Odometry defines
``/av2/agents``      ``sensor_msgs/msg/PointCloud2`` every other track observed at that step, one
                                                  point each: x, y, z (float32, for RViz),
                                                  position_x, position_y, position_z, heading,
                                                  velocity_x, velocity_y (float64, map frame),
                                                  track_index (uint32, into the track table),
                                                  object_type, category (uint8); 72-byte points,
                                                  every field at its natural alignment
``/av2/focal_future`` ``nav_msgs/msg/Path``       the true future t=50..109 (for evaluation), once,
                                                  stamped at t=49
==================== ============================ ===============================================
"""

from __future__ import annotations

from typing import Any, Final

import numpy as np

from trajset_ros.bag.metadata import LATCHED_QOS, STREAM_QOS, QosProfile, TopicSpec

TOPIC_MAP: Final[str] = "/av2/map"
TOPIC_SCENARIO: Final[str] = "/av2/scenario"
TOPIC_FOCAL: Final[str] = "/av2/focal_track"
TOPIC_AGENTS: Final[str] = "/av2/agents"
TOPIC_FUTURE: Final[str] = "/av2/focal_future"
MAP_FRAME: Final[str] = "map"
FUTURE_QOS: Final[QosProfile] = QosProfile(depth=1)

TOPICS: Final[tuple[TopicSpec, ...]] = (
    TopicSpec(TOPIC_MAP, "std_msgs/msg/String", (LATCHED_QOS,)),
    TopicSpec(TOPIC_SCENARIO, "std_msgs/msg/String", (LATCHED_QOS,)),
    TopicSpec(TOPIC_FOCAL, "nav_msgs/msg/Odometry", (STREAM_QOS,)),
    TopicSpec(TOPIC_AGENTS, "sensor_msgs/msg/PointCloud2", (STREAM_QOS,)),
    TopicSpec(TOPIC_FUTURE, "nav_msgs/msg/Path", (FUTURE_QOS,)),
)

OBJECT_TYPES: Final[tuple[str, ...]] = (
    "vehicle",
    "pedestrian",
    "motorcyclist",
    "cyclist",
    "bus",
    "static",
    "background",
    "construction",
    "riderless_bicycle",
    "unknown",
)
"""AV2 ``ObjectType`` values; the ``object_type`` field of ``/av2/agents`` indexes this table."""

AGENT_DTYPE: Final[np.dtype[Any]] = np.dtype(
    [
        ("x", "<f4"),
        ("y", "<f4"),
        ("z", "<f4"),
        ("_pad0", "V4"),
        ("position_x", "<f8"),
        ("position_y", "<f8"),
        ("position_z", "<f8"),
        ("heading", "<f8"),
        ("velocity_x", "<f8"),
        ("velocity_y", "<f8"),
        ("track_index", "<u4"),
        ("object_type", "u1"),
        ("category", "u1"),
        ("_pad1", "V2"),
    ]
)
"""One ``/av2/agents`` point (little endian, 72 bytes). RViz's XYZ transformer needs float32
``x``, ``y``, ``z``; the full-precision map-frame position is ``position_*`` (float64, at 8-byte
aligned offsets, as is every point's start). ``_pad*`` fields are padding, not PointFields."""

POINTFIELD_TYPES: Final[dict[str, int]] = {"<f4": 7, "<f8": 8, "<u4": 6, "|u1": 2}
"""``sensor_msgs/msg/PointField`` datatype of each :data:`AGENT_DTYPE` field type."""

# Keys of a scene bag's rosbag2 custom_data (what it was converted from).
CUSTOM_SCENARIO_ID: Final[str] = "trajset_ros.scenario_id"
CUSTOM_LOG_ID: Final[str] = "trajset_ros.log_id"
CUSTOM_FOCAL_TRACK_ID: Final[str] = "trajset_ros.focal_track_id"
CUSTOM_SOURCE_PARQUET: Final[str] = "trajset_ros.source_parquet"
CUSTOM_SOURCE_MAP: Final[str] = "trajset_ros.source_map"
