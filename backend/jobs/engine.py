"""The job engine: a dispatcher and a reconciler around one Dask client.

Runs in one background thread of the API process with a synchronous Dask client; the
routes touch only the database, except that a submission dispatches from its own worker
thread with its admission (:meth:`Engine.admit`, under the same lock as a turn of the loop:
the job inserted already dispatched when it is the next to go and there is room; when the
loop is busy it is woken instead). Each loop:

1. dispatch: while fewer than ``concurrency`` jobs are in the engine, give the oldest
   queued job a deterministic key ``job-<id>-<n>`` and submit :func:`execute_job`;
2. collect: a future that ended in error (``KilledWorker``, lost scheduler) re-queues the
   job, or fails it after ``max_attempts`` starts, with the reason;
3. reconcile: a running job whose heartbeat is older than ``heartbeat_timeout``, or that
   the engine does not know (service restarted), is re-queued or failed the same way;
4. cancel: a flagged job gets its ``distributed.Event`` set (the progress callback raises);
   one that has not stopped after ``cancel_grace`` gets its worker restarted.

Embedded mode starts a ``LocalCluster`` on 127.0.0.1 (worker processes, one thread each,
dashboard on a free loopback port); with ``DASK_SCHEDULER_ADDRESS`` the same code uses that scheduler.
In embedded mode the API also listens on a loopback UDP port whose address travels in the
task's ``cfg``: the worker sends the job id there once the outcome is committed, and the
job's long-poll waiters wake at once (:meth:`Notifier.listen`; Dask's own news of the end,
which the engine still collects, comes a few hand-overs later).
On shutdown every job held by the engine becomes ``interrupted``; at start they (and any
left ``running`` by a service that died) go back to the queue, with the interrupted attempt
given back.

**One engine per database.** Several API processes may share one database (PostgreSQL, or
SQLite on one host); only the engine holding the lease row (``engine_lease``) dispatches and
reconciles. A lease thread renews it every ``engine_lease_ttl / 5``; an engine that finds
the lease held stays *standby* (its API serves requests; the active engine runs the jobs)
and takes over when the holder's ``beat`` has not moved for ``engine_lease_ttl`` (timed by
its own monotonic clock, so clock skew between hosts does not matter), re-queuing what the
old holder held. An engine that finds its lease taken drops its futures and goes standby.

**Hung workers.** A running job whose heartbeat stops is re-queued after
``heartbeat_timeout``. If its worker has also stopped heartbeating the scheduler (the
scheduler's ``last_seen`` unchanged for half that time: a frozen process, e.g. SIGSTOPped,
that Dask still counts alive) the worker becomes *suspect*: no job is dispatched to it, and
it is restarted through its nanny (or removed from the scheduler). It is trusted again after
a successful restart, once it is gone from the scheduler, or after three heartbeat timeouts.
A worker that is only slow (a loaded machine) keeps heartbeating and is left alone; a
frozen one gets no new job even before any job's heartbeat times out. When a job goes stale
and the 2 s refreshes have not yet seen its worker frozen, the scheduler is asked (its clock).
The worker is retired *before* the job is re-queued: a process stopped inside one of its
transactions holds SQLite's write lock (PostgreSQL: the job's row lock), and every write,
the requeue's included, waits until the restart kills it.
"""
from __future__ import annotations

import logging
import os
import socket
import threading
import time
import uuid
from typing import Callable, Optional

from ..core.settings import Settings
from .models import Job, utcnow
from .store import Store
from .task import execute_job

log = logging.getLogger("trackvib.engine")

#: Dask's defaults changed for the embedded cluster, whose scheduler and nannies share the API
#: process (and its GIL) and whose workers share its cores: the statistical profiler samples
#: every worker thread each 10 ms, the event-loop tick runs each 20 ms in every server and the
#: system monitor each 0.5 s; measured, they took most of an idle worker's CPU and a
#: third of the API process's between jobs. Only the defaults move: a value set in Dask's
#: configuration (YAML, ``DASK_*`` variables) to something else is kept. The dashboard's
#: profile page stays empty unless ``distributed.worker.profile.enabled`` is set.
EMBEDDED_DASK_DEFAULTS = {"distributed": {
    "worker": {"profile": {"enabled": False}, "memory": {"monitor-interval": "250ms"}},
    "admin": {"tick": {"interval": "250ms"}, "system-monitor": {"interval": "2s"}},
}}


class Notifier:
    """Wakes the API's requests waiting on a job (long-poll) when the engine sees it end.

    ``notify(job_id)`` may be called from any thread; ``wait(job_id, timeout)`` is awaited
    on the API's event loop. Waiters re-read the database after waking."""

    def __init__(self):
        self.loop = None
        self._waiters: dict[str, set] = {}
        self.address: Optional[tuple[str, int]] = None  # of :meth:`listen`'s socket
        self._transport = None

    def bind(self, loop) -> None:
        self.loop = loop

    async def listen(self) -> tuple[str, int]:
        """Also wake on a datagram ``<job id>`` sent to a loopback UDP port (embedded mode: the
        worker sends one after it recorded the job's outcome, :func:`~backend.jobs.task.notify_end`).

        Dask's own news of a task's end takes four hand-overs (worker loop, scheduler, client,
        callback thread) before it reaches :meth:`notify`; the datagram takes one. It is only a
        hint: a waiter re-reads the row, so a forged or lost datagram costs a read or nothing
        (the engine's callback and the 1 s re-read still come)."""
        import asyncio
        loop = asyncio.get_running_loop()
        self.loop = loop
        self._transport, _ = await loop.create_datagram_endpoint(lambda: _Datagrams(self),
                                                                 local_addr=("127.0.0.1", 0))
        self.address = self._transport.get_extra_info("sockname")[:2]
        return self.address

    def close(self) -> None:
        if self._transport is not None:
            self._transport.close()
            self._transport, self.address = None, None

    def notify(self, job_id: str) -> None:
        if self.loop is not None and job_id in self._waiters:
            self.loop.call_soon_threadsafe(self._fire, job_id)

    def _fire(self, job_id: str) -> None:
        for f in self._waiters.pop(job_id, ()):
            if not f.done():
                f.set_result(None)

    def register(self, job_id: str):
        """A future that ``notify(job_id)`` completes (call on the loop). Register *before*
        reading the job's row: an end notified between the read and the wait is then not
        lost (the waiter would sleep out its timeout)."""
        import asyncio
        f = asyncio.get_running_loop().create_future()
        self._waiters.setdefault(job_id, set()).add(f)
        return f

    def discard(self, job_id: str, f) -> None:
        w = self._waiters.get(job_id)
        if w is not None:
            w.discard(f)
            if not w:
                self._waiters.pop(job_id, None)

    async def wait(self, job_id: str, timeout: float, f=None) -> None:
        """Until ``job_id`` is notified (on ``f`` from :meth:`register`, else a new one) or
        ``timeout`` [s] passed."""
        import asyncio
        f = self.register(job_id) if f is None else f
        try:
            await asyncio.wait_for(f, timeout)
        except asyncio.TimeoutError:
            pass
        finally:
            self.discard(job_id, f)


class _Datagrams:
    """asyncio datagram protocol of :meth:`Notifier.listen` (runs on the API's loop)."""

    def __init__(self, notifier: Notifier):
        self.notifier = notifier

    def connection_made(self, transport) -> None:
        pass

    def datagram_received(self, data: bytes, addr) -> None:
        self.notifier._fire(data[:64].decode("ascii", "replace"))

    def error_received(self, exc) -> None:
        log.debug("notification socket: %s", exc)

    def connection_lost(self, exc) -> None:
        pass


class Engine:
    def __init__(self, settings: Settings, store: Store):
        self.settings, self.store = settings, store
        self.cluster = None
        self.client = None
        self.futures: dict[str, object] = {}      # job id -> Future
        self.events_set: set[str] = set()
        self.restarted: set[str] = set()
        self._wake = threading.Event()
        self._turn_lock = threading.Lock()  # a turn of the loop, or a submit's own dispatch
        self._cancel_due = threading.Event()  # a cancel was requested through this API
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self.error: str = ""
        self.ready = threading.Event()
        self.notifier = Notifier()
        self._refreshed = -1e9
        self._reconciled = -1e9
        self.workers = 0
        self.threads = settings.workers if settings.embedded else 1
        self.owner = f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"
        self.active = threading.Event()      # holds the lease: dispatches and reconciles
        self.lease_holder: Optional[str] = None
        self._lease_thread: Optional[threading.Thread] = None
        self._takeover = threading.Event()   # set by the lease thread: run recover() in the loop
        self._lost = threading.Event()       # set by the lease thread: drop what we held
        self.suspects: dict[str, float] = {}  # worker address -> monotonic time it went silent
        self._seen: Optional[tuple[str, int]] = None
        self._seen_at = 0.0
        self._dask_seen: dict[str, tuple] = {}  # worker -> (scheduler's last_seen, monotonic time it changed)
        self.worker_addresses: set[str] = set()
        self.restarting: set[str] = set()  # workers restarted after ignoring a cancel, until done

    # ------------------------------------------------------------------ life
    def start(self) -> None:
        from distributed import Client, LocalCluster
        s = self.settings
        if s.embedded:
            import dask
            dask.config.update_defaults(EMBEDDED_DASK_DEFAULTS)  # before the scheduler and nannies read it
            self.cluster = LocalCluster(n_workers=s.workers, threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                        silence_logs=logging.WARNING, env=s.worker_env())
            self.client = Client(self.cluster, set_as_default=False)
        else:
            self.client = Client(s.dask_scheduler_address, set_as_default=False, timeout=30)
        # the workers import the analyses now, and a worker that joins later (restarted after
        # a cancel, added) while it registers: no job waits for the imports (backend/jobs/warm.py)
        from .warm import WarmPlugin, wait_warm
        try:
            self.client.register_plugin(WarmPlugin(s.analysis_modules))
            self.client.run(wait_warm)
        except Exception:  # a worker that cannot import them: its jobs fail and say why, as before
            log.exception("workers could not import the analyses in advance")
        self._run_threads()

    def _run_threads(self) -> None:
        """The lease and the engine loop, started once the workers are there (both engines)."""
        self._lease_step()
        self._refresh()
        self._lease_thread = threading.Thread(target=self._lease_loop, daemon=True, name="trackvib-lease")
        self._lease_thread.start()
        self._thread = threading.Thread(target=self._loop, daemon=True, name="trackvib-engine")
        self._thread.start()
        self.ready.set()

    def _stop_threads(self) -> None:
        """Stop the loop and the lease; jobs held are marked interrupted (re-queued at the next
        start) and the lease released, before the workers go (both engines)."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
        if self._lease_thread is not None:
            self._lease_thread.join(timeout=10)
        if self.active.is_set():
            n = self.store.interrupt_all("interrupted: the service shut down during the run; re-queued at the next start")
            if n:
                log.info("marked %d job(s) interrupted", n)
            try:
                self.store.lease_release(self.owner)
            except Exception:
                log.exception("releasing the engine lease")

    def stop(self) -> None:
        self._stop_threads()
        try:
            if self.futures and self.client is not None:
                self.client.cancel(list(self.futures.values()), force=True)
        except Exception:  # shutting down: a cluster already gone has nothing left to cancel
            log.debug("cancelling the futures at shutdown", exc_info=True)
        for obj in (self.client, self.cluster):
            try:
                if obj is not None:
                    obj.close(timeout=10)
            except Exception:  # shutting down: a client or cluster that fails to close is abandoned with the process
                log.debug("closing %r at shutdown", obj, exc_info=True)

    def dispatch_now(self) -> None:
        """Dispatch what is queued from the calling thread (a submit's, right after its
        admission), instead of waking the engine thread for it: one hand-over less on every
        job's path. When the engine is busy with a turn (or standby, or not started), it is
        woken instead, as before."""
        if self._stop.is_set() or not self.active.is_set() or self.client is None \
                or not self._turn_lock.acquire(blocking=False):
            self._wake.set()
            return
        try:
            self._dispatch()
        except Exception:  # the engine's turn will retry (and report the error)
            log.debug("dispatch from the submit", exc_info=True)
            self._wake.set()
        finally:
            self._turn_lock.release()

    def admit(self, admit: Callable[[bool], Job]) -> Job:
        """Admit a job and dispatch from the calling thread (a submit's): ``admit(dispatch)``
        is :meth:`Store.admit` with its ``dispatch`` flag. When this thread may dispatch (as in
        :meth:`dispatch_now`) and the engine has room and a worker to place the job on, the
        job is inserted already dispatched if no older job waits (one write transaction instead
        of the admission's and the dispatch's) and submitted to Dask here; otherwise the
        admission is followed by :meth:`_dispatch`, or by a wake of a busy engine, as before.
        Errors of the admission (:class:`QueueFull`) reach the caller; a failed dispatch is
        left to the engine's turn."""
        if self._stop.is_set() or not self.active.is_set() or self.client is None \
                or not self._turn_lock.acquire(blocking=False):
            j = admit(False)
            self._wake.set()
            return j
        try:
            room = self._room()
            j = admit(room is not None)
            try:
                if j.engine_key is not None:
                    self._submit(j.id, j.engine_key, *room)
                else:
                    self._dispatch()
            except Exception:  # the engine's turn will retry (and report the error)
                log.debug("dispatch from the submit", exc_info=True)
                self._wake.set()
            return j
        finally:
            self._turn_lock.release()

    def wake(self, cancel: bool = False) -> None:
        """Run the loop now (a submit, a task's end); ``cancel``: a cancel was requested."""
        if cancel:
            self._cancel_due.set()
        self._wake.set()

    # ------------------------------------------------------------------ lease
    def _lease_loop(self) -> None:
        period = max(0.05, self.settings.engine_lease_ttl / 5)
        while not self._stop.wait(period):
            try:
                self._lease_step()
            except Exception:  # database briefly unavailable: try again next period
                log.exception("engine lease")

    def _lease_step(self) -> None:
        """Renew the lease, or watch the holder and take over when it stopped renewing."""
        if self.active.is_set():
            if self.store.lease_renew(self.owner):
                return
            log.warning("engine lease taken over by another API process; this engine is now standby")
            self.active.clear()
            self._lost.set()
            self._wake.set()
        seen = self.store.lease()
        if seen is not None and seen[0] == self.owner:
            self.active.set()
            return
        if seen is not None:
            now = time.monotonic()
            if self._seen != seen:
                self._seen, self._seen_at = seen, now
                self.lease_holder = seen[0]
                if not _dead_here(seen[0]):
                    return
            elif now - self._seen_at < self.settings.engine_lease_ttl and not _dead_here(seen[0]):
                return
            log.warning("engine %s stopped renewing its lease; taking over", seen[0])
        if self.store.lease_claim(self.owner, seen):
            self.lease_holder = self.owner
            n = self.store.recover()
            if n:
                log.info("re-queued %d job(s) left by a previous engine", n)
            self.active.set()
            self._wake.set()
        else:
            self._seen = None  # another engine won the race: watch the new holder

    @property
    def role(self) -> str:
        """'active' (this engine runs the jobs) or 'standby' (another API process's does)."""
        return "active" if self.active.is_set() else "standby"

    # ------------------------------------------------------------------ info
    def capacity(self) -> int:
        """Jobs in the engine at once: the setting, or the worker threads."""
        if self.settings.concurrency:
            return self.settings.concurrency
        return max(1, self.threads)

    def n_workers(self) -> int:
        """Workers connected, as last seen by the engine loop (never blocks a request)."""
        return self.workers

    def _refresh(self) -> None:
        """Every 2 s: workers and threads from the scheduler; reconnect a lost client."""
        if time.monotonic() - self._refreshed < 2.0:
            return
        self._refreshed = time.monotonic()
        if self.client.status not in ("running", "connecting", "newly-created"):
            self._reconnect()
        if self.client.status != "running":
            self.workers = 0
            return
        try:
            info = self.client.scheduler_info(n_workers=-1)
            self.workers = len(info["workers"])
            self.threads = sum(w.get("nthreads", 1) for w in info["workers"].values())
            self.worker_addresses = set(info["workers"])
            now = time.monotonic()
            for addr, w in info["workers"].items():  # the workers' own heartbeats to the scheduler
                seen = w.get("last_seen")
                if self._dask_seen.get(addr, (None,))[0] != seen:
                    self._dask_seen[addr] = (seen, now)
            for addr in [a for a in self._dask_seen if a not in self.worker_addresses]:
                del self._dask_seen[addr]
            expire = max(60.0, 3 * self.settings.heartbeat_timeout)
            for w in [w for w, t in self.suspects.items()
                      if w not in self.worker_addresses or time.monotonic() - t > expire]:
                del self.suspects[w]  # restarted (new address), removed, or given another chance
        except Exception:  # the scheduler did not answer: report no workers (health says so) and retry at the next turn
            log.debug("worker refresh failed", exc_info=True)
            self.workers = 0

    def _reconnect(self) -> None:
        """The client gave up on the scheduler: every task it held is lost. Re-queue those
        jobs and connect a new client (external scheduler; a LocalCluster lives with us)."""
        from distributed import Client
        for job_id, fut in list(self.futures.items()):
            self.store.requeue_or_fail(job_id, fut.key, "the Dask scheduler was lost", self.settings.max_attempts)
            self.notifier.notify(job_id)
        self.futures.clear()
        self.events_set.clear()
        if self.settings.embedded:
            raise RuntimeError("the embedded LocalCluster's client closed")
        try:
            self.client.close(timeout=2)
        except Exception:  # the old client's connection is already broken: that is why we reconnect
            log.debug("closing the old client", exc_info=True)
        self.client = Client(self.settings.dask_scheduler_address, set_as_default=False, timeout=5)
        log.warning("reconnected to the Dask scheduler at %s", self.settings.dask_scheduler_address)

    # ------------------------------------------------------------------ loop
    def _loop(self) -> None:
        while not self._stop.is_set():
            self._wake.clear()  # before the work: a wake() during it runs the loop again at once
            try:
                with self._turn_lock:
                    self._turn()
                self.error = ""
            except Exception as exc:  # keep the engine alive: a DB or scheduler hiccup must not end it
                self.error = f"{type(exc).__name__}: {exc}"
                log.exception("engine loop")
                self._stop.wait(1.0)
            self._wake.wait(self.settings.poll_interval)

    def _turn(self) -> None:
        try:
            if self._lost.is_set():
                self._drop()
            if self.active.is_set():
                self._collect()
                now = time.monotonic()
                periodic = now - self._reconciled >= self.settings.poll_interval
                if periodic:
                    # heartbeats, lost tasks, cancels (also those requested through another API
                    # process) and their grace: on the period, not on every wake (a submit, a
                    # task's end), which then goes straight to the dispatch
                    self._reconciled = now
                    self._reconcile()
                if periodic or self._cancel_due.is_set():
                    self._cancel_due.clear()
                    self._cancel()
                self._dispatch()
        finally:
            # after the dispatch, so that its scheduler round trip (every 2 s) is no job's wait;
            # also after a failed turn (a lost client is reconnected here)
            self._refresh()

    def _drop(self) -> None:
        """The lease was taken over: forget the futures (the new holder re-queues the jobs;
        tasks still running find they are superseded at their next heartbeat)."""
        self._lost.clear()
        for fut in self.futures.values():
            try:
                fut.release()
            except Exception:  # a future of a client that has gone: nothing to release
                log.debug("releasing a future", exc_info=True)
        self.futures.clear()
        self.events_set.clear()

    def frozen(self, worker: str) -> bool:
        """True when ``worker`` has not heartbeaten the scheduler for half the heartbeat
        timeout (a stopped process), as seen by this engine's clock; a worker that is only
        slow (a loaded machine) keeps heartbeating and is not frozen."""
        seen = self._dask_seen.get(worker)
        limit = max(2.0, self.settings.heartbeat_timeout / 2)
        return seen is not None and time.monotonic() - seen[1] > limit

    def _silent(self, worker: str) -> bool:
        """The scheduler's own word on ``worker`` (one round trip, asked only when a job of it
        went stale): silent for longer than :meth:`frozen`'s limit by the scheduler's clock.

        :meth:`frozen` sees ``last_seen`` change only at the 2 s refreshes, so it may say
        "not yet" for up to 2 s after the limit; a stale job found in that gap was re-queued
        with its frozen worker neither retired nor avoided, and could go straight back to it
        (where it would wait, ``queued``, for Dask's worker TTL: stale covers running jobs)."""
        limit = max(2.0, self.settings.heartbeat_timeout / 2)
        try:
            silence = self.client.run_on_scheduler(_silence, worker)
        except Exception:  # the scheduler did not answer: keep to what the refreshes saw
            log.debug("asking the scheduler about worker %s", worker, exc_info=True)
            return False
        return silence is not None and silence > limit

    def _room(self) -> Optional[tuple[int, dict, dict]]:
        """(free slots, placement, task config) for a dispatch now, or None: no free slot, or
        every worker suspect (wait for restarts rather than feed a frozen one)."""
        free = self.capacity() - len(self.futures)
        if free <= 0:
            return None
        place = {}
        avoid = set(self.suspects) | set(self.restarting) | {w for w in self.worker_addresses if self.frozen(w)}
        if avoid:
            healthy = sorted(self.worker_addresses - avoid)
            if not healthy:
                return None
            place = {"workers": healthy, "allow_other_workers": False}
        cfg = self.settings.worker_config()
        if self.notifier.address is not None:
            cfg["notify"] = list(self.notifier.address)
        return free, place, cfg

    def _submit(self, job_id: str, key: str, free: int, place: dict, cfg: dict) -> None:
        fut = self.client.submit(execute_job, job_id, key, cfg, self.settings.max_attempts,
                                 key=key, pure=False, retries=0, **place)
        fut.add_done_callback(lambda _f, jid=job_id: self._done(jid))
        self.futures[job_id] = fut

    def _dispatch(self) -> None:
        room = self._room()
        if room is None:
            return
        free, place, cfg = room
        for job_id, key in self.store.dispatch_next(free):
            self._submit(job_id, key, *room)

    def _done(self, job_id: str) -> None:
        """A task ended (Dask's callback thread). The task wrote its outcome before returning,
        so the requests waiting on the job are woken now rather than after the engine loop's
        next turn (they re-read the row and wait again if it is not final); the loop collects."""
        self._wake.set()
        self.notifier.notify(job_id)

    def _collect(self) -> None:
        s = self.settings
        for job_id, fut in list(self.futures.items()):
            if not fut.done():
                continue
            del self.futures[job_id]
            if fut.status == "error":
                exc = fut.exception()
                name = type(exc).__name__
                if name == "WrongDatabase":  # a worker set up for another database: no retry helps
                    log.error("job %s: %s", job_id, exc)
                    self.store.requeue_or_fail(job_id, fut.key, str(exc), s.max_attempts, final=True)
                else:
                    reason = {"KilledWorker": "the worker running the job died"}.get(name, f"engine error {name}: {exc}")
                    self.store.requeue_or_fail(job_id, fut.key, reason, s.max_attempts)
            elif fut.status == "cancelled":
                self.store.requeue_or_fail(job_id, fut.key, "the engine dropped the task", s.max_attempts)
            else:  # finished: the task wrote its outcome; anything else means it skipped
                self.store.requeue_or_fail(job_id, fut.key, "the task ended without an outcome", s.max_attempts)
            fut.release()
            self.notifier.notify(job_id)
            self.events_set.discard(job_id)
            self.restarted.discard(job_id)

    def _reconcile(self) -> None:
        s = self.settings
        for job in self.store.in_flight():
            fut = self.futures.get(job.id)
            if fut is None or fut.key != job.engine_key:
                # held by an engine that no longer exists (e.g. a previous process)
                self.store.requeue_or_fail(job.id, job.engine_key, "the engine lost the task", s.max_attempts)
        for job in self.store.stale(s.heartbeat_timeout):
            # retire a frozen worker before anything is written: a process stopped inside one of
            # its transactions (a heartbeat, a claim) holds SQLite's write lock (PostgreSQL: the
            # job's row lock) until it dies, and the requeue below waits for that lock; only the
            # restart (the nanny kills the process) lets it through. Retired after the write, it
            # never was: each requeue waited out the 30 s busy timeout and failed the turn.
            if job.worker and job.worker in self.worker_addresses and job.worker not in self.suspects \
                    and (self.frozen(job.worker) or self._silent(job.worker)):  # frozen, not merely slow
                self._retire(job.worker)
            fut = self.futures.pop(job.id, None)
            if fut is not None:
                self.client.cancel([fut], force=True)
            self.store.requeue_or_fail(job.id, job.engine_key,
                                       f"no heartbeat from worker {job.worker} for {s.heartbeat_timeout:g} s",
                                       s.max_attempts)
            self.notifier.notify(job.id)

    def _retire(self, worker: str) -> None:
        """A worker went silent while Dask still counts it alive (frozen process): dispatch
        nothing to it, and restart it through its nanny (or remove it from the scheduler) in
        a thread, so the engine loop never waits on it."""
        self.suspects[worker] = time.monotonic()
        log.warning("worker %s stopped sending heartbeats; no job goes there until it is restarted", worker)

        def restart() -> None:
            status = None
            try:
                status = self.client.restart_workers([worker], timeout=30, raise_for_error=False).get(worker)
            except Exception:
                log.exception("restart of suspect worker %s", worker)
            if status == "OK":
                self.suspects.pop(worker, None)  # a fresh process (it may keep the address)
                return
            try:
                self.client.run_on_scheduler(_remove_worker, worker)
            except Exception:
                log.exception("removal of suspect worker %s", worker)

        threading.Thread(target=restart, daemon=True, name=f"retire-{worker}").start()

    def _cancel(self) -> None:
        from distributed import Event
        s = self.settings
        for job in self.store.in_flight():
            if not job.cancel_requested:
                continue
            fut = self.futures.get(job.id)
            if job.id not in self.events_set:
                Event(f"cancel-{job.id}", client=self.client).set()
                self.events_set.add(job.id)
            if job.state == "queued":  # dispatched, not started
                if fut is not None:
                    self.client.cancel([fut], force=True)
                    self.futures.pop(job.id, None)
                self.store.force_finish(job.id, "cancelled", "cancelled before it started")
                self.notifier.notify(job.id)
                continue
            waited = (utcnow() - (job.cancel_requested_at or utcnow())).total_seconds()
            if waited > s.cancel_grace and job.id not in self.restarted:
                # the solver did not yield: restart its worker process
                self.restarted.add(job.id)
                self.store.force_finish(job.id, "cancelled",
                                        f"cancelled: the run did not stop within {s.cancel_grace:g} s, its worker was restarted")
                if fut is not None:
                    self.futures.pop(job.id, None)
                    self.client.cancel([fut], force=True)
                if job.worker:
                    self._restart_in_background(job.worker)

    def _restart_in_background(self, worker: str) -> None:
        """Restart ``worker`` through its nanny in a thread: ``restart_workers`` can take up to
        its 30 s timeout, and the engine loop (dispatch, other cancels) must not wait on it."""
        self.restarting.add(worker)  # no job is dispatched there meanwhile

        def restart() -> None:
            try:
                self.client.restart_workers([worker], timeout=30, raise_for_error=False)
            except Exception:
                log.exception("restart of worker %s", worker)
            finally:
                self.restarting.discard(worker)
                self._wake.set()

        threading.Thread(target=restart, daemon=True, name=f"cancel-restart-{worker}").start()


def _dead_here(owner: str) -> bool:
    """True if ``owner`` ('host:pid:tag') was a process of this host that no longer exists
    (the service was killed and restarted: no need to wait out its lease)."""
    host, _, rest = owner.partition(":")
    pid = rest.partition(":")[0]
    if host != socket.gethostname() or not pid.isdigit() or int(pid) == os.getpid():
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def _silence(worker: str, dask_scheduler=None):
    """Run on the scheduler: seconds since ``worker``'s last heartbeat (None if not connected)."""
    ws = dask_scheduler.workers.get(worker)
    return None if ws is None else time.time() - ws.last_seen


async def _remove_worker(worker: str, dask_scheduler=None) -> str:
    """Run on the scheduler: forget a worker that does not answer (no nanny to restart it)."""
    return await dask_scheduler.remove_worker(worker, stimulus_id=f"trackvib-retire-{time.time()}", close=True)
