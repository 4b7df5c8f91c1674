"""What runs on a Dask worker: one job, start to end, reporting to the database.

``execute_job`` claims the row (``running``, attempts + 1), starts a heartbeat thread that
writes progress at most once per ``heartbeat_interval`` and reads the cancel flag, runs the
analysis through :mod:`solvers.run` (fanning out sub-runs over the cluster with
``worker_client`` + ``client.map`` when the analysis splits), writes the result files under
``<data dir>/results/<job id>/`` and records the outcome with a conditional update, so a
task that was superseded (re-dispatched, interrupted) writes nothing.
"""
from __future__ import annotations

import functools
import json
import logging
import os
import socket
import threading
import time
import traceback
from pathlib import Path
from typing import Any, Optional

from solvers.cooperative import StopRun

from .store import Store

log = logging.getLogger("trackvib.task")


class Cancelled(StopRun):
    """Raised from the progress callback when the user cancelled the job."""


class Superseded(StopRun):
    """Raised when the database no longer assigns this task to the job."""


class WrongDatabase(RuntimeError):
    """The worker's database is not the API's (its ``TRACKVIB_DB_URL`` differs): the job is
    not in it, or it has no job table. Not transient: the engine fails the job at once with
    this message instead of re-queuing it (it never reached a claim, so no attempt counted
    and the job went round the queue forever)."""


#: In a worker process of the embedded pool engine (:mod:`backend.jobs.pool`): its address,
#: cancel channel and fan-out (``None`` on a Dask worker or in a direct call).
LOCAL = None


def _worker_address() -> str:
    if LOCAL is not None:
        return LOCAL.address
    try:
        from distributed import get_worker
        return get_worker().address
    except Exception:  # not on a Dask worker (direct call)
        return f"pid-{os.getpid()}"


def _event(name: str):
    if LOCAL is not None:
        return LOCAL.event(name)
    try:
        from distributed import Event, get_worker
        get_worker()
        return Event(name)
    except Exception:  # not in a Dask worker (ValueError) or no scheduler to hold the event: no cancel channel, the job still runs
        return None


class _Beats:
    """One heartbeat thread per worker process for every job it runs (:class:`_Monitor`).

    A thread per job cost two thread hand-overs before the job could start (``Thread.start``
    waits until the new thread runs) and a wake-up at its end; on the loaded 2-core machine
    each of them waited for a core (10-15 ms each in a profile at load 20). This thread
    starts once, beats each registered job when its interval is due (the first beat one
    interval after the job's start, as before) and sleeps until the next one is due (1 s when
    there is none); registering or removing a job wakes it only when the job is due sooner
    than it would wake anyway."""

    IDLE = 1.0

    def __init__(self):
        self._lock = threading.Lock()
        self._due: dict["_Monitor", float] = {}
        self._wake = threading.Event()
        self._next_wake = 0.0  # when the thread will look next (monotonic clock)
        self._thread: Optional[threading.Thread] = None

    def add(self, mon: "_Monitor") -> None:
        due = time.monotonic() + mon.interval
        with self._lock:
            self._due[mon] = due
            if self._thread is None or not self._thread.is_alive():
                self._next_wake = due
                self._thread = threading.Thread(target=self._loop, daemon=True, name="heartbeats")
                self._thread.start()
                return
            wake = due < self._next_wake
        if wake:
            self._wake.set()

    def remove(self, mon: "_Monitor") -> None:
        with self._lock:
            self._due.pop(mon, None)

    def _loop(self) -> None:
        while True:
            now = time.monotonic()
            with self._lock:
                due = [m for m, t in self._due.items() if t <= now]
                for m in due:
                    self._due[m] = now + m.interval
            for m in due:
                m.beat()
            with self._lock:
                now = time.monotonic()
                self._next_wake = min(self._due.values(), default=now + self.IDLE)
                self._wake.clear()
                delay = max(0.0, self._next_wake - now)
            self._wake.wait(delay)


_BEATS = _Beats()


class _Monitor:
    """The heartbeat (the worker's one heartbeat thread, :class:`_Beats`) and the progress
    callback handed to the solver."""

    def __init__(self, store: Store, job_id: str, key: str, interval: float):
        self.store, self.job_id, self.key, self.interval = store, job_id, key, interval
        self.fraction: Optional[float] = 0.0
        self.message: Optional[str] = "running"
        self.cancelled = False
        self.lost = False
        self._event = _event(f"cancel-{job_id}")
        # the claim has just read the cancel flag: the first look at the Event (a round trip
        # to the scheduler) can wait its 0.5 s like every later one, off the job's start
        self._event_checked = time.monotonic()
        _BEATS.add(self)

    def beat(self) -> None:
        try:
            ours, cancel = self.store.beat(self.job_id, self.key, self.fraction, self.message)
        except Exception:  # database briefly unavailable: try again next beat
            return
        self.lost = self.lost or not ours
        self.cancelled = self.cancelled or cancel

    def check(self) -> None:
        if self.lost:
            raise Superseded(self.job_id)
        if not self.cancelled and self._event is not None and time.monotonic() - self._event_checked > 0.5:
            self._event_checked = time.monotonic()
            try:
                self.cancelled = bool(self._event.is_set())
            except Exception:  # the scheduler is unreachable for a moment: a cancel is seen at the next check
                log.debug("cancel check of job %s failed", self.job_id, exc_info=True)
        if self.cancelled:
            raise Cancelled(self.job_id)

    def progress(self, fraction: float, message: str = "") -> None:
        """The solver's ``progress(fraction, message)``; raises to cancel."""
        try:
            self.fraction = float(fraction)
        except (TypeError, ValueError):
            pass
        self.message = str(message)
        self.check()

    def stop(self) -> None:
        _BEATS.remove(self)


def _part_progress(job_id: str):
    """Progress callback of a fan-out sub-run: only checks for cancellation."""
    ev = _event(f"cancel-{job_id}")
    last = [0.0]

    def cb(fraction: float, message: str = "") -> None:
        if ev is not None and time.monotonic() - last[0] > 0.5:
            last[0] = time.monotonic()
            if ev.is_set():
                raise Cancelled(job_id)
    return cb


def run_part_task(part: Any, job_id: str, modules: list[str], checkpoint: Optional[str] = None):
    """One fan-out sub-run on a worker; a Result is also saved as a checkpoint."""
    from solvers import run as srun
    srun.load_plugins(modules)  # entry points and TRACKVIB_ANALYSIS_MODULES
    from solvers.results import Result
    if checkpoint and (Path(checkpoint) / "manifest.json").is_file():
        return Result.load(checkpoint)
    from solvers.cooperative import checking
    cb = _part_progress(job_id)
    with checking(lambda: cb(0.0, "")):  # loops reached without the callback check too
        out = srun.run_part(part, cb)
    if checkpoint and isinstance(out, Result):
        out.save(checkpoint)
    return out


def _run_fanout(scenario, parts: list, job_id: str, key: str, modules: list[str], res_dir: Path, mon: _Monitor):
    if LOCAL is not None:  # the pool engine hands the parts to its idle workers
        return LOCAL.fanout(scenario, parts, job_id, key, modules, res_dir, mon)
    from distributed import as_completed, worker_client
    from solvers import run as srun
    n = len(parts)
    results: list = [None] * n
    with worker_client() as client:  # secedes: the coordinator does not hold a compute thread
        futs = client.map(run_part_task, parts, [job_id] * n, [modules] * n,
                          [str(res_dir / "parts" / f"{i:05d}") for i in range(n)],
                          key=[f"run-{key[4:]}-{i}" for i in range(n)], pure=False)
        index = {f.key: i for i, f in enumerate(futs)}
        done = 0
        try:
            for fut in as_completed(futs):
                results[index[fut.key]] = fut.result()
                done += 1
                mon.progress(done / n * 0.99, f"{done} of {n} runs done")
        except BaseException:
            client.cancel(futs)
            raise
    mon.progress(0.99, "merging")
    return srun.merge(scenario, results)


def clean_temp_files(res_dir: Path) -> int:
    """Remove the temporary files a killed attempt left under ``res_dir`` (its own and its
    parts'): a write is a temporary name renamed when complete, so a leftover one is never
    part of a result. Returns the number removed."""
    from solvers.results import Result
    n = 0
    if not res_dir.is_dir():
        return 0
    for pattern in Result.TEMP_PATTERNS + (".validation.json.tmp",):
        for f in res_dir.rglob(pattern):
            try:
                f.unlink()
                n += 1
            except OSError:
                pass
    return n


@functools.lru_cache(maxsize=8)
def _store(env_url: Optional[str], data_dir: str) -> Store:
    """The store of this worker process (one per database, kept for the next jobs)."""
    from ..core.settings import Settings
    return Store(Settings(data_dir=data_dir).database_url, create=False)


def worker_store(data_dir: str) -> Store:
    """The database this worker opens, from its own settings: ``TRACKVIB_DB_URL`` in its
    environment (embedded mode: set by the API on the LocalCluster's nannies; scale-out: the
    worker's container), else the SQLite file in the jobs' data dir. The URL (it may carry
    a password) never travels in a task's arguments, which the Dask scheduler holds."""
    return _store(os.environ.get("TRACKVIB_DB_URL"), data_dir)


def execute_job(job_id: str, key: str, cfg: dict, max_attempts: int = 3) -> str:
    """Run job ``job_id`` under engine key ``key``; returns the final state (or 'skipped').

    ``cfg`` is :meth:`Settings.worker_config`: plain and free of secrets."""
    from solvers import run as srun
    srun.load_plugins(cfg.get("modules", []))  # before the scenario is read: a plug-in adds its kind
    store = worker_store(cfg["data_dir"])
    where = _worker_address()
    try:
        job = store.claim(job_id, key, where, os.getpid(), max_attempts)
    except Exception:
        if not _has_job_table(store):  # an empty or foreign database, not a passing error
            raise WrongDatabase(f"worker {where}: its database ({_masked(store.url)}) has no job table, so it is "
                                "not the API's database: give the worker the API's TRACKVIB_DB_URL") from None
        raise
    if job is None:
        if store.get(job_id, light=True) is None:  # not superseded: this is another database
            raise WrongDatabase(f"job {job_id} is not in this worker's database ({_masked(store.url)}; worker "
                                f"{where}), so it is not the API's database: give the worker the API's TRACKVIB_DB_URL")
        return "skipped"
    mon = _Monitor(store, job_id, key, float(cfg.get("heartbeat_interval", 1.0)))
    data_dir = Path(cfg["data_dir"])
    rel = f"results/{job_id}"
    res_dir = data_dir / rel
    clean_temp_files(res_dir)  # left by an attempt whose worker was killed
    from solvers.cooperative import checking
    try:
        try:
            with checking(mon.check):  # solver loops reached without a callback still see a cancel
                state = _execute(store, job, job_id, key, cfg, mon, res_dir, rel)
        except Cancelled:
            store.finish(job_id, key, "cancelled", "cancelled by the user")
            state = "cancelled"
        except Superseded:
            return "skipped"
        except Exception as exc:  # the analysis failed: record why, honestly
            tb = traceback.format_exc(limit=8)
            store.finish(job_id, key, "failed", f"{type(exc).__name__}: {exc}"[:500],
                         error=f"{type(exc).__name__}: {exc}\n{tb}")
            state = "failed"
        if state != "skipped":
            notify_end(cfg, job_id)
        return state
    finally:
        mon.stop()


def notify_end(cfg: dict, job_id: str) -> None:
    """The outcome is committed: tell the API's waiters at once (a datagram to the loopback
    port in ``cfg["notify"]``, embedded mode only; :meth:`backend.jobs.engine.Notifier.listen`).
    Best effort: without it they learn of the end through Dask a few hand-overs later."""
    addr = cfg.get("notify")
    if not addr:
        return
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(job_id.encode("ascii", "replace")[:64], (str(addr[0]), int(addr[1])))
    except OSError:  # no such port any more (the API restarted): Dask's news still comes
        log.debug("end notification of job %s", job_id, exc_info=True)


def _execute(store: Store, job, job_id: str, key: str, cfg: dict, mon: _Monitor, res_dir: Path, rel: str) -> str:
    if job.kind == "validation":
        from solvers.validation import all_cases, run_case
        cases = all_cases()
        ids = json.loads(job.scenario_json or "{}").get("cases") or list(cases)
        rows = []
        for i, cid in enumerate(ids):
            mon.progress(i / len(ids), f"case {cid} ({i + 1} of {len(ids)})")
            rows.append(run_case(cases[cid]))
        res_dir.mkdir(parents=True, exist_ok=True)
        tmp = res_dir / ".validation.json.tmp"
        tmp.write_text(json.dumps(rows, default=_jsonable))
        os.replace(tmp, res_dir / "validation.json")
        n_pass = sum(1 for r in rows if r.get("passed"))
        ok = store.finish(job_id, key, "succeeded", f"{n_pass} of {len(rows)} cases passed",
                          metrics={"cases [-]": len(rows), "passed [-]": n_pass}, result_dir=rel)
        return "succeeded" if ok else "skipped"
    from solvers import run as srun
    from solvers.config import Scenario
    scenario = Scenario.model_validate_json(job.scenario_json)
    mon.progress(0.0, "starting")
    parts = srun.split(scenario)
    if parts:
        result = _run_fanout(scenario, parts, job_id, key, cfg.get("modules", []), res_dir, mon)
    else:
        result = srun.run(scenario, mon.progress)
    mon.check()
    result.save(res_dir)
    ok = store.finish(job_id, key, "succeeded", "done", metrics=dict(result.metrics), result_dir=rel)
    return "succeeded" if ok else "skipped"


def _has_job_table(store: Store) -> bool:
    """Whether the store's database has the job table (True when that cannot be told)."""
    from sqlalchemy import inspect
    try:
        return inspect(store.engine).has_table("jobs")
    except Exception:  # the database is unreachable: a passing error, re-queued as before
        return True


def _masked(url: str) -> str:
    """``url`` without its password (for messages)."""
    from sqlalchemy.engine import make_url
    try:
        return make_url(url).render_as_string(hide_password=True)
    except Exception:  # an unparsable URL: show its scheme only, never the rest (it may hold a password)
        return url.split("://", 1)[0] + "://..."


def _jsonable(x):
    try:
        return float(x)
    except (TypeError, ValueError, OverflowError):  # not a number: its text
        return str(x)
