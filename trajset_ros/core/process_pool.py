"""The package's one process pool: independent tasks over local workers or a Dask cluster.

Workers run one numba thread each (the pool is the parallelism) and die with their parent
(``PR_SET_PDEATHSIG``). The start method is ``fork`` unless this process has started numba's
OpenMP layer, whose forked children abort; then a fork server that preloads the caller's
modules starts the workers. At most ``4 x workers`` tasks are in flight, so results stream
and memory stays flat.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Final, TypeVar

from trajset_ros.core.errors import TrajsetError

T = TypeVar("T")
R = TypeVar("R")

IN_FLIGHT_PER_WORKER: Final[int] = 4


class PoolError(TrajsetError):
    """The pool cannot start (for example, a Dask scheduler that cannot be reached)."""


def default_workers() -> int:
    """The worker count for ``workers=0``: every core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def _numba_threads_started() -> bool:
    """Whether this process has started numba's parallel threading layer."""
    mod = sys.modules.get("numba.np.ufunc.parallel")
    return bool(getattr(mod, "_is_initialized", False)) if mod is not None else False


def worker_init() -> None:
    """Pool worker start-up: one numba thread each, and die with the parent.

    The pool is the parallelism (numba's own threads would oversubscribe the cores), and a
    killed parent must leave no stray workers.
    """
    if "numba" in sys.modules:  # forked from a parent that imported it
        with contextlib.suppress(ValueError):
            sys.modules["numba"].set_num_threads(1)
    else:  # read by numba when the task imports it; starting its threads here costs ~1 s
        os.environ["NUMBA_NUM_THREADS"] = "1"
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            libc = ctypes.CDLL("libc.so.6", use_errno=True)
            libc.prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
        except OSError:
            pass
    if os.getppid() == 1:  # the parent died before prctl took effect
        os._exit(1)


class TaskRunner:
    """Runs independent tasks and yields ``(index, result)`` as they finish.

    ``workers <= 1`` and no scheduler runs the tasks in this process, in order. Use it as a
    context manager: the pool starts on enter and is shut down (pending tasks cancelled) on
    exit.

    Args:
        workers: local worker processes (0 = every core).
        scheduler: Dask distributed scheduler address (needs ``distributed``), or None.
        preload: modules the fork server imports before it forks workers.
    """

    def __init__(
        self, workers: int, scheduler: str | None = None, preload: Sequence[str] = ()
    ) -> None:
        self.workers = default_workers() if workers == 0 else workers
        self.scheduler = scheduler
        self.preload = tuple(preload)
        self._pool: ProcessPoolExecutor | None = None
        self._client: Any = None

    def __enter__(self) -> TaskRunner:
        if self.scheduler:
            try:
                from distributed import Client
            except ImportError as exc:
                raise PoolError(
                    f"scheduler {self.scheduler}: needs the 'distributed' package (pip install "
                    "dask distributed); without a scheduler the work runs on the local process pool"
                ) from exc
            try:
                self._client = Client(self.scheduler, timeout=30)  # type: ignore[no-untyped-call]
            except OSError as exc:
                raise PoolError(f"scheduler {self.scheduler}: cannot connect: {exc}") from exc
        elif self.workers > 1:
            import multiprocessing as mp

            ctx: Any
            if not sys.platform.startswith("linux"):
                ctx = mp.get_context("spawn")
            elif not _numba_threads_started():
                ctx = mp.get_context("fork")
            else:
                ctx = mp.get_context("forkserver")
                ctx.set_forkserver_preload(["numpy", *self.preload])
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=ctx, initializer=worker_init
            )
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        if self._client is not None:
            self._client.close()

    def run(self, fn: Callable[[T], R], tasks: Iterable[tuple[int, T]]) -> Iterator[tuple[int, R]]:
        """Yield ``(index, fn(arg))`` for each ``(index, arg)``, in completion order."""
        if self._client is not None:
            from distributed import as_completed

            futs = {self._client.submit(fn, arg, pure=False): idx for idx, arg in tasks}
            for fut in as_completed(list(futs)):  # type: ignore[no-untyped-call]
                yield futs[fut], fut.result()
            return
        if self._pool is None:
            for idx, arg in tasks:
                yield idx, fn(arg)
            return
        pending: dict[Future[R], int] = {}
        it = iter(tasks)
        limit = IN_FLIGHT_PER_WORKER * self.workers
        exhausted = False
        while True:
            while not exhausted and len(pending) < limit:
                try:
                    idx, arg = next(it)
                except StopIteration:
                    exhausted = True
                    break
                pending[self._pool.submit(fn, arg)] = idx
            if not pending:
                return
            done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            for fut in done:
                idx = pending.pop(fut)
                yield idx, fut.result()

    def map_ordered(self, fn: Callable[[T], R], args: Sequence[T]) -> list[R]:
        """``[fn(a) for a in args]``, computed on the pool, in the order of ``args``."""
        out: list[Any] = [None] * len(args)
        for idx, res in self.run(fn, enumerate(args)):
            out[idx] = res
        return out
