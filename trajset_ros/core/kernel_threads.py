"""Split a row-parallel kernel over a few threads (the node's DAC and message-filling passes).

The kernels are numba functions compiled with ``nogil=True``: each chunk of rows runs on its
own core while the calling thread runs the first chunk itself. On the 2-core machine the node
targets this nearly halves the DAC pass of a 5,000-anchor set (bench/node_latency.py).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor, ThreadPoolExecutor
from typing import Final, TypeVar

from trajset_ros.core.errors import ArgumentError

T = TypeVar("T")

MIN_ROWS_PER_CHUNK: Final[int] = 256  # below this a thread hand-off costs more than it saves


def kernel_pool(threads: int) -> ThreadPoolExecutor | None:
    """Helper threads for ``threads``-way splits (None for 1: the calling thread alone).

    Args:
        threads: total threads per split, the calling thread included (>= 1).

    Returns:
        A pool of ``threads - 1`` workers, or None.

    Raises:
        ValueError: ``threads`` < 1.
    """
    if threads < 1:
        raise ArgumentError("threads", f"expected >= 1, got {threads}")
    if threads == 1:
        return None
    return ThreadPoolExecutor(max_workers=threads - 1, thread_name_prefix="trajset_kernel")


def run_split(pool: Executor | None, parts: int, n: int, fn: Callable[[int, int], T]) -> list[T]:
    """``fn(lo, hi)`` over consecutive chunks of ``range(n)``, in chunk order.

    The first chunk runs on the calling thread, the others on ``pool``; with no pool, one part,
    or fewer than ``MIN_ROWS_PER_CHUNK`` rows per chunk, one call ``fn(0, n)``.

    Args:
        pool: helper threads (from :func:`kernel_pool`), or None.
        parts: number of chunks wanted.
        n: number of rows.
        fn: the kernel over rows ``[lo, hi)``; it should release the GIL.

    Returns:
        The chunks' results, first chunk first.
    """
    parts = max(1, min(parts, n // MIN_ROWS_PER_CHUNK))
    if pool is None or parts == 1:
        return [fn(0, n)]
    bounds = [n * k // parts for k in range(parts + 1)]
    futures = [pool.submit(fn, bounds[k], bounds[k + 1]) for k in range(1, parts)]
    first = fn(bounds[0], bounds[1])
    return [first, *(f.result() for f in futures)]
