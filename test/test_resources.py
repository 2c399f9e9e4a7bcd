from __future__ import annotations

from pathlib import Path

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


def test_the_index_lookup_agrees_with_ament_index_python(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    # The core reads the ament index files itself (no ROS import); ament's own reader agrees.
    from ament_index_python.packages import get_package_share_directory

    for sub in ("a", "b"):
        (tmp_path / sub / "share/ament_index/resource_index/packages").mkdir(parents=True)
        (tmp_path / sub / "share/trajset_ros").mkdir(parents=True)
        (tmp_path / sub / "share/trajset_ros/package.xml").write_text("<package/>")
    (tmp_path / "b/share/ament_index/resource_index/packages/trajset_ros").touch()
    (tmp_path / "a/share/ament_index/resource_index/packages/trajset_ros").touch()
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{tmp_path / 'b'}:{tmp_path / 'a'}")
    assert share_dir() == Path(get_package_share_directory("trajset_ros"))
    assert share_dir() == tmp_path / "b/share/trajset_ros"
