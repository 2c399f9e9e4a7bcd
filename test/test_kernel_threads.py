"""Row-chunk splitting of the node's kernels over helper threads."""

from __future__ import annotations

import threading

import pytest

from trajset_ros.core.kernel_threads import MIN_ROWS_PER_CHUNK, kernel_pool, run_split


def test_chunks_cover_the_rows_in_order_and_use_the_helpers() -> None:
    pool = kernel_pool(3)
    assert pool is not None
    seen: list[tuple[int, int, str]] = []

    def fn(lo: int, hi: int) -> tuple[int, int]:
        seen.append((lo, hi, threading.current_thread().name))
        return lo, hi

    try:
        out = run_split(pool, 3, 10 * MIN_ROWS_PER_CHUNK, fn)
    finally:
        pool.shutdown()
    n = 10 * MIN_ROWS_PER_CHUNK
    assert out == [(0, n // 3), (n // 3, 2 * n // 3), (2 * n // 3, n)]
    names = {lo: name for lo, _, name in seen}
    assert names[0] == threading.current_thread().name  # the first chunk: the caller
    assert all(names[lo].startswith("trajset_kernel") for lo, _ in out[1:])


def test_small_inputs_and_no_pool_run_in_one_call() -> None:
    calls: list[tuple[int, int]] = []

    def fn(lo: int, hi: int) -> int:
        calls.append((lo, hi))
        return hi - lo

    assert kernel_pool(1) is None
    assert run_split(None, 4, 5000, fn) == [5000]
    pool = kernel_pool(2)
    try:
        assert run_split(pool, 2, MIN_ROWS_PER_CHUNK + 1, fn) == [MIN_ROWS_PER_CHUNK + 1]
        assert run_split(pool, 2, 0, fn) == [0]
    finally:
        assert pool is not None
        pool.shutdown()
    assert calls == [(0, 5000), (0, MIN_ROWS_PER_CHUNK + 1), (0, 0)]


def test_an_error_in_a_helper_chunk_reaches_the_caller() -> None:
    pool = kernel_pool(2)

    def fn(lo: int, hi: int) -> int:
        if lo > 0:
            raise RuntimeError(f"chunk {lo}:{hi} failed")
        return 0

    try:
        with pytest.raises(RuntimeError, match="chunk"):
            run_split(pool, 2, 4 * MIN_ROWS_PER_CHUNK, fn)
    finally:
        assert pool is not None
        pool.shutdown()


def test_bad_thread_count() -> None:
    with pytest.raises(ValueError, match="threads: expected >= 1"):
        kernel_pool(0)
