"""One home per rule (docs/architecture.md): re-implementations found mechanically.

Each test parses every module of the package (and of bench/ where the rule reaches the benches)
and fails on a second home of a rule that can be recognised from the code alone.
"""

from __future__ import annotations

import ast
import functools
from collections.abc import Iterator
from pathlib import Path

import pytest

from trajset_ros.argoverse.focal import SKIP_REASONS

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "trajset_ros"
BENCH = REPO / "bench"


def _modules(*roots: Path) -> list[Path]:
    return sorted(p for root in roots for p in root.rglob("*.py"))


def _rel(path: Path) -> str:
    return str(path.relative_to(REPO))


@functools.cache
def _nodes(path: Path) -> tuple[ast.AST, ...]:
    """Every node of a module (parsed once per run)."""
    return tuple(ast.walk(ast.parse(path.read_text(), filename=str(path))))


def _calls(path: Path) -> Iterator[ast.Call]:
    for node in _nodes(path):
        if isinstance(node, ast.Call):
            yield node


def _dotted(node: ast.AST) -> str:
    """``np.percentile`` for the call target ``np.percentile`` (empty when not a name chain)."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return f"{head}.{node.attr}" if head else ""
    return ""


def _offenders(paths: list[Path], bad: object) -> list[str]:
    out = []
    for path in paths:
        for call in _calls(path):
            if bad(call):  # type: ignore[operator]
                out.append(f"{_rel(path)}:{call.lineno}")
    return out


def test_no_bare_value_error_beside_the_trajset_error_tree() -> None:
    """Every error raised on purpose derives from TrajsetError (core/errors.py)."""
    bad = []
    for path in _modules(PACKAGE):
        for node in _nodes(path):
            if isinstance(node, ast.Raise) and node.exc is not None:
                target = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
                if _dotted(target) == "ValueError":
                    bad.append(f"{_rel(path)}:{node.lineno}")
    assert not bad, bad


PERCENTILES = {"np.percentile", "np.nanpercentile", "np.quantile", "np.nanquantile"}


def test_percentiles_have_one_home() -> None:
    """Latency summaries, bootstrap intervals and quantiles: core/summary.py only."""
    home = PACKAGE / "core" / "summary.py"
    paths = [p for p in _modules(PACKAGE, BENCH) if p != home]
    bad = _offenders(paths, lambda c: _dotted(c.func) in PERCENTILES)
    assert not bad, bad
    assert _offenders([home], lambda c: _dotted(c.func) in PERCENTILES)  # the check can match


def _is_protocol_print(call: ast.Call) -> bool:
    """``print(json.dumps(...))`` or ``print(orjson.dumps(...).decode())``."""
    if _dotted(call.func) != "print" or len(call.args) != 1:
        return False
    arg = call.args[0]
    if isinstance(arg, ast.Call) and _dotted(arg.func) == "json.dumps":
        return True
    return (
        isinstance(arg, ast.Call)
        and isinstance(arg.func, ast.Attribute)
        and arg.func.attr == "decode"
        and isinstance(arg.func.value, ast.Call)
        and _dotted(arg.func.value.func) == "orjson.dumps"
    )


def test_the_bench_protocol_line_has_one_writer() -> None:
    """Bench scripts end with bench/_figures.print_figures; none hand-writes the JSON line."""
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location("bench_record", BENCH / "record.py")
    assert spec is not None and spec.loader is not None
    record = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(BENCH))  # record.py imports its bench/ helpers
    try:
        spec.loader.exec_module(record)
    finally:
        sys.path.remove(str(BENCH))
    NOT_BENCHES, bench_names = record.NOT_BENCHES, record.bench_names
    home = BENCH / "_figures.py"
    scripts = [BENCH / f"{n}.py" for n in bench_names()]
    assert len(scripts) >= 18 and "compare_builds" in NOT_BENCHES
    # compare_builds prints an indented report of two builds, not a bench's figures
    others = [p for p in _modules(BENCH) if p != home and p.stem not in NOT_BENCHES]
    bad = _offenders(others, _is_protocol_print)
    assert not bad, bad
    silent = [
        _rel(p)
        for p in scripts
        if not _offenders([p], lambda c: _dotted(c.func) == "print_figures")
    ]
    assert not silent, f"bench scripts without the protocol line: {silent}"


def test_bench_docs_sections_have_one_writer() -> None:
    """A generated docs section is replaced by bench/_doc_section.replace_section only."""
    home = BENCH / "_doc_section.py"

    def splits_on_a_marker(call: ast.Call) -> bool:
        return (
            isinstance(call.func, ast.Attribute)
            and call.func.attr in ("split", "partition", "index", "find")
            and bool(call.args)
            and any(
                isinstance(n, ast.Name) and ("BEGIN" in n.id or "END" in n.id)
                for n in ast.walk(call.args[0])
            )
        )

    bad = _offenders([p for p in _modules(BENCH) if p != home], splits_on_a_marker)
    assert not bad, bad


# ros/bag/writer.py keeps its own rename until the bag layer moves (issue 25 part A).
RENAME_ALLOWED = {PACKAGE / "core" / "atomic_io.py", PACKAGE / "ros" / "bag" / "writer.py"}


def _is_rename(call: ast.Call) -> bool:
    """``os.replace`` / ``os.rename``, or a one-argument ``.replace`` / ``.rename`` (a Path's:
    ``str.replace`` takes two, ``dataclasses.replace`` takes keywords)."""
    if _dotted(call.func) in ("os.replace", "os.rename"):
        return True
    return (
        isinstance(call.func, ast.Attribute)
        and call.func.attr in ("replace", "rename")
        and len(call.args) == 1
        and not call.keywords
        and _dotted(call.func.value) != "dataclasses"
    )


def test_atomic_writes_have_one_home() -> None:
    """Temp file and rename: core/atomic_io.py (``atomic_write_bytes``, ``atomic_output``)."""
    paths = [p for p in _modules(PACKAGE) if p not in RENAME_ALLOWED]
    bad = _offenders(paths, _is_rename)
    assert not bad, bad
    assert _offenders([PACKAGE / "core" / "atomic_io.py"], _is_rename)  # the check can match


def _unescaped_glob(call: ast.Call) -> bool:
    """A glob pattern built from a variable without ``glob.escape`` (constants are patterns)."""
    if not (
        (isinstance(call.func, ast.Attribute) and call.func.attr in ("glob", "rglob", "iglob"))
        and call.args
        and isinstance(call.args[0], ast.JoinedStr)
    ):
        return False
    for part in call.args[0].values:
        if isinstance(part, ast.FormattedValue):
            v = part.value
            if isinstance(v, ast.Name) and v.id.isupper():  # a pattern constant (SET_SUFFIX)
                continue
            if not (isinstance(v, ast.Call) and _dotted(v.func) == "glob.escape"):
                return True
    return False


def test_glob_patterns_escape_their_names_with_glob_escape() -> None:
    bad = _offenders(_modules(PACKAGE), _unescaped_glob)
    assert not bad, bad
    names = {n.name for p in _modules(PACKAGE) for n in _nodes(p) if isinstance(n, ast.FunctionDef)}
    assert not [n for n in names if "glob_escape" in n]


def test_av2_skip_reasons_are_named_not_restated() -> None:
    """The scan's skip reasons are argoverse/focal.py's constants; no module restates their text."""
    home = PACKAGE / "argoverse" / "focal.py"
    # map_limits' problem kind "no_drivable_area" is the map check's vocabulary (scan.py maps
    # it onto the skip reason), not a restated reason
    allowed = {home, PACKAGE / "argoverse" / "map_limits.py"}
    reasons = set(SKIP_REASONS)
    bad = []
    for path in _modules(PACKAGE):
        if path in allowed:
            continue
        for node in _nodes(path):
            if isinstance(node, ast.Constant) and node.value in reasons:
                bad.append(f"{_rel(path)}:{node.lineno}: {node.value!r}")
    assert not bad, bad


SPEED_BINNERS = {"np.histogram", "np.digitize", "np.searchsorted"}


def test_speed_bins_come_from_the_cluster_scheme() -> None:
    """Speeds are binned by ``ClusterScheme.speed_bin`` (sets/clusters.py) only."""
    home = PACKAGE / "sets" / "clusters.py"

    def bins_speeds(call: ast.Call) -> bool:
        if _dotted(call.func) not in SPEED_BINNERS:
            return False
        names = {_dotted(n) for a in call.args for n in ast.walk(a)}
        return any("SPEED_EDGES" in n or "speed_edges" in n for n in names)

    bad = _offenders([p for p in _modules(PACKAGE, BENCH) if p != home], bins_speeds)
    assert not bad, bad
    assert _offenders([home], bins_speeds)  # the check can match


@pytest.mark.parametrize(
    "bad",
    [
        [[[0.0, 0.0]] * 59],  # 59 steps
        [[[0.0, 0.0, 0.0]] * 60],  # three coordinates
        [],  # empty
        [[[float("nan"), 0.0]] * 60],  # not finite
        [[[1e300, 0.0]] * 60],  # not finite in float32
    ],
)
def test_set_artifacts_check_trajectories_by_the_validation_rule(bad: list) -> None:  # type: ignore[type-arg]
    """``sets.artifacts.validate_trajectories`` refuses what ``core.validation`` refuses, with
    its message (one rule, one wording)."""
    import numpy as np

    from trajset_ros.core.validation import TrajectoryArrayError, check_trajectories
    from trajset_ros.sets.artifacts import validate_trajectories

    arr = np.array(bad, dtype=np.float64).reshape((-1, *np.shape(bad)[1:])) if bad else bad
    with pytest.raises(TrajectoryArrayError) as ours:
        validate_trajectories(arr, "t")
    with pytest.raises(TrajectoryArrayError) as rule:
        check_trajectories("t", arr, num_steps=60, dtype=np.float32)
    assert str(ours.value) == str(rule.value)
