from __future__ import annotations

from trajset_ros.core.resources import config_path, msg_defs_dir, share_dir


def test_resources_resolve() -> None:
    assert (share_dir() / "package.xml").is_file()
    assert config_path().is_file()
    assert msg_defs_dir().is_dir()


def test_resources_resolve_through_the_ament_index(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    # The layout colcon installs: an ament resource marker and share/<pkg>/...
    (tmp_path / "share/ament_index/resource_index/packages").mkdir(parents=True)
    (tmp_path / "share/ament_index/resource_index/packages/trajset_ros").touch()
    (tmp_path / "share/trajset_ros/config").mkdir(parents=True)
    (tmp_path / "share/trajset_ros/package.xml").write_text("<package/>")
    (tmp_path / "share/trajset_ros/config/trajset_node.yaml").write_text("/**: {}\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    assert share_dir() == tmp_path / "share/trajset_ros"
    assert config_path() == tmp_path / "share/trajset_ros/config/trajset_node.yaml"
