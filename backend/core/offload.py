"""Heavy request work in separate processes, never on the API's event loop.

Parsing a large JSON body, validating a scenario with pydantic and reading an uploaded
file all hold the GIL while they run (the JSON and pydantic parsers are compiled code that
never lets go of it), so a thread would still stall every other request, the health probe
included. They run here instead, in ``TRACKVIB_REQUEST_WORKERS`` spawned processes, each
with an address-space limit (``TRACKVIB_REQUEST_MEMORY_LIMIT``, ``RLIMIT_AS``): a reader
that a crafted file talks into allocating gigabytes fails with MemoryError in its own
process, the API's memory stays flat.

A call that outlives ``TRACKVIB_REQUEST_TIMEOUT`` is refused and its processes are killed
and replaced (a process pool cannot stop one task); a process that dies (killed by the OS)
is replaced the same way. Either way the request gets a 4xx/5xx with the reason.
"""
from __future__ import annotations

import asyncio
import logging
import os
import threading
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable, Optional

from ..api.errors import RequestError

log = logging.getLogger("trackvib.offload")


def _init(memory_limit: int, modules: list[str]) -> None:
    """Start of a request process: one BLAS thread, the memory limit, the imports."""
    for v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[v] = "1"
    try:
        import resource
        resource.setrlimit(resource.RLIMIT_AS, (memory_limit, memory_limit))
    except (ImportError, ValueError, OSError):  # not on this platform: the element caps still hold
        pass
    from ..api.prepare import warm
    warm(modules)


def _ping() -> int:
    return os.getpid()


class Offload:
    """A small process pool for request work (see module docstring)."""

    def __init__(self, workers: int, memory_limit: int, timeout: float, modules: Optional[list[str]] = None):
        self.workers, self.memory_limit, self.timeout = workers, memory_limit, timeout
        self.modules = list(modules or [])
        self._pool: Optional[ProcessPoolExecutor] = None
        self._lock = threading.Lock()

    def _new_pool(self) -> ProcessPoolExecutor:
        import multiprocessing as mp
        return ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"),
                                   initializer=_init, initargs=(self.memory_limit, self.modules))

    def pool(self) -> ProcessPoolExecutor:
        with self._lock:
            if self._pool is None:
                self._pool = self._new_pool()
            return self._pool

    def start(self) -> None:
        """Start the processes now (their imports take a second or two), not at the first request."""
        pool = self.pool()
        for f in [pool.submit(_ping) for _ in range(self.workers)]:
            f.result(timeout=120)

    def pids(self) -> list[int]:
        p = self._pool
        return [] if p is None else [q.pid for q in list(getattr(p, "_processes", {}).values())]

    def _replace(self, broken: ProcessPoolExecutor) -> None:
        """Kill the processes of ``broken`` and start a fresh pool (if nobody did yet)."""
        with self._lock:
            if self._pool is not broken:
                return
            self._pool = None
        for proc in list(getattr(broken, "_processes", {}).values()):
            try:
                proc.kill()
            except Exception:  # already exited (ProcessLookupError) or never started: nothing to kill
                log.debug("killing request process %s", getattr(proc, "pid", "?"), exc_info=True)
        broken.shutdown(wait=False, cancel_futures=True)

    async def run(self, what: str, fn: Callable, *args: Any) -> Any:
        """``fn(*args)`` in a request process; ``what`` names the work in errors."""
        pool = self.pool()
        try:
            fut = pool.submit(fn, *args)
        except (BrokenProcessPool, RuntimeError):
            self._replace(pool)
            pool = self.pool()
            fut = pool.submit(fn, *args)
        try:
            return await asyncio.wait_for(asyncio.wrap_future(fut), self.timeout)
        except asyncio.TimeoutError:
            log.warning("%s took longer than %g s; request processes restarted", what, self.timeout)
            await asyncio.to_thread(self._replace, pool)
            raise RequestError(413, f"{what}: took longer than {self.timeout:g} s "
                                    "(TRACKVIB_REQUEST_TIMEOUT); send a smaller request") from None
        except BrokenProcessPool:
            await asyncio.to_thread(self._replace, pool)
            raise RequestError(503, f"{what}: the request process ended abnormally (out of memory, or "
                                    "restarted for another request that took too long); retry",
                               headers={"Retry-After": "2"}) from None

    def stop(self) -> None:
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is not None:
            for proc in list(getattr(pool, "_processes", {}).values()):
                try:
                    proc.kill()
                except Exception:  # already exited (ProcessLookupError) or never started: nothing to kill
                    log.debug("killing request process %s", getattr(proc, "pid", "?"), exc_info=True)
            pool.shutdown(wait=False, cancel_futures=True)
