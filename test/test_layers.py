"""The import layers of docs/architecture.md (``layer_rule.LAYERS``), checked on every import.

Every ``import`` in every module counts, function-local ones included, and so do
``importlib.import_module`` / ``__import__`` calls (parsed, not run). The benches are held to
the rule too (the library, never the command line), every ``trajset_ros`` module a bench or
test names must exist, and the table in docs/architecture.md must be the rule's rendering.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from layer_rule import (
    ALLOWED,
    BENCH_MAY_IMPORT,
    PACKAGE,
    ROOT,
    TABLE_BEGIN,
    TABLE_END,
    imports,
    layer_of,
    problems,
    render_table,
)

MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.name != "__init__.py" or p.parent != PACKAGE)
BENCHES = sorted((ROOT / "bench").glob("*.py"))
TESTS = sorted((ROOT / "test").rglob("*.py"))


def test_every_module_is_in_a_layer() -> None:
    layers = {layer_of(p) for p in MODULES}
    assert layers <= set(ALLOWED), sorted(layers - set(ALLOWED))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_module_respects_layers(path: Path) -> None:
    layer = layer_of(path)
    bad = problems(layer, ALLOWED[layer], path)
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("path", BENCHES, ids=lambda p: p.name)
def test_bench_respects_layers(path: Path) -> None:
    bad = [b for b in problems("bench", BENCH_MAY_IMPORT, path) if "ROS" not in b]
    assert not bad, "\n".join(bad)


def _exists(dotted: str) -> bool:
    """``a.b.c`` is a module of the checkout, or ``a.b`` is and ``c`` a name in it."""
    parts = dotted.split(".")
    for n in (len(parts), len(parts) - 1):
        base = ROOT.joinpath(*parts[:n])
        if n >= 1 and (base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()):
            return True
    return False


@pytest.mark.parametrize("path", MODULES + BENCHES + TESTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_named_modules_exist(path: Path) -> None:
    """An import of a moved or deleted module fails here, not when the line first runs."""
    missing = [
        f"line {line}: {name}"
        for line, name in imports(path)
        if name.startswith("trajset_ros.") and name != "trajset_ros.__version__"
        if not _exists(name)
    ]
    assert not missing, "\n".join(missing)


def test_rule_catches_a_dynamic_and_an_ament_import(tmp_path: Path) -> None:
    """The checker itself: importlib loads, file loads and the ament index are seen."""
    mod = tmp_path / "m.py"
    mod.write_text(
        "import importlib\n"
        "NAMES = ('trajset_ros.ros.node',)\n"
        "def f(n):\n"
        "    importlib.import_module('trajset_ros.cli.main')\n"
        "    for m in NAMES:\n"
        "        importlib.import_module(m)\n"
        "    importlib.import_module(n)\n"
        "    from ament_index_python.packages import get_package_prefix\n"
        "    p = Path(__file__).parents[1] / 'trajset_ros/ros/node.py'\n"
    )
    bad = problems("core", ALLOWED["core"], mod)
    lines = ["line 4", "line 6", "line 7", "line 8", "line 9"]
    assert [b.split(":")[0] for b in bad] == lines, bad
    assert "trajset_ros.ros.node" in bad[1] and "computed" in bad[2], bad


def test_architecture_table_is_the_rule() -> None:
    page = (ROOT / "docs" / "architecture.md").read_text()
    assert page.count(TABLE_BEGIN) == 1 and page.count(TABLE_END) == 1, "markers missing"
    table = page.split(TABLE_BEGIN)[1].split(TABLE_END)[0].strip("\n") + "\n"
    assert table == render_table(), "run: .venv/bin/python bench/layer_table.py"
