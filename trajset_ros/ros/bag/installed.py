"""The bag checks that need the installed ROS message classes: importable type, matching hash.

A selected topic can be replayed only if an installed package provides its type (imported by
name through ``importlib``: a ROS import, so it lives on the ROS side) and that type's RIHS01
hash equals the one recorded. ``bag_info`` is ``trajset bag info``: the ROS-free description of
``bag/info.py`` with each topic's ``playable`` decided here.
"""

from __future__ import annotations

import importlib
from collections.abc import Collection
from pathlib import Path
from typing import Any

from trajset_ros.bag.errors import BagError
from trajset_ros.bag.info import check_scene_map, describe, is_scene_bag
from trajset_ros.bag.msg_defs import split_type_name, type_hash
from trajset_ros.bag.reader import BagContents, open_bag
from trajset_ros.bag.scene_topics import TOPIC_FOCAL, TOPIC_MAP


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
    return describe(bag, type_problem, verified=verify)
