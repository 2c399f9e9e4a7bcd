"""The import layers of docs/architecture.md: each subpackage imports only the ones below it.

Every ``import`` in every module counts, function-local ones included (parsed, not run).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "trajset_ros"

# subpackage -> the subpackages it may import (itself always allowed). Keep in step with
# docs/architecture.md ("Layers").
ALLOWED: dict[str, frozenset[str]] = {
    "core": frozenset(),
    "argoverse": frozenset({"core"}),
    "sets": frozenset({"core"}),
    "dac": frozenset({"core", "argoverse"}),
    "classify": frozenset({"core", "argoverse"}),
    "synth": frozenset({"core", "argoverse", "classify"}),
    "build": frozenset({"core", "argoverse", "classify", "sets", "dac"}),
    "report": frozenset({"core", "argoverse", "classify", "sets", "dac"}),
    "serve": frozenset({"core", "argoverse", "classify", "sets", "dac"}),
    # fixtures shared by tests and benches: above everything but the command line
    "testing": frozenset(
        {"core", "argoverse", "classify", "sets", "dac", "synth", "serve", "evaluate", "ros"}
    ),
    "evaluate": frozenset({"core", "argoverse", "classify", "sets", "dac", "serve"}),
    "ros": frozenset(
        {
            "core",
            "argoverse",
            "classify",
            "sets",
            "dac",
            "synth",
            "build",
            "report",
            "serve",
            "evaluate",
        }
    ),
    "cli": frozenset(
        {
            "core",
            "argoverse",
            "classify",
            "sets",
            "dac",
            "synth",
            "build",
            "report",
            "serve",
            "ros",
            "evaluate",
        }
    ),
    "node": frozenset({"ros"}),  # the entry point trajset_ros/node.py
}
ROS_PACKAGES = frozenset(
    {
        "rclpy",
        "std_msgs",
        "nav_msgs",
        "sensor_msgs",
        "geometry_msgs",
        "visualization_msgs",
        "diagnostic_msgs",
        "builtin_interfaces",
        "rcl_interfaces",
        "rosidl_runtime_py",
        "trajset_msgs",
    }
)


def _layer(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.extend((node.lineno, f"{node.module}.{a.name}") for a in node.names)
    return out


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.name != "__init__.py" or p.parent != PACKAGE)


def test_every_module_is_in_a_layer() -> None:
    layers = {_layer(p) for p in MODULES}
    assert layers <= set(ALLOWED), sorted(layers - set(ALLOWED))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_module_respects_layers(path: Path) -> None:
    layer = _layer(path)
    allowed = ALLOWED[layer] | {layer}
    bad = []
    for line, name in _imports(path):
        parts = name.split(".")
        if parts[0] == "trajset_ros" and len(parts) >= 2 and parts[1] != "__version__":
            target = parts[1]
            if target not in allowed:
                bad.append(f"line {line}: {name} ({layer} may import {sorted(allowed)})")
        elif parts[0] in ROS_PACKAGES and layer not in ("ros", "cli"):
            bad.append(f"line {line}: {name} (only ros/ and cli/ may import ROS)")
    assert not bad, "\n".join(bad)
