"""Packaging: package.xml declares every import; the launch file and its paths are installed."""

from __future__ import annotations

import ast
import os
import runpy
import sys
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import pytest
from conftest import REPO_ROOT

from trajset_ros.ros.params import PARAMS

PACKAGE = "trajset_ros"
LAUNCH = REPO_ROOT / "launch" / "trajset_node.launch.py"
# Import name -> the package.xml key that provides it (rosdep key, or "pip:" for pip only).
PYTHON_KEYS = {
    "numpy": "python3-numpy",
    "numba": "python3-numba",
    "networkx": "python3-networkx",
    "shapely": "python3-shapely",
    "scipy": "python3-scipy",
    "sklearn": "python3-sklearn",
    "yaml": "python3-yaml",
    "pandas": "python3-pandas",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "psutil": "python3-psutil",
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    "orjson": "python3-orjson",
    "PIL": "python3-pil",
    "setuptools": "python3-setuptools",
}


def _package_xml() -> tuple[dict[str, set[str]], set[str]]:
    root = ElementTree.parse(REPO_ROOT / "package.xml").getroot()
    deps: dict[str, set[str]] = {}
    for el in root:
        if isinstance(el.tag, str) and el.tag.endswith("depend") and el.text:
            deps.setdefault(el.tag, set()).add(el.text.strip())
    text = (REPO_ROOT / "package.xml").read_text()
    pip = {w for line in text.splitlines() if "pip:" in line for w in line.split("pip:")[1].split()}
    return deps, pip


def _third_party_imports(folder: Path, skip: tuple[str, ...] = ()) -> set[str]:
    stdlib = set(sys.stdlib_module_names)
    out: set[str] = set()
    for path in folder.rglob("*.py"):
        if any(part in skip for part in path.relative_to(folder).parts):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            out |= {n.split(".")[0] for n in names}
    return {n for n in out if n not in stdlib and n not in ("__future__", PACKAGE)}


@pytest.mark.parametrize(
    ("folder", "kinds"),
    [
        # the installed package, test/support/ included (tests and benches share it)
        (REPO_ROOT / PACKAGE, ("exec_depend",)),
        (REPO_ROOT / "launch", ("exec_depend",)),
        (REPO_ROOT / "test", ("exec_depend", "test_depend", "buildtool_depend")),
    ],
)
def test_package_xml_declares_every_import(folder: Path, kinds: tuple[str, ...]) -> None:
    deps, pip = _package_xml()
    declared = set().union(*(deps.get(k, set()) for k in kinds)) | pip
    local = {p.stem for p in (REPO_ROOT / "test").glob("*.py")} | {"conftest", "support"}
    missing = sorted(
        name
        for name in _third_party_imports(folder) - local
        if PYTHON_KEYS.get(name, name) not in declared
    )
    assert not missing, f"package.xml does not declare: {missing}"


def test_package_xml_declares_nothing_unused_and_scopes_it() -> None:
    """Every exec_depend is imported by the package or the launch file, every test_depend by
    the tests; none is both."""
    deps, _ = _package_xml()
    keys = {v: k for k, v in PYTHON_KEYS.items()}
    shipped = _third_party_imports(REPO_ROOT / PACKAGE) | _third_party_imports(REPO_ROOT / "launch")
    tests = _third_party_imports(REPO_ROOT / "test") | shipped
    runtime_only: set[str] = set()
    unused = sorted(d for d in deps["exec_depend"] - runtime_only if keys.get(d, d) not in shipped)
    assert not unused, f"exec_depend not imported by trajset_ros or launch/: {unused}"
    stale = sorted(d for d in deps["test_depend"] if keys.get(d, d) not in tests)
    assert not stale, f"test_depend not imported by the tests: {stale}"
    assert not deps["test_depend"] & deps["exec_depend"] - {"ament_index_python"}


def test_the_wheel_carries_no_test_code_and_no_dev_dependency(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Fixtures live in test/support/: setup.py's packages hold none, the package imports neither
    them nor a dev-only dependency (hypothesis, pytest)."""
    packages = _setup_kwargs(monkeypatch)["packages"]
    assert packages and all(p == PACKAGE or p.startswith(PACKAGE + ".") for p in packages)
    assert not [p for p in packages if "testing" in p.split(".") or "support" in p.split(".")]
    shipped = _third_party_imports(REPO_ROOT / PACKAGE)
    assert not shipped & {"hypothesis", "pytest", "support"}, sorted(shipped)
    assert (REPO_ROOT / "test" / "support" / "fuzz.py").is_file()


def _setup_kwargs(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    import setuptools

    got: dict[str, Any] = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kw: got.update(kw))
    monkeypatch.chdir(REPO_ROOT)
    runpy.run_path(str(REPO_ROOT / "setup.py"))
    return got


def test_launch_file_parses_and_names_installed_paths(monkeypatch: pytest.MonkeyPatch) -> None:
    tree = ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))  # launch is not on PyPI
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in funcs
    consts = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)}
    assert {PACKAGE, "trajset_node", "manifest_path", "params_file"} <= consts
    assert "manifest_path" in {p.name for p in PARAMS}
    # The share layout setup.py installs (path in share -> source file).
    kw = _setup_kwargs(monkeypatch)
    share = f"share/{PACKAGE}"
    installed = {
        f"{dest[len(share) + 1 :]}/{Path(src).name}": REPO_ROOT / src
        for dest, files in kw["data_files"]
        if dest.startswith(share + "/")
        for src in files
    }
    assert installed["launch/trajset_node.launch.py"] == LAUNCH
    config = next(
        n
        for n in ast.walk(tree)
        if isinstance(n, ast.Assign) and any(getattr(t, "id", "") == "CONFIG" for t in n.targets)
    )
    parts = [a.value for a in ast.walk(config.value) if isinstance(a, ast.Constant)]
    assert "/".join(parts) in installed and installed["/".join(parts)].is_file()
    scripts = {e.split("=")[0].strip() for e in kw["entry_points"]["console_scripts"]}
    assert "trajset_node" in scripts and kw["name"] == PACKAGE
    root = ElementTree.parse(REPO_ROOT / "package.xml").getroot()
    assert root.findtext("name") == PACKAGE


def test_the_venv_prefix_holds_the_package_as_ros_tools_look_it_up() -> None:
    """``make venv``: get_package_share_directory, the launch file's paths, lib/<pkg>/<exe>."""
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    share = Path(get_package_share_directory(PACKAGE))
    assert (share / "package.xml").read_text() == (REPO_ROOT / "package.xml").read_text()
    tree = ast.parse(LAUNCH.read_text())
    config = next(
        n
        for n in ast.walk(tree)
        if isinstance(n, ast.Assign) and any(getattr(t, "id", "") == "CONFIG" for t in n.targets)
    )
    parts = [a.value for a in ast.walk(config.value) if isinstance(a, ast.Constant)]
    assert (share / Path(*parts)).is_file()  # the launch file's default params_file
    assert (share / "launch" / LAUNCH.name).resolve() == LAUNCH.resolve()
    for exe in ("trajset_node", "trajset_lifecycle_node"):  # what launch_ros' Node(...) runs
        path = Path(get_package_prefix(PACKAGE)) / "lib" / PACKAGE / exe
        assert path.is_file() and os.access(path, os.X_OK), path
