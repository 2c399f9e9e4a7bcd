"""core: atomic writes (mode, no temp left behind) and the process pool."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from trajset_ros.core.atomic_io import atomic_write_bytes, write_json_atomic
from trajset_ros.core.errors import TrajsetError
from trajset_ros.core.process_pool import PoolError, TaskRunner


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_atomic_write_applies_umask(tmp_path: Path, umask: int) -> None:
    old = os.umask(umask)
    try:
        p = tmp_path / "sub" / "x.bin"
        atomic_write_bytes(p, b"abc")
    finally:
        os.umask(old)
    assert p.read_bytes() == b"abc"
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask
    assert [q.name for q in p.parent.iterdir()] == ["x.bin"]


def test_atomic_write_failure_leaves_old_file(tmp_path: Path) -> None:
    p = tmp_path / "doc.json"
    write_json_atomic(p, {"a": 1})
    with pytest.raises(TypeError):
        write_json_atomic(p, {"a": object()})
    assert p.read_text() == '{\n  "a": 1\n}\n'
    assert sorted(q.name for q in tmp_path.iterdir()) == ["doc.json"]


def _square(x: int) -> int:
    return x * x


def _numba_threads(_: int) -> int:
    import numba

    return int(numba.get_num_threads())


@pytest.mark.parametrize("workers", [1, 2])
def test_task_runner_results(workers: int) -> None:
    with TaskRunner(workers) as runner:
        assert runner.map_ordered(_square, list(range(20))) == [i * i for i in range(20)]
        got = dict(runner.run(_square, [(i, i) for i in range(7)]))
    assert got == {i: i * i for i in range(7)}


@pytest.mark.parametrize("parent_has_numba", [False, True])
def test_task_runner_workers_run_one_numba_thread(parent_has_numba: bool) -> None:
    if parent_has_numba:
        import numba  # noqa: F401
    with TaskRunner(2) as runner:
        assert set(runner.map_ordered(_numba_threads, [0, 1, 2, 3])) == {1}


def test_pool_error_is_a_trajset_error() -> None:
    assert issubclass(PoolError, TrajsetError)
    assert issubclass(TrajsetError, ValueError)
