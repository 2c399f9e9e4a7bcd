"""msg_defs/ holds rosbag2's ros2msg texts of every written type, as the installed packages."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from trajset_ros.core.resources import msg_defs_dir
from trajset_ros.ros.bag.msg_defs import (
    PROJECT_TYPES,
    SEPARATOR,
    file_name,
    find_msg_file,
    full_definition,
    main,
    share_roots,
    type_hash,
)


@pytest.mark.parametrize("type_name", PROJECT_TYPES)
def test_checked_in_definition_matches_installed_package(type_name: str) -> None:
    checked_in = (msg_defs_dir() / file_name(type_name)).read_text(encoding="utf-8")
    assert checked_in == full_definition(type_name)
    # The root text is the installed .msg file verbatim, then "====\nMSG: pkg/Type" blocks.
    root = find_msg_file(type_name).read_text(encoding="utf-8")
    assert checked_in.startswith(root)
    blocks = checked_in[len(root) :].split(f"\n{SEPARATOR}\n")[1:]
    for block in blocks:
        header, body = block.split("\n", 1)
        m = re.fullmatch(r"MSG: (\w+)/(\w+)", header)
        assert m is not None, header
        dep_file = next(r / m.group(1) / "msg" / f"{m.group(2)}.msg" for r in share_roots())
        assert body.startswith(dep_file.read_text(encoding="utf-8"))


@pytest.mark.parametrize("type_name", PROJECT_TYPES)
def test_rosbags_parses_definition_and_hash_matches_rosidl(type_name: str) -> None:
    """rosbags (independent) parses our text and computes the RIHS01 hash rosidl installed."""
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(full_definition(type_name), type_name))
    assert store.hash_rihs01(type_name) == type_hash(type_name)
    assert type_hash(type_name).startswith("RIHS01_")


def test_every_file_in_msg_defs_is_a_project_type() -> None:
    files = {p.name for p in Path(msg_defs_dir()).glob("*.msg")}
    assert files == {file_name(t) for t in PROJECT_TYPES}


def test_check_mode_reports_drift(tmp_path: Path) -> None:
    assert main(["--dir", str(msg_defs_dir())]) == 0
    assert main(["--write", "--dir", str(tmp_path)]) == 0
    (tmp_path / file_name("nav_msgs/msg/Odometry")).write_text("int32 x\n")
    assert main(["--dir", str(tmp_path)]) == 1
