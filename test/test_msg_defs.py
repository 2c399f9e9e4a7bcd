"""rosbag2's ros2msg texts of every written type, built from the installed packages."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from trajset_ros.bag.msg_defs import (
    PROJECT_TYPES,
    SEPARATOR,
    MessageDefinitionError,
    find_msg_file,
    full_definition,
    project_definition,
    share_roots,
    type_hash,
)


@pytest.mark.parametrize("type_name", PROJECT_TYPES)
def test_definition_is_rosbag2s_concatenation_of_installed_files(type_name: str) -> None:
    text = project_definition(type_name)
    # The root text is the installed .msg file verbatim, then "====\nMSG: pkg/Type" blocks.
    root = find_msg_file(type_name).read_text(encoding="utf-8")
    assert text.startswith(root)
    blocks = text[len(root) :].split(f"\n{SEPARATOR}\n")[1:]
    for block in blocks:
        header, body = block.split("\n", 1)
        m = re.fullmatch(r"MSG: (\w+)/(\w+)", header)
        assert m is not None, header
        dep_file = next(
            r / m.group(1) / "msg" / f"{m.group(2)}.msg"
            for r in share_roots()
            if (r / m.group(1) / "msg" / f"{m.group(2)}.msg").is_file()
        )
        assert body.startswith(dep_file.read_text(encoding="utf-8"))


@pytest.mark.parametrize("type_name", PROJECT_TYPES)
def test_rosbags_parses_definition_and_hash_matches_rosidl(type_name: str) -> None:
    """rosbags (independent) parses our text and computes the RIHS01 hash rosidl installed."""
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(full_definition(type_name), type_name))
    assert store.hash_rihs01(type_name) == type_hash(type_name)
    assert type_hash(type_name).startswith("RIHS01_")


def test_no_checked_in_copies_remain() -> None:
    folder = Path(__file__).resolve().parents[1] / "msg_defs"
    assert not list(folder.glob("*.msg"))


def test_anchor_set_is_recordable(tmp_path: Path) -> None:
    """A bag with a trajset_msgs/AnchorSet topic: the installed schema, rosbags decodes it."""
    from rclpy.serialization import serialize_message
    from rosbags.highlevel import AnyReader
    from trajset_msgs.msg import AnchorSet  # type: ignore[import-not-found,unused-ignore]

    from trajset_ros.bag.metadata import TopicSpec
    from trajset_ros.bag.reader import open_bag
    from trajset_ros.bag.writer import BagWriter
    from trajset_ros.ros.bag.installed import check_playable

    msg = AnchorSet()
    msg.track_id = "track-7"
    path = tmp_path / "anchors.mcap"
    with BagWriter(path) as writer:
        writer.add_topic(TopicSpec("/trajset/anchor_set", "trajset_msgs/msg/AnchorSet"))
        writer.write("/trajset/anchor_set", 1_000, serialize_message(msg))
    bag = open_bag(path)
    check_playable(bag)
    assert bag.topics["/trajset/anchor_set"].type_hash == type_hash("trajset_msgs/msg/AnchorSet")
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        ((conn, _, raw),) = list(reader.messages())
        assert reader.deserialize(raw, conn.msgtype).track_id == "track-7"


def test_unknown_type_names_its_search_path() -> None:
    with pytest.raises(MessageDefinitionError, match=r"no \.msg file for 'foo_msgs/msg/Bar'"):
        full_definition("foo_msgs/msg/Bar")


def test_anchor_set_dac_mode_constants_are_the_rule_s_modes() -> None:
    from trajset_msgs.msg import AnchorSet

    from trajset_ros.dac import modes

    names = [n for n in dir(modes) if n.startswith("DAC_MODE_")]
    assert {getattr(AnchorSet, n) for n in names} == set(modes.DAC_MODES)
