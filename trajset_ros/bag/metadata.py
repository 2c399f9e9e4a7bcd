"""rosbag2's metadata of a bag: offered QoS profiles, topics and the bag file information.

What rosbag2 Jazzy (metadata version 9) records beside the messages: per channel the
``offered_qos_profiles`` (a YAML sequence of profiles, the policies by name) and per bag the
``rosbag2_bagfile_information`` document, stored both as the MCAP ``rosbag2`` metadata record
(key ``serialized_metadata``) and, in a bag folder, as ``metadata.yaml``. Profiles written by
rosbag2 before version 9 (policies as rmw enum integers) are read too.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

import yaml

from trajset_ros.bag.errors import BagError
from trajset_ros.bag.msg_defs import MESSAGE_ENCODING, type_hash
from trajset_ros.bag.yaml_text import dump_yaml, load_yaml

PROFILE: Final[str] = "ros2"
"""The MCAP header profile of a rosbag2 file."""
LIBRARY: Final[str] = "trajset_ros/0.1.0 (mcap-python)"
METADATA_NAME: Final[str] = "rosbag2"
METADATA_KEY: Final[str] = "serialized_metadata"
ROSBAG2_VERSION: Final[int] = 9
ROS_DISTRO: Final[str] = "jazzy"
INFINITE_SEC: Final[int] = 9223372036
INFINITE_NSEC: Final[int] = 854775807


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile as rosbag2 records it.

    Attributes:
        history: ``keep_last``, ``keep_all``, ``system_default`` or ``unknown``.
        depth: history depth (0 when unknown).
        reliability: ``reliable``, ``best_effort``, ``system_default`` or ``unknown``.
        durability: ``volatile``, ``transient_local``, ``system_default`` or ``unknown``.
        deadline: (sec, nsec); (9223372036, 854775807) is infinite.
        lifespan: (sec, nsec).
        liveliness: ``automatic``, ``manual_by_topic``, ``system_default`` or ``unknown``.
        liveliness_lease_duration: (sec, nsec).
        avoid_ros_namespace_conventions: as in rmw.
    """

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = (INFINITE_SEC, INFINITE_NSEC)
    lifespan: tuple[int, int] = (INFINITE_SEC, INFINITE_NSEC)
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = (INFINITE_SEC, INFINITE_NSEC)
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The profile as the YAML mapping rosbag2 writes (metadata version 9)."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": {"sec": self.deadline[0], "nsec": self.deadline[1]},
            "lifespan": {"sec": self.lifespan[0], "nsec": self.lifespan[1]},
            "liveliness": self.liveliness,
            "liveliness_lease_duration": {
                "sec": self.liveliness_lease_duration[0],
                "nsec": self.liveliness_lease_duration[1],
            },
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }

    @property
    def latched(self) -> bool:
        """Transient-local durability (a late subscriber still gets the last message)."""
        return self.durability == "transient_local"


LATCHED_QOS: Final[QosProfile] = QosProfile(depth=1, durability="transient_local")
STREAM_QOS: Final[QosProfile] = QosProfile(depth=10)


@dataclass(frozen=True)
class TopicSpec:
    """A topic to write (rosbag2's topic metadata).

    Attributes:
        name: topic name (``/av2/map``).
        type: ``pkg/msg/Type``.
        qos: offered QoS profiles recorded for it.
    """

    name: str
    type: str
    qos: tuple[QosProfile, ...] = (STREAM_QOS,)


# rmw enum values, for profiles written by rosbag2 before metadata version 9 (integers).
_HISTORY: Final[dict[int, str]] = {0: "system_default", 1: "keep_last", 2: "keep_all"}
_RELIABILITY: Final[dict[int, str]] = {0: "system_default", 1: "reliable", 2: "best_effort"}
_DURABILITY: Final[dict[int, str]] = {0: "system_default", 1: "transient_local", 2: "volatile"}
_LIVELINESS: Final[dict[int, str]] = {0: "system_default", 1: "automatic", 3: "manual_by_topic"}


def dump_qos_profiles(profiles: Sequence[QosProfile]) -> str:
    """The ``offered_qos_profiles`` channel metadata text, formatted as yaml-cpp dumps it.

    Args:
        profiles: the offered profiles (one per publisher).

    Returns:
        A YAML block sequence without a final newline (``[]`` for no profiles, as rosbag2
        writes an empty vector).
    """
    if not profiles:
        return "[]"
    return dump_yaml([p.to_dict() for p in profiles]).removesuffix("\n")


def _policy(value: Any, table: Mapping[int, str]) -> str:
    if isinstance(value, bool):
        return "unknown"
    if isinstance(value, int):
        return table.get(value, "unknown")
    return str(value).lower()


def _time(value: Any) -> tuple[int, int]:
    if not isinstance(value, Mapping):
        return (0, 0)
    return (int(value.get("sec", 0)), int(value.get("nsec", 0)))


def parse_qos_profiles(
    text: str | Sequence[Any], where: str = "offered_qos_profiles"
) -> list[QosProfile]:
    """Parse ``offered_qos_profiles`` (rosbag2 v8 integers or v9 names, string or parsed YAML).

    Args:
        text: the channel metadata text, or the already parsed sequence.
        where: names the file and topic in an error.

    Returns:
        One profile per mapping of the sequence.

    Raises:
        BagError: the text is not a YAML sequence of mappings.
    """
    if isinstance(text, str):
        if not text.strip():
            return []
        try:
            doc = load_yaml(text)
        except yaml.YAMLError as exc:
            raise BagError(f"{where}: not YAML ({exc})") from None
    else:
        doc = list(text)
    if doc is None:
        return []
    if not isinstance(doc, list) or not all(isinstance(x, Mapping) for x in doc):
        raise BagError(f"{where}: expected a sequence of QoS mappings, got {type(doc).__name__}")
    return [
        QosProfile(
            history=_policy(item.get("history", "unknown"), _HISTORY),
            depth=int(item.get("depth", 0) or 0),
            reliability=_policy(item.get("reliability", "unknown"), _RELIABILITY),
            durability=_policy(item.get("durability", "unknown"), _DURABILITY),
            deadline=_time(item.get("deadline")),
            lifespan=_time(item.get("lifespan")),
            liveliness=_policy(item.get("liveliness", "unknown"), _LIVELINESS),
            liveliness_lease_duration=_time(item.get("liveliness_lease_duration")),
            avoid_ros_namespace_conventions=bool(
                item.get("avoid_ros_namespace_conventions", False)
            ),
        )
        for item in doc
    ]


def bagfile_information(
    topics: Sequence[tuple[TopicSpec, int]],
    start_ns: int,
    duration_ns: int,
    file_name: str,
    custom_data: Mapping[str, str],
) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` document of a one-file bag.

    Args:
        topics: each topic with its message count, in channel order.
        start_ns: earliest log time (0 for an empty bag).
        duration_ns: latest minus earliest log time.
        file_name: the ``.mcap`` file's name (relative to the bag folder).
        custom_data: string pairs for ``custom_data``.

    Returns:
        The document (metadata version 9).
    """
    count = sum(n for _, n in topics)
    return {
        "version": ROSBAG2_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration_ns},
        "starting_time": {"nanoseconds_since_epoch": start_ns},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": spec.name,
                    "type": spec.type,
                    "serialization_format": MESSAGE_ENCODING,
                    "offered_qos_profiles": [q.to_dict() for q in spec.qos],
                    "type_description_hash": type_hash(spec.type),
                },
                "message_count": n,
            }
            for spec, n in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [
            {
                "path": file_name,
                "starting_time": {"nanoseconds_since_epoch": start_ns},
                "duration": {"nanoseconds": duration_ns},
                "message_count": count,
            }
        ],
        "custom_data": dict(custom_data),
        "ros_distro": ROS_DISTRO,
    }


def serialized_metadata(info: Mapping[str, Any]) -> str:
    """The ``serialized_metadata`` record text: the bag file information as YAML."""
    return dump_yaml(info)


def metadata_yaml(info: Mapping[str, Any]) -> str:
    """A bag folder's ``metadata.yaml``: the bag file information under its rosbag2 key."""
    return dump_yaml({"rosbag2_bagfile_information": info})
