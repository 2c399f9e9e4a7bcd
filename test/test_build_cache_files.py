"""Only regular files are read or replaced in a build cache (issue 27 item 5).

A FIFO in place of a cached file hung ``trajset build`` forever; a folder in its place failed
every rerun. Now either is removed from the cache with one log line naming it, and the build
recomputes and ends with the same artifacts. A damaged cached file is recomputed with its log
line. ``signal.alarm`` turns a regression (a hang) into a failure.
"""

from __future__ import annotations

import os
import shutil
import signal
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from trajset_ros.build.builder import build
from trajset_ros.build.cache import CACHE_DIR_NAME, load_npz, read_checked_json
from trajset_ros.build.config import BuildConfig
from trajset_ros.cli import main as cli
from trajset_ros.sets.clusters import ClusterScheme


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("synth")
    assert cli.main(["synth", str(root), "--scenes", "12", "--seed", "5"]) == 0
    return root


def _config(data: Path, out: Path) -> BuildConfig:
    return BuildConfig(
        data_root=data,
        out=out,
        sizes=(3,),
        samplers=("random",),
        taus=(0.2,),
        dac_scenes=2,
        workers=1,
        chunk_size=8,
        progress=False,
        clusters=ClusterScheme.paper(),
    )


@pytest.fixture(scope="module")
def reference(data: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ref")
    build(_config(data, out))
    return out


@pytest.fixture
def no_hang() -> Iterator[None]:
    def fail(*_: Any) -> None:
        raise TimeoutError("the build hangs")

    old = signal.signal(signal.SIGALRM, fail)
    signal.alarm(120)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _stage(out: Path, stage: str) -> Path:
    (d,) = [p for p in (out / CACHE_DIR_NAME / stage).iterdir() if p.is_dir()]
    return d


def _fifo(p: Path) -> None:
    p.unlink()
    os.mkfifo(p)


def _folder(p: Path) -> None:
    p.unlink()
    (p / "inside").mkdir(parents=True)


def _sets(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(out.glob("*.npz"))}


@pytest.mark.parametrize(
    ("stage", "name", "replace", "kind"),
    [
        ("scan", "counts.json", _fifo, "a FIFO"),
        ("scan", "tfull_all.npy", _folder, "a folder"),
        ("scan", "done.json", _fifo, "a FIFO"),
        ("sample", "all-random-k3.npz", _fifo, "a FIFO"),
        ("sample", "all-random-k3.npz", _folder, "a folder"),
    ],
)
def test_something_else_in_a_cache_files_place_is_removed_and_recomputed(
    data: Path,
    reference: Path,
    tmp_path: Path,
    capsys: Any,
    no_hang: None,
    stage: str,
    name: str,
    replace: Callable[[Path], None],
    kind: str,
) -> None:
    out = tmp_path / "sets"
    shutil.copytree(reference, out)
    victim = _stage(out, stage) / name
    replace(victim)
    build(_config(data, out))
    err = capsys.readouterr().err
    assert f"{victim}: {kind} in place of a cached file: removed, recomputed" in err
    assert victim.is_file()
    assert _sets(out) == _sets(reference)


def test_damaged_cached_files_are_recomputed_with_a_log_line(tmp_path: Path, capsys: Any) -> None:
    bad_npz = tmp_path / "x.npz"
    bad_npz.write_bytes(b"PK\x03\x04 garbage")
    assert load_npz(bad_npz) is None
    bad_json = tmp_path / "y.json"
    bad_json.write_text("{not json")
    assert read_checked_json(bad_json) is None
    err = capsys.readouterr().err
    assert f"{bad_npz}: cached file unreadable" in err and "recomputed" in err
    assert f"{bad_json}: cached file unreadable" in err
    assert load_npz(tmp_path / "missing.npz") is None  # a missing file: silent
    assert capsys.readouterr().err == ""
