"""The import layers of docs/architecture.md, as data: who owns what, who may import whom.

``LAYERS`` is the one home of the rule: ``test/test_layers.py`` checks every import against it
and ``bench/layer_table.py`` writes the "Layers" table of docs/architecture.md from it (a test
checks the page holds exactly that table). Test-only: never shipped in the wheel.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Final

ROOT: Final[Path] = Path(__file__).resolve().parents[1]
PACKAGE: Final[Path] = ROOT / "trajset_ros"
TABLE_BEGIN: Final[str] = "<!-- layers: begin (bench/layer_table.py writes this table) -->"
TABLE_END: Final[str] = "<!-- layers: end -->"


@dataclass(frozen=True)
class Layer:
    """One subpackage (or top-level module) of ``trajset_ros``.

    Attributes:
        name: the subpackage (``node``: the entry-point module ``trajset_ros/node.py``).
        owns: what it holds (the table's middle column).
        may_import: the layers it may import (itself always).
    """

    name: str
    owns: str
    may_import: tuple[str, ...]


BELOW_APPS: Final[tuple[str, ...]] = (
    *("core", "argoverse", "classify", "sets", "dac", "synth"),
    *("build", "report", "serve", "evaluate", "bag", "ros"),
)
"""Every library layer: what the programs of ``apps/`` may combine."""

LAYERS: Final[tuple[Layer, ...]] = (
    Layer(
        "core",
        (
            "constants (steps, scene types, clusters, the scene-type <-> cluster map), "
            "geometry (actor frame, quaternion -> yaw), array aliases, input validation, "
            "the exception root `TrajsetError`, atomic writes, the process pool "
            "`TaskRunner`, the thread split of row kernels, stamps (`stamps.py`), turns and "
            "maneuver keys (`turns.py`), resource lookup "
            "(the ament index read as files)"
        ),
        (),
    ),
    Layer(
        "argoverse",
        (
            "the vector map (parse, validate), scenario files and columns, the focal "
            "track, the one scan and skip policy (`scan.read_scenario`), the parquet "
            "writers, sensor-log loading, windows, map crops and conversion, the "
            "evaluation split of windows by track (`window_split.py`)"
        ),
        ("core",),
    ),
    Layer(
        "sets",
        (
            "LB.minADE / minFDE / miss rate, exact nearest search, de-duplication, the "
            "five samplers and the `kmeans` peer (`kmeans.py`), the sampler registry "
            "(`registry.py`: names, titles, tau, "
            "options, set sizes), set artifacts and the manifest, the cluster scheme "
            "(`clusters.py`: scene type x speed bin, parents, names), the record of the "
            "scenes a build used (`provenance.py`)"
        ),
        ("core",),
    ),
    Layer(
        "dac",
        (
            "the one DAC definition: the drivable-area raster, its exact boundary cells, "
            "the at-pose kernels (masks and outside-point counts), the placement "
            "arithmetic (`placement.py`), the drivable area grown by a margin "
            "(`margin.py`), the pruning rule with its `min_kept` fallback (`prune.py`)"
        ),
        ("core", "argoverse"),
    ),
    Layer(
        "classify",
        (
            "the lane graph (Algorithm 1 line 2), the classifier settings and presets "
            "(`settings.py`), Algorithm 1 (`scene_type.py`), the ground truth, the "
            "classifier evaluation, the maneuver key of the goal lanes (`maneuvers.py`)"
        ),
        ("core", "argoverse"),
    ),
    Layer(
        "synth",
        (
            "synthetic AV2 scenes: road networks, junctions, AV2-sized map crops, focal "
            "maneuvers, standing / queued / starting vehicles (`queueing.py`), agents, "
            "dataset writing, the realism features compared with real windows "
            "(`realism.py`)"
        ),
        ("core", "argoverse", "classify"),
    ),
    Layer(
        "build",
        (
            "the builder: its configuration (holding a `ClassifierSettings`), set specs "
            "and seeds, the stage cache, the four stages (scan, sample, evaluate, write) "
            "and the run"
        ),
        ("core", "argoverse", "classify", "sets", "dac"),
    ),
    Layer(
        "report",
        (
            "build records, the paper's Tables 1-4, Table 2 per state cluster "
            "(`cluster_tables.py`), one function per claim, figures, the report writer, "
            "scene pictures"
        ),
        ("core", "argoverse", "classify", "sets", "dac"),
    ),
    Layer(
        "serve",
        (
            "what the node does without ROS: validate a track state, classify it, pick its set "
            "by scene type and speed, place it, prune it; the answer loop "
            "(`answer_loop.py`: input queue, direct path, answering thread, their counts), "
            "live swaps, the map builder"
        ),
        ("core", "argoverse", "classify", "sets", "dac"),
    ),
    Layer(
        "evaluate",
        (
            "`trajset evaluate`: the served sets scored on scenes they never saw, with "
            "the baselines of the same run (SPEC 9); `trajset choose` (`choose.py`): the "
            "served sampler per cluster chosen on tuning windows"
        ),
        ("core", "argoverse", "classify", "sets", "dac", "serve"),
    ),
    Layer(
        "bag",
        (
            "the ROS-free rosbag2 layer: the MCAP writer and reader, chunk reading and "
            "flushing, the rosbag2 metadata and QoS YAML, message definition texts and "
            "RIHS01 hashes, the scene topics, `bag info`'s description"
        ),
        ("core",),
    ),
    Layer(
        "ros",
        (
            "the ROS shell: the node's wiring (`node.py`) and process (`node_process.py`), its "
            "parameters, diagnostics, QoS, topics, message conversion (`track_msgs.py`: "
            "Odometry <-> track state), the client (`client.py`), the one rclpy harness "
            "(`harness.py`), and `ros/bag/` (AV2 -> bag conversion, play, record, topic "
            "names, the installed-type checks)"
        ),
        ("core", "argoverse", "classify", "sets", "dac", "serve", "bag"),
    ),
    Layer(
        "apps",
        (
            "programs that combine layers: the demo pipeline (`demo_pipeline.py`, "
            "`trajset demo`), scene bags as evaluation scenes (`bag_scenes.py`), the "
            "evaluation through a live node (`replay_evaluation.py`, `trajset evaluate "
            "--through-node`)"
        ),
        BELOW_APPS,
    ),
    Layer(
        "cli",
        ("the `trajset` command: one module per sub-command group"),
        (*BELOW_APPS, "apps"),
    ),
    Layer(
        "node",
        (
            "the `trajset_node` entry point (`trajset_ros/node.py`): the process "
            "environment, then `ros/node_process.py`"
        ),
        ("ros",),
    ),
)
ALLOWED: Final[dict[str, frozenset[str]]] = {
    layer.name: frozenset(layer.may_import) for layer in LAYERS
}
BENCH_MAY_IMPORT: Final[frozenset[str]] = frozenset(ALLOWED) - {"cli", "node"}
"""``bench/``: the library, never the command line (a bench runs ``trajset`` as a process)."""

ROS_PACKAGES: Final[frozenset[str]] = frozenset(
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
        "launch",
        "launch_ros",
        "ament_index_python",
    }
)
ROS_LAYERS: Final[frozenset[str]] = frozenset({"ros", "apps", "cli"})
"""The layers that may import ROS packages (``ament_index_python``: ``ros`` alone)."""
AMENT_LAYERS: Final[frozenset[str]] = frozenset({"ros"})


def layer_of(path: Path) -> str:
    """The layer of a module of the package (its subpackage, or the top-level module's stem)."""
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _constant_strings(tree: ast.Module) -> dict[str, list[str]]:
    """Module-level names bound to a string or a tuple / list of strings."""
    out: dict[str, list[str]] = {}
    for node in tree.body:
        targets: list[ast.expr] = []
        value: ast.expr | None = None
        if isinstance(node, ast.Assign):
            targets, value = list(node.targets), node.value
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            targets, value = [node.target], node.value
        if value is None:
            continue
        items = value.elts if isinstance(value, (ast.Tuple, ast.List)) else [value]
        strings = [
            i.value for i in items if isinstance(i, ast.Constant) and isinstance(i.value, str)
        ]
        if len(strings) == len(items):
            for t in targets:
                if isinstance(t, ast.Name):
                    out[t.id] = strings
    return out


def _dynamic_target(call: ast.Call) -> ast.expr | None:
    """The module-name argument of ``importlib.import_module(x)`` / ``__import__(x)``."""
    f = call.func
    is_import = (isinstance(f, ast.Attribute) and f.attr == "import_module") or (
        isinstance(f, ast.Name) and f.id in ("import_module", "__import__")
    )
    return call.args[0] if is_import and call.args else None


_FILE_RE: Final[re.Pattern[str]] = re.compile(r"^trajset_ros/((?:[a-z_]+/)*[a-z_]+)\.py$")
"""A module named by its path (``trajset_ros/dac/reference.py``), as a string of its own:
what ``importlib.util.spec_from_file_location`` loads."""


def imports(path: Path) -> list[tuple[int, str]]:
    """Every module a file imports, with its line: statements (function-local ones too),
    ``importlib.import_module`` / ``__import__`` calls and module paths loaded by file. A call
    whose name is not a constant (nor a module-level constant) comes back as ``<dynamic>``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    consts = _constant_strings(tree)
    for loop in ast.walk(tree):  # ``for name in CONSTANT_NAMES: import_module(name)``
        if (
            isinstance(loop, ast.For)
            and isinstance(loop.target, ast.Name)
            and isinstance(loop.iter, ast.Name)
            and loop.iter.id in consts
        ):
            consts[loop.target.id] = consts[loop.iter.id]
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.extend((node.lineno, f"{node.module}.{a.name}") for a in node.names)
        elif (
            isinstance(node, ast.Constant)
            and isinstance(node.value, str)
            and (m := _FILE_RE.match(node.value))
        ):
            out.append((node.lineno, "trajset_ros." + m.group(1).replace("/", ".")))
        elif isinstance(node, ast.Call) and (arg := _dynamic_target(node)) is not None:
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                out.append((node.lineno, arg.value))
            elif isinstance(arg, ast.Name) and arg.id in consts:
                out.extend((node.lineno, name) for name in consts[arg.id])
            else:
                out.append((node.lineno, "<dynamic>"))
    return sorted(out)


def problems(layer: str, allowed: frozenset[str], path: Path) -> list[str]:
    """The imports of ``path`` that break the rule for ``layer`` (one line each)."""
    bad = []
    for line, name in imports(path):
        parts = name.split(".")
        if parts[0] == "trajset_ros" and len(parts) >= 2 and parts[1] != "__version__":
            if parts[1] not in allowed | {layer}:
                bad.append(f"line {line}: {name} ({layer} may import {sorted(allowed)})")
        elif parts[0] == "ament_index_python" and layer not in AMENT_LAYERS:
            bad.append(f"line {line}: {name} (only ros/ may use the ament index)")
        elif parts[0] in ROS_PACKAGES and layer not in ROS_LAYERS:
            bad.append(f"line {line}: {name} (only {sorted(ROS_LAYERS)} may import ROS)")
        elif name == "<dynamic>" and layer not in ROS_LAYERS:
            bad.append(f"line {line}: a computed module name ({layer} imports what it names)")
    return bad


def render_table() -> str:
    """The "Layers" table of docs/architecture.md (Markdown, one row per layer)."""
    lines = ["| layer | owns | may import |", "|---|---|---|"]
    for layer in LAYERS:
        name = "`trajset_ros/node.py`" if layer.name == "node" else f"`{layer.name}/`"
        deps = ", ".join(layer.may_import) if layer.may_import else "-"
        lines.append(f"| {name} | {layer.owns} | {deps} |")
    return "\n".join(lines) + "\n"
