"""One home per rule (docs/architecture.md): re-implementations found mechanically.

Each test parses the package and the benches (and, where it says so, the tests) and fails on
a second home of a rule: an atomic write beside ``core/atomic_io``, a stamp split by hand, an
Odometry built or read outside ``ros/track_msgs``, an rclpy context or executor outside the
harness, a node command line typed out, a glob escaped by hand.
"""

from __future__ import annotations

import ast
import functools
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from layer_rule import PACKAGE, ROOT

SOURCES = sorted(PACKAGE.rglob("*.py")) + sorted((ROOT / "bench").glob("*.py"))
TESTS = sorted((ROOT / "test").rglob("*.py"))
NS_PER_S = 1_000_000_000


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


def _calls(tree: ast.AST) -> Iterator[tuple[ast.Call, str]]:
    """Every call with its dotted callee (``os.replace``, ``rclpy.init``, ``Odometry``)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            parts: list[str] = []
            f: ast.expr = node.func
            while isinstance(f, ast.Attribute):
                parts.append(f.attr)
                f = f.value
            if isinstance(f, ast.Name):
                parts.append(f.id)
            yield node, ".".join(reversed(parts))


@functools.cache
def _tree(path: Path) -> ast.Module:
    """A file's syntax tree, parsed once per run (the checks only read it)."""
    return ast.parse(path.read_text(), filename=str(path))


def _offenders(
    paths: list[Path], homes: set[str], found: Callable[[ast.AST], list[int]]
) -> list[str]:
    out = []
    for path in paths:
        if _rel(path) in homes:
            continue
        for line in found(_tree(path)):
            out.append(f"{_rel(path)}:{line}")
    return out


def _calls_to(*names: str) -> Callable[[ast.AST], list[int]]:
    return lambda tree: [c.lineno for c, name in _calls(tree) if name in names]


def test_atomic_writes_have_one_home() -> None:
    """Temp-and-rename lives in core/atomic_io.py (temp_file, move_into_place, rename)."""
    found = _calls_to("os.replace", "os.rename", "shutil.move", "tempfile.mkstemp")
    bad = _offenders(SOURCES, {"trajset_ros/core/atomic_io.py"}, found)
    assert not bad, bad


def _stamp_arithmetic(tree: ast.AST) -> list[int]:
    """``x * 1e9``, ``ns / 1_000_000_000``, ``divmod(ns, 10**9)`` and the like."""

    def is_ns(e: ast.expr) -> bool:
        if isinstance(e, ast.Constant) and isinstance(e.value, (int, float)):
            return e.value == NS_PER_S
        return (
            isinstance(e, ast.BinOp)
            and isinstance(e.op, ast.Pow)
            and ast.unparse(e).replace(" ", "") == "10**9"
        )

    lines = []
    for node in ast.walk(tree):
        if isinstance(node, ast.BinOp) and not isinstance(node.op, ast.Pow):
            if is_ns(node.left) or is_ns(node.right):
                lines.append(node.lineno)
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id == "divmod"
            and any(is_ns(a) for a in node.args)
        ):
            lines.append(node.lineno)
    return lines


def test_stamp_conversions_have_one_home() -> None:
    """Nanoseconds <-> (sec, nanosec) and seconds: core/stamps.py."""
    bad = _offenders(SOURCES, {"trajset_ros/core/stamps.py"}, _stamp_arithmetic)
    assert not bad, bad


def _odometry_by_hand(tree: ast.AST) -> list[int]:
    made = [c.lineno for c, name in _calls(tree) if name in ("Odometry", "nav_msgs.msg.Odometry")]
    read = [
        n.lineno
        for n in ast.walk(tree)
        if isinstance(n, ast.Attribute)
        and n.attr == "twist"
        and isinstance(n.value, ast.Attribute)
        and n.value.attr == "twist"
    ]
    return made + read


def test_odometry_state_has_one_home() -> None:
    """An Odometry is built (odometry_msg) and its twist read (track_query, track_state) in
    ros/track_msgs.py only."""
    bad = _offenders(SOURCES, {"trajset_ros/ros/track_msgs.py"}, _odometry_by_hand)
    assert not bad, bad


RCLPY_HOMES = {
    "trajset_ros/ros/harness.py",  # tests, benches, the demo, the replay evaluation
    "trajset_ros/ros/node_process.py",  # the trajset_node process
    "trajset_ros/cli/bag.py",  # the bag play / record processes (the user's DDS, as ros2 bag)
}


@pytest.mark.parametrize("what", ["init", "executor"])
def test_rclpy_context_and_executors_have_one_home(what: str) -> None:
    names = (
        ("rclpy.init", "Context")
        if what == "init"
        else ("SingleThreadedExecutor", "MultiThreadedExecutor")
    )
    bad = _offenders(SOURCES + TESTS, RCLPY_HOMES, _calls_to(*names))
    assert not bad, bad


def _node_argv(tree: ast.AST) -> list[int]:
    """A list or tuple holding both ``"trajset_ros.node"`` and ``"--ros-args"``."""
    lines = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.List, ast.Tuple)):
            consts = {e.value for e in node.elts if isinstance(e, ast.Constant)}
            if {"trajset_ros.node", "--ros-args"} <= consts:
                lines.append(node.lineno)
    return lines


def test_the_node_command_line_has_one_home() -> None:
    """Benches and tests start trajset_node through ros/client.node_command."""
    bad = _offenders(SOURCES + TESTS, {"trajset_ros/ros/client.py"}, _node_argv)
    assert not bad, bad


def test_glob_escaping_is_the_standard_librarys() -> None:
    def escapes(tree: ast.AST) -> list[int]:
        return [
            n.lineno
            for n in ast.walk(tree)
            if isinstance(n, ast.FunctionDef) and "glob_escape" in n.name
        ]

    bad = _offenders(SOURCES, set(), escapes)
    assert not bad, bad


def test_the_checks_see_what_they_look_for(tmp_path: Path) -> None:
    """Each finder catches its pattern (so the tests above can fail)."""
    src = (
        "import os\n"
        "os.replace('a', 'b')\n"
        "s = ns / 1e9\n"
        "a, b = divmod(ns, 10**9)\n"
        "m = Odometry()\n"
        "v = m.twist.twist.linear\n"
        "rclpy.init(context=Context())\n"
        "cmd = [sys.executable, '-m', 'trajset_ros.node', '--ros-args']\n"
    )
    tree = ast.parse(src)
    assert _calls_to("os.replace")(tree) == [2]
    assert _stamp_arithmetic(tree) == [3, 4]
    assert sorted(_odometry_by_hand(tree)) == [5, 6]
    assert sorted(_calls_to("rclpy.init", "Context")(tree)) == [7, 7]
    assert _node_argv(tree) == [8]
