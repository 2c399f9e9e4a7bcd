"""The three test kinds, one per test: ``unit``, ``ros`` and ``e2e`` (a pytest plugin).

- ``e2e``: the modules in :data:`E2E_MODULES`, which run the programs a user runs (``trajset``
  sub-commands, ``trajset_node``, ``trajset demo``) as processes end to end, or build real
  sets: minutes, not seconds;
- ``ros``: a test that needs rclpy: it uses the ``ros`` / ``ros_context`` fixtures, or its
  module imports a ROS package or ``trajset_ros.ros`` (message conversion included);
- ``unit``: everything else: in-process, ROS-free, fast (``pytest -m unit`` runs in under a
  minute).

A test or module may set one of the three itself (``pytestmark = pytest.mark.e2e``); a test
with more than one is a usage error. Loaded by ``-p support.markers`` (pyproject.toml), which
also registers the markers, so ``--strict-markers`` refuses a misspelt one.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path
from typing import Final

import pytest

KINDS: Final[tuple[str, ...]] = ("unit", "ros", "e2e")
DESCRIPTIONS: Final[dict[str, str]] = {
    "unit": "in-process, ROS-free and fast (pytest -m unit: under a minute)",
    "ros": "needs rclpy (a context, a node, or ROS message types)",
    "e2e": "runs the user's programs end to end (trajset, trajset_node, the demo)",
}
E2E_MODULES: Final[frozenset[str]] = frozenset(
    {
        "test_builder",
        "test_build_cache_files",
        "test_build_safety",
        "test_classify_cli",
        "test_cli_av2",
        "test_demo",
        "test_evaluate",
        "test_figure2",
        "test_provenance",
        "test_prune_real_windows",
        "test_seed_pairing",
        "test_synth",
    }
)
"""Test modules that drive the package's programs or build real sets (by measured time)."""
ROS_FIXTURES: Final[frozenset[str]] = frozenset({"ros", "ros_context"})


def is_ros_package(name: str) -> bool:
    """A ROS 2 package by its name: rclpy, an interface package (``*_msgs``, ``*_interfaces``),
    rosidl, launch or ament tooling."""
    return (
        name == "rclpy"
        or name.endswith(("_msgs", "_interfaces"))
        or name.startswith(("rosidl_", "launch", "ament_"))
    )


@functools.cache
def imports_ros(path: Path) -> bool:
    """Whether a test module imports a ROS package or the ROS shell (any import, parsed)."""
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        for name in names:
            parts = name.split(".")
            if is_ros_package(parts[0]) or parts[:2] in (
                ["trajset_ros", "ros"],
                ["trajset_ros", "node"],
                ["trajset_ros", "apps"],  # the programs above the ROS shell (rclpy when run)
            ):
                return True
    return False


def kind_of(item: pytest.Item) -> str:
    """The kind of a test that sets none itself (module docstring)."""
    path = Path(str(item.fspath))
    if path.stem in E2E_MODULES:
        return "e2e"
    if ROS_FIXTURES & set(getattr(item, "fixturenames", ())) or imports_ros(path):
        return "ros"
    return "unit"


def pytest_configure(config: pytest.Config) -> None:
    """Register the three markers."""
    for kind in KINDS:
        config.addinivalue_line("markers", f"{kind}: {DESCRIPTIONS[kind]}")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Give every test exactly one kind."""
    for item in items:
        own = [k for k in KINDS if item.get_closest_marker(k) is not None]
        if len(own) > 1:
            raise pytest.UsageError(f"{item.nodeid}: more than one of {KINDS}: {own}")
        if not own:
            item.add_marker(getattr(pytest.mark, kind_of(item)))
