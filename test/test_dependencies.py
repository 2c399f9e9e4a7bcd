"""The pinned dependencies import, av2's modules used here among them, and torch is absent."""

from __future__ import annotations

import importlib
import importlib.util

import pytest

AV2_MODULES = [
    "av2.map.map_api",
    "av2.map.lane_segment",
    "av2.geometry.interpolate",
    "av2.datasets.motion_forecasting.scenario_serialization",
    "av2.datasets.motion_forecasting.data_schema",
    "av2.datasets.motion_forecasting.eval.metrics",
    "av2.utils.io",
]


@pytest.mark.parametrize("module", AV2_MODULES)
def test_av2_module_imports(module: str) -> None:
    importlib.import_module(module)


def test_torch_is_not_installed() -> None:
    assert importlib.util.find_spec("torch") is None


@pytest.mark.parametrize(
    "module",
    [
        "rclpy",
        "std_msgs.msg",
        "nav_msgs.msg",
        "sensor_msgs.msg",
        "visualization_msgs.msg",
        "diagnostic_msgs.msg",
        "numba",
        "networkx",
        "shapely",
        "mcap",
        "mcap_ros2",
        "rosbags",
    ],
)
def test_runtime_module_imports(module: str) -> None:
    importlib.import_module(module)


def test_core_imports_no_ros() -> None:
    """Every module but the ROS shell (``trajset_ros.ros.*``) is ROS-free."""
    import subprocess
    import sys

    code = """
import pkgutil, importlib, sys, trajset_ros
shell = ("trajset_ros.ros",)
mods = [m.name for m in pkgutil.walk_packages(trajset_ros.__path__, "trajset_ros.")]
core = [m for m in mods if not m.startswith(shell) and not m.endswith(".__main__")]
for m in core:
    importlib.import_module(m)
bad = sorted(m for m in sys.modules if m.split(".")[0] in ("rclpy", "std_msgs", "nav_msgs"))
print(len(core), "core modules; ROS modules imported:", bad)
sys.exit(1 if bad or not core else 0)
"""
    proc = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
