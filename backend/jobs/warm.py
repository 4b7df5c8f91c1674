"""Workers import the analyses before their first job (a Dask worker plug-in).

A worker process that imports the solvers and the plug-ins at its first job makes that job
wait for the imports: seconds, ten and more on a loaded machine. That was the first job of a
fresh cluster and the first one on a worker restarted after a cancel that did not yield (a
long poll of a 0.5 s job took 11.8 s). The engine registers :class:`WarmPlugin` with the
scheduler when it starts (:meth:`backend.jobs.engine.Engine.start`): the workers connected run
it at once, and a worker that joins later (restarted, added) runs it while it registers, before
``restart_workers`` reports it back.

(A ``--preload`` module was tried first: a worker restarted twice under it did not come back,
its nanny closed instead.)
"""
from __future__ import annotations

from distributed.diagnostics.plugin import WorkerPlugin


def warm(modules: list[str]) -> list[str]:
    """Import what :func:`backend.jobs.task.execute_job` needs; returns the analysis kinds."""
    from solvers import run as srun
    kinds = srun.load_plugins(modules)
    import solvers.config  # noqa: F401
    import solvers.results  # noqa: F401

    from . import task  # noqa: F401  (and the store: SQLAlchemy, the database driver)
    return kinds


class WarmPlugin(WorkerPlugin):
    """:func:`warm` on every worker, those that join later included."""

    name = "trackvib-warm"

    def __init__(self, modules: list[str]):
        self.modules = list(modules)

    def setup(self, worker) -> None:
        warm(self.modules)
