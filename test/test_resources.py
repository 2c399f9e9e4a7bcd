from __future__ import annotations

from trajset_ros.resources import config_path, msg_defs_dir, share_dir


def test_resources_resolve() -> None:
    assert (share_dir() / "package.xml").is_file()
    assert config_path().is_file()
    assert msg_defs_dir().is_dir()
