"""``trajset bag info``'s description: topics, types, counts, QoS and time span of a bag.

Also the check shared with the player: a scene bag (one with ``/av2/focal_track``) must carry
its map. Whether a topic's type is installed (importable, with the recorded RIHS01 hash) is the
ROS side's question (``ros/bag/installed.py``), passed in as ``type_problem``. ``info`` lists a
topic whose type is not installed (a ``ros2 bag record -a`` bag carries ``/events/write_split``)
and says so, rather than refusing the bag. It reads the summary only (statistics, schemas,
channels) and says so; ``verify`` reads every chunk. Any MCAP recording is described: a scene
bag (one with ``/av2/map`` or ``/av2/scenario``, as ``bag from-av2`` writes) gets its scene
summary and must carry its map; any other recording (e.g. of the node's inputs and outputs,
``/av2/focal_track`` among them) gets the topic summary alone.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from trajset_ros.bag.errors import BagError
from trajset_ros.bag.reader import BagContents
from trajset_ros.bag.scene_topics import (
    CUSTOM_FOCAL_TRACK_ID,
    CUSTOM_LOG_ID,
    CUSTOM_SCENARIO_ID,
    TOPIC_FOCAL,
    TOPIC_MAP,
    TOPIC_SCENARIO,
)
from trajset_ros.core.stamps import ns_to_s

SUMMARY_ONLY_NOTE = "summary only: chunks not read, CRCs not checked (--verify reads every chunk)"
VERIFIED_NOTE = "every chunk read, CRCs and message counts checked"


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


TypeProblem = Callable[[BagContents, str], "str | None"]
"""Why a topic of a bag cannot be replayed, else None (``ros/bag/installed.type_problem``)."""


def describe(bag: BagContents, type_problem: TypeProblem, verified: bool = False) -> dict[str, Any]:
    """JSON-ready description of a bag (``verified``: every chunk was read).

    Args:
        bag: the opened bag.
        type_problem: decides each topic's ``playable`` (the ROS side knows the installed
            message classes; this layer does not import them).
        verified: every chunk was read.
    """
    return {
        "path": str(bag.path),
        "kind": "scene" if is_scene_bag(bag) else "recording",
        "scene": scene_summary(bag),
        "verified": verified,
        "library": bag.library,
        "messages": bag.message_count,
        "start_ns": bag.start_ns,
        "end_ns": bag.end_ns,
        "duration_s": ns_to_s(bag.duration_ns),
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
