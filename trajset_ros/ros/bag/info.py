"""``trajset bag info``: topics, types, counts, QoS and time span of a bag, after validating it.

Also the checks shared with the player: a scene bag (one with ``/av2/focal_track``) must carry
its map, and every type must be importable with an installed definition whose RIHS01 hash matches
the one recorded.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from trajset_ros.ros.bag.errors import BagError
from trajset_ros.ros.bag.msg_defs import split_type_name, type_hash
from trajset_ros.ros.bag.reader import BagContents, open_bag
from trajset_ros.ros.bag.scene_topics import TOPIC_FOCAL, TOPIC_MAP


def message_class(type_name: str, where: str) -> Any:
    """The installed Python class of ``pkg/msg/Type``.

    Raises:
        BagError: no installed package provides it (``where`` names the file and topic).
    """
    try:
        pkg, ns, name = split_type_name(type_name)
        return getattr(importlib.import_module(f"{pkg}.{ns}"), name)
    except (ValueError, ImportError, AttributeError):
        raise BagError(
            f"{where}: unknown schema {type_name!r} (no installed message package provides it)"
        ) from None


def check_playable(bag: BagContents, map_topic: str = TOPIC_MAP) -> None:
    """Raise :class:`BagError` if the bag cannot be replayed faithfully.

    - a scene bag (has ``/av2/focal_track``) without a message on ``map_topic``;
    - a type no installed package provides (unknown schema);
    - a recorded ``topic_type_hash`` that differs from the installed type's.
    """
    if TOPIC_FOCAL in bag.topics:
        info = bag.topics.get(map_topic)
        if info is None or info.count == 0:
            raise BagError(
                f"{bag.path}: scene bag has no map (no message on {map_topic!r}); "
                "the node needs the map before the focal track"
            )
    for t in bag.topics.values():
        message_class(t.type, f"{bag.path}: topic {t.name!r}")
        installed = type_hash(t.type)
        if t.type_hash and installed and t.type_hash != installed:
            raise BagError(
                f"{bag.path}: topic {t.name!r}: schema {t.type!r} hash {t.type_hash} differs from "
                f"the installed definition's {installed}"
            )


def describe(bag: BagContents) -> dict[str, Any]:
    """JSON-ready description of a bag."""
    return {
        "path": str(bag.path),
        "library": bag.library,
        "messages": bag.message_count,
        "start_ns": bag.start_ns,
        "end_ns": bag.end_ns,
        "duration_s": bag.duration_ns / 1e9,
        "topics": [
            {
                "name": t.name,
                "type": t.type,
                "count": t.count,
                "reliability": t.qos[0].reliability if t.qos else "unknown",
                "durability": t.qos[0].durability if t.qos else "unknown",
                "depth": t.qos[0].depth if t.qos else 0,
            }
            for t in bag.topics.values()
        ],
    }


def format_info(desc: dict[str, Any]) -> str:
    """Human-readable ``describe`` output, in the spirit of ``ros2 bag info``."""
    lines = [
        f"Files:       {desc['path']}",
        f"Library:     {desc['library']}",
        f"Duration:    {desc['duration_s']:.3f} s",
        f"Start:       {desc['start_ns']} ns",
        f"End:         {desc['end_ns']} ns",
        f"Messages:    {desc['messages']}",
        "Topics:",
    ]
    width = max((len(t["name"]) for t in desc["topics"]), default=0)
    for t in desc["topics"]:
        lines.append(
            f"  {t['name']:<{width}}  {t['type']:<36} {t['count']:>7} msgs  "
            f"{t['reliability']}/{t['durability']}/depth {t['depth']}"
        )
    return "\n".join(lines)


def bag_info(path: Path | str) -> dict[str, Any]:
    """Open, validate (every chunk CRC, counts vs statistics, scene-bag checks) and describe.

    Raises:
        BagError: naming the file and the fault.
    """
    bag = open_bag(path, verify=True)
    check_playable(bag)
    return describe(bag)
