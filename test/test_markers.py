"""The test kinds plugin (test/support/markers.py): configured, current, and deciding right."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from support.markers import E2E_MODULES, KINDS, imports_ros, is_ros_package

TEST_DIR = Path(__file__).resolve().parent


def test_the_plugin_is_loaded_with_strict_markers() -> None:
    doc = tomllib.loads((TEST_DIR.parent / "pyproject.toml").read_text())
    ini = doc["tool"]["pytest"]["ini_options"]
    assert "test" in ini["pythonpath"]
    assert "-p support.markers" in ini["addopts"] and "--strict-markers" in ini["addopts"]


def test_every_e2e_module_exists() -> None:
    """A renamed or deleted module must leave the list (else its tests fall back to a guess)."""
    missing = sorted(m for m in E2E_MODULES if not (TEST_DIR / f"{m}.py").is_file())
    assert not missing, missing


def test_ros_packages_are_known_by_name() -> None:
    ros = ["rclpy", "std_msgs", "trajset_msgs", "rcl_interfaces", "launch_ros", "rosidl_runtime_py"]
    assert all(map(is_ros_package, ros))
    assert not any(map(is_ros_package, ["numpy", "mcap_ros2", "rosbags", "trajset_ros", "av2"]))


def test_ros_modules_are_found_from_their_imports() -> None:
    assert imports_ros(TEST_DIR / "test_node.py")  # rclpy, the node
    assert imports_ros(TEST_DIR / "test_anchor_msgs.py")  # ROS message types only
    assert not imports_ros(TEST_DIR / "test_core.py")
    assert not imports_ros(Path(__file__))


def test_this_test_has_exactly_one_kind(request: pytest.FixtureRequest) -> None:
    """Every test carries exactly one kind (here: unit, by default)."""
    own = [k for k in KINDS if request.node.get_closest_marker(k) is not None]
    assert own == ["unit"]
