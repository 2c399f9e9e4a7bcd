"""``trajset bag info``: topics, types, counts, QoS and time span of a bag, after validating it.

Also the checks shared with the player: a scene bag (one with ``/av2/focal_track``) must carry
its map, and every selected topic's type must be importable with an installed definition whose
RIHS01 hash matches the one recorded. ``info`` lists a topic whose type is not installed (a
``ros2 bag record -a`` bag carries ``/events/write_split``) and says so, rather than refusing the
bag. It reads the summary only (statistics, schemas, channels) and says so; ``verify`` reads
every chunk. Any MCAP recording is described: a scene bag (one with ``/av2/map`` or
``/av2/scenario``, as ``bag from-av2`` writes) gets its scene summary and must carry its map; any
other recording (e.g. of the node's inputs and outputs, ``/av2/focal_track`` among them) gets
the topic summary alone.
"""

from __future__ import annotations

import importlib
from collections.abc import Collection
from pathlib import Path
from typing import Any

from trajset_ros.ros.bag.errors import BagError
from trajset_ros.ros.bag.msg_defs import split_type_name, type_hash
from trajset_ros.ros.bag.reader import BagContents, open_bag
from trajset_ros.ros.bag.scene_topics import (
    CUSTOM_FOCAL_TRACK_ID,
    CUSTOM_LOG_ID,
    CUSTOM_SCENARIO_ID,
    TOPIC_FOCAL,
    TOPIC_MAP,
    TOPIC_SCENARIO,
)

SUMMARY_ONLY_NOTE = "summary only: chunks not read, CRCs not checked (--verify reads every chunk)"
VERIFIED_NOTE = "every chunk read, CRCs and message counts checked"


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


def type_problem(bag: BagContents, topic: str) -> str | None:
    """Why a topic cannot be replayed (type not installed, or another type hash), else None."""
    t = bag.topics[topic]
    try:
        message_class(t.type, f"{bag.path}: topic {t.name!r}")
    except BagError as exc:
        return str(exc)
    installed = type_hash(t.type)
    if t.type_hash and installed and t.type_hash != installed:
        return (
            f"{bag.path}: topic {t.name!r}: schema {t.type!r} hash {t.type_hash} differs from "
            f"the installed definition's {installed}"
        )
    return None


def check_scene_map(bag: BagContents, map_topic: str = TOPIC_MAP) -> None:
    """Raise :class:`BagError` if a scene bag (one with ``/av2/focal_track``) has no map."""
    if TOPIC_FOCAL not in bag.topics:
        return
    info = bag.topics.get(map_topic)
    if info is None or info.count == 0:
        raise BagError(
            f"{bag.path}: scene bag has no map (no message on {map_topic!r}); "
            "the node needs the map before the focal track"
        )


def check_playable(
    bag: BagContents, map_topic: str = TOPIC_MAP, topics: Collection[str] | None = None
) -> None:
    """Raise :class:`BagError` if the selected topics cannot be replayed faithfully.

    - a scene bag (has ``/av2/focal_track`` selected) without a message on ``map_topic``;
    - a selected topic whose type no installed package provides (unknown schema);
    - a selected topic whose recorded ``topic_type_hash`` differs from the installed type's.

    Args:
        bag: the opened bag.
        map_topic: the scene bag's map topic.
        topics: the topics to be played (default all); other topics are not checked.
    """
    selected = [t for t in bag.topics if topics is None or t in topics]
    if TOPIC_FOCAL in selected:
        check_scene_map(bag, map_topic)
    for name in selected:
        problem = type_problem(bag, name)
        if problem is not None:
            raise BagError(problem)


def is_scene_bag(bag: BagContents) -> bool:
    """Whether a bag is an AV2 scene as ``bag from-av2`` writes it (a map or scenario topic)."""
    return TOPIC_MAP in bag.topics or TOPIC_SCENARIO in bag.topics


def scene_summary(bag: BagContents) -> dict[str, str] | None:
    """The scene a scene bag holds (from its rosbag2 ``custom_data``), else None."""
    if not is_scene_bag(bag):
        return None
    info = bag.metadata.get("rosbag2_bagfile_information", bag.metadata)
    custom = info.get("custom_data") if isinstance(info, dict) else None
    custom = custom if isinstance(custom, dict) else {}
    keys = (
        ("scenario_id", CUSTOM_SCENARIO_ID),
        ("focal_track_id", CUSTOM_FOCAL_TRACK_ID),
        ("log_id", CUSTOM_LOG_ID),
    )
    return {name: str(custom[key]) for name, key in keys if key in custom}


def describe(bag: BagContents, verified: bool = False) -> dict[str, Any]:
    """JSON-ready description of a bag (``verified``: every chunk was read)."""
    return {
        "path": str(bag.path),
        "kind": "scene" if is_scene_bag(bag) else "recording",
        "scene": scene_summary(bag),
        "verified": verified,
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
                "playable": type_problem(bag, t.name) is None,
            }
            for t in bag.topics.values()
        ],
    }


def format_info(desc: dict[str, Any]) -> str:
    """Human-readable ``describe`` output, in the spirit of ``ros2 bag info``."""
    lines = [
        f"Files:       {desc['path']}",
        f"Kind:        {desc.get('kind', 'recording')}",
    ]
    for key, value in (desc.get("scene") or {}).items():
        lines.append(f"  {key + ':':<13}{value}")
    lines += [
        f"Checked:     {VERIFIED_NOTE if desc.get('verified') else SUMMARY_ONLY_NOTE}",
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
            + ("" if t.get("playable", True) else "  (type not installed: not playable)")
        )
    return "\n".join(lines)


def bag_info(path: Path | str, verify: bool = False) -> dict[str, Any]:
    """Open (the summary; with ``verify`` every chunk CRC and the counts too) and describe.

    A scene bag (:func:`is_scene_bag`) without its map is refused; any other recording is
    described by its topics; a topic whose type is not installed is listed with
    ``playable: false``.

    Raises:
        BagError: naming the file and the fault.
    """
    bag = open_bag(path, verify=verify)
    if is_scene_bag(bag):
        check_scene_map(bag)
    return describe(bag, verified=verify)
