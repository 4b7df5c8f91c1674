"""Workers import the analyses before their first job (a Dask worker plug-in).

A worker process that imports the solvers and the plug-ins at its first job makes that job
wait for the imports: seconds, ten and more on a loaded machine. That was the first job of a
fresh cluster and the first one on a worker restarted after a cancel that did not yield (a
long poll of a 0.5 s job took 11.8 s). The engine registers :class:`WarmPlugin` with the
scheduler when it starts (:meth:`backend.jobs.engine.Engine.start`): the workers connected run
it at once (the engine waits for those imports), and a worker that joins later (restarted,
added) starts them when it registers.

(A ``--preload`` module was tried first: a worker restarted twice under it did not come back,
its nanny closed instead.)
"""
from __future__ import annotations

import threading
from typing import Optional

from distributed.diagnostics.plugin import WorkerPlugin


def warm(modules: list[str]) -> list[str]:
    """Import what :func:`backend.jobs.task.execute_job` needs; returns the analysis kinds."""
    from solvers import run as srun
    kinds = srun.load_plugins(modules)
    import solvers.config  # noqa: F401
    import solvers.results  # noqa: F401

    from . import task  # noqa: F401  (and the store: SQLAlchemy, the database driver)
    return kinds


_THREAD: Optional[threading.Thread] = None


def wait_warm(timeout: float = 300.0) -> bool:
    """Until this worker's imports (started by :class:`WarmPlugin`) are done; True if they are."""
    t = _THREAD
    if t is not None:
        t.join(timeout)
    return t is None or not t.is_alive()


class WarmPlugin(WorkerPlugin):
    """:func:`warm` on every worker, those that join later included, in a thread of its own.

    Not in ``setup`` itself: a worker registering after a restart runs its plug-ins before it
    handles the scheduler's messages, so imports there kept it out of work for their whole
    length (a fan-out sweep right after a restart ran all its parts on the other worker). In a
    thread the worker takes tasks at once; a task that needs a module being imported waits for
    that import only (Python's import lock), and the task imports in the same order as
    :func:`warm`, so the two threads never wait on each other's locks. The engine waits for the
    imports of the workers connected at its start (:func:`wait_warm`)."""

    name = "trackvib-warm"

    def __init__(self, modules: list[str]):
        self.modules = list(modules)

    def setup(self, worker) -> None:
        global _THREAD
        if _THREAD is None:
            _THREAD = threading.Thread(target=self._run, daemon=True, name="trackvib-warm")
            _THREAD.start()

    def _run(self) -> None:
        try:
            warm(self.modules)
        except Exception:  # a plug-in that does not import: the job that needs it says why
            import logging
            logging.getLogger("trackvib.warm").exception("importing the analyses in advance")
