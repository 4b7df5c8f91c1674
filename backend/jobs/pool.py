"""The embedded engine without Dask: worker processes of the API's own, fed over pipes.

Embedded mode's default (``TRACKVIB_ENGINE=pool``; ``TRACKVIB_ENGINE=dask`` gives the
LocalCluster back; with ``DASK_SCHEDULER_ADDRESS`` the Dask engine is always used). The Dask
engine's path of a job is client -> scheduler -> worker and back, two processes and several
threads; here the API process sends the job down a pipe to an idle worker process and reads its
end from the same pipe: one hand-over each way, and no scheduler or nannies sharing the API's
GIL and cores.

:class:`PoolEngine` is :class:`~backend.jobs.engine.Engine` (the lease, the loop, the
admission's dispatch, the store's states and attempts: all shared) with the Dask parts
replaced, each keeping the guarantee the Dask engine gives in embedded mode:

* **workers**: ``TRACKVIB_WORKERS`` processes (``spawn`` context, one job at a time each), with
  the database URL in their environment only (:meth:`Settings.worker_env`), never in a message;
  they import the analyses when they start, in a thread (:func:`backend.jobs.warm.warm`), and
  the engine waits for the first ones at its start, as with the Dask plug-in;
* **a worker that dies** (the reader thread sees its process sentinel): the job it ran is
  re-queued, or failed after ``max_attempts`` starts, "the worker running the job died" (Dask's
  ``KilledWorker``), and a new process replaces it;
* **cancel**: cooperative through a shared value per worker (the task's cancel channel,
  :data:`backend.jobs.task.LOCAL`: set to the serial number of the run to stop, so a run that
  already ended and its successor are never hit), and the heartbeat's cancel flag as before;
  a run that has not stopped after ``cancel_grace`` gets its process killed and replaced;
* **hung workers**: a running job whose heartbeat is older than ``heartbeat_timeout`` is
  re-queued; if its process is stopped (SIGSTOP: a frozen process) it is killed and replaced;
  a slow one is left alone (its late outcome is refused by the store's conditional update);
* **fan-out** (a sweep's parts): the coordinating task hands its parts to the engine, which
  gives them to idle workers; the coordinator runs parts itself while any is left (as Dask's
  ``worker_client`` secedes, it holds no worker idle) and merges; checkpoints as before;
* **shutdown**: every job held becomes ``interrupted`` (the shared :meth:`Engine.stop` logic),
  then the worker processes are terminated;
* **the end notification**: the worker's datagram (:func:`~backend.jobs.task.notify_end`) and the
  reader thread's notify when the worker's answer arrives.
"""
from __future__ import annotations

import collections
import logging
import multiprocessing
import os
import signal
import threading
import time
from multiprocessing.connection import wait as mp_wait
from typing import Optional

from ..core.settings import Settings
from .engine import Engine
from .models import utcnow
from .store import Store

log = logging.getLogger("trackvib.pool")

_CTX = multiprocessing.get_context("spawn")

#: deaths of a helper worker running one part before the part fails (Dask's
#: ``distributed.scheduler.allowed-failures`` default)
PART_DEATHS = 3


class _Slot:
    """One worker process and what it runs."""

    def __init__(self, index: int, settings):
        self.index = index
        self.cancel = _CTX.Value("q", 0, lock=False)  # serial of the run to stop
        parent, child = _CTX.Pipe(duplex=True)
        self.conn = parent
        self.proc = _CTX.Process(target=_worker_main, name=f"trackvib-worker-{index}",
                                 args=(child, index, list(settings.analysis_modules), settings.worker_env(),
                                       self.cancel), daemon=True)
        self.proc.start()
        child.close()
        self.address = f"local-{index}-{self.proc.pid}"
        self.run: Optional[tuple] = None   # ("job", serial, job_id, key) or ("part", serial, job_id, i)
        self.warm = threading.Event()
        self.dead = False
        self.stopped_since: Optional[float] = None  # monotonic time it was first seen stopped
        self.send_lock = threading.Lock()

    def send(self, msg) -> None:
        with self.send_lock:
            self.conn.send(msg)

    def stopped(self) -> bool:
        """True when the process is stopped (SIGSTOP: frozen, it will not answer)."""
        try:
            import psutil
            return psutil.Process(self.proc.pid).status() == psutil.STATUS_STOPPED
        except Exception:  # gone, or psutil cannot tell: not a frozen process
            return False

    def kill(self) -> None:
        try:
            self.proc.kill()
        except Exception:  # already gone
            pass


class _Fanout:
    """The parts of one coordinating task not yet handed out."""

    def __init__(self, slot: _Slot, serial: int, job_id: str, parts: list, modules: list):
        self.slot, self.serial, self.job_id, self.modules = slot, serial, job_id, modules
        self.parts = {p[0]: p for p in parts}    # i -> (i, part, checkpoint)
        self.pending = collections.deque(parts)
        self.coordinator_waiting = False
        self.deaths: dict[int, int] = {}

    def requeue(self, i: int) -> None:
        """A part whose worker died: the coordinator runs it if it waits for work, else the
        next idle worker; after :data:`PART_DEATHS` deaths the coordinator gets the part's
        failure (Dask's ``KilledWorker`` after its ``allowed-failures``), so the job fails
        rather than kill workers for ever."""
        self.deaths[i] = self.deaths.get(i, 0) + 1
        if self.deaths[i] >= PART_DEATHS and not self.slot.dead:
            try:
                self.slot.send(("result", i, False, f"KilledWorker: the worker running part {i} died "
                                                    f"{self.deaths[i]} times"))
                return
            except OSError:
                pass
        if self.coordinator_waiting and not self.slot.dead:
            self.coordinator_waiting = False
            try:
                self.slot.send(("give", i))
                return
            except OSError:
                pass
        self.pending.appendleft(self.parts[i])


class PoolEngine(Engine):
    """:class:`Engine` on the API's own worker processes (embedded mode)."""

    kind = "pool"

    def __init__(self, settings, store):
        super().__init__(settings, store)
        self.slots: list[_Slot] = []
        self._lock = threading.RLock()            # slots, runs, fan-outs, the waiting list
        self._serial = 0
        self._runs: dict[int, _Slot] = {}          # serial -> slot running it
        self._waiting: collections.deque = collections.deque()  # dispatched jobs for the next idle slot
        self._fanouts: dict[int, _Fanout] = {}     # coordinator's serial -> its parts
        self._ended: collections.deque = collections.deque()   # (job_id, key, kind, detail) for _collect
        self._reader: Optional[threading.Thread] = None

    # ------------------------------------------------------------------ life
    def start(self) -> None:
        s = self.settings
        with self._lock:
            self.slots = [_Slot(i, s) for i in range(s.workers)]
        self.client = self  # the base class's "connected" test (admit, dispatch_now)
        self._reader = threading.Thread(target=self._read_loop, daemon=True, name="trackvib-pool-reader")
        self._reader.start()
        end = time.monotonic() + 300
        for slot in list(self.slots):  # the analyses imported before the first job (warm.py)
            slot.warm.wait(max(0.0, end - time.monotonic()))
        self._run_threads()

    def stop(self) -> None:
        self._stop_threads()
        with self._lock:
            slots = list(self.slots)
        for slot in slots:
            try:
                slot.proc.terminate()
            except Exception:  # already gone
                pass
        for slot in slots:
            slot.proc.join(5)
            if slot.proc.is_alive():
                slot.kill()
                slot.proc.join(5)
        if self._reader is not None:
            self._reader.join(timeout=5)

    # ------------------------------------------------------------------ info
    def _refresh(self) -> None:
        """Workers for health and capacity (every turn: no round trip); every 2 s, stopped
        (SIGSTOPped) processes: a worker stopped for half the heartbeat timeout (at least 2 s)
        gets no new job meanwhile and is then killed and replaced, as the Dask engine restarts
        a worker that stopped heartbeating the scheduler, also when it holds no job (a job sent
        to it would wait unclaimed, with no heartbeat to time out)."""
        with self._lock:
            live = [sl for sl in self.slots if not sl.dead and sl.proc.is_alive()]
            self.worker_addresses = {sl.address for sl in live}
        self.workers = len(live)
        self.threads = max(1, len(self.slots))
        now = time.monotonic()
        if now - self._refreshed < 2.0:
            return
        self._refreshed = now
        limit = max(2.0, self.settings.heartbeat_timeout / 2)
        for slot in live:
            if not slot.stopped():
                slot.stopped_since = None
                continue
            if slot.stopped_since is None:
                slot.stopped_since = now
                log.warning("worker %s is stopped; no job goes there", slot.address)
            elif now - slot.stopped_since > limit:
                log.warning("worker %s stopped for %.0f s; killing it, another takes its place",
                            slot.address, now - slot.stopped_since)
                slot.kill()  # its sentinel: _died re-queues what it held and starts the new process

    def frozen(self, worker: str) -> bool:
        with self._lock:
            slot = next((sl for sl in self.slots if sl.address == worker), None)
        return slot is not None and slot.stopped()

    # ------------------------------------------------------------------ dispatch
    def _room(self):
        free = self.capacity() - len(self.futures)
        if free <= 0:
            return None
        with self._lock:
            if not any(not sl.dead for sl in self.slots):
                return None
        cfg = self.settings.worker_config()
        if self.notifier.address is not None:
            cfg["notify"] = list(self.notifier.address)
        return free, {}, cfg

    def _submit(self, job_id: str, key: str, free: int, place: dict, cfg: dict) -> None:
        with self._lock:
            self.futures[job_id] = _Run(key)
            self._waiting.append((job_id, key, cfg))
            self._feed()

    def _next_serial(self) -> int:
        self._serial += 1
        return self._serial

    def _feed(self) -> None:
        """Give idle workers the dispatched jobs, then the fan-outs' parts (under the lock)."""
        for slot in self.slots:
            if slot.dead or slot.run is not None or slot.stopped_since is not None:
                continue
            while self._waiting:
                job_id, key, cfg = self._waiting.popleft()
                run = self.futures.get(job_id)
                if run is None or run.key != key:
                    continue  # cancelled or dropped while it waited
                serial = self._next_serial()
                slot.run = ("job", serial, job_id, key)
                run.slot, run.serial = slot, serial
                self._runs[serial] = slot
                try:
                    slot.send(("run", serial, job_id, key, cfg, self.settings.max_attempts))
                except OSError:  # the process is dying: its sentinel re-queues the job
                    log.debug("sending job %s to %s", job_id, slot.address, exc_info=True)
                break
            if slot.run is None:
                self._give_part(slot)

    def _give_part(self, slot: _Slot) -> bool:
        for fo in self._fanouts.values():
            if fo.pending and fo.slot is not slot:
                i, part, cp = fo.pending.popleft()
                serial = self._next_serial()
                slot.run = ("part", serial, fo.job_id, i, fo.serial)
                self._runs[serial] = slot
                try:
                    slot.send(("part", serial, fo.job_id, i, part, fo.modules, cp))
                except OSError:
                    log.debug("sending a part to %s", slot.address, exc_info=True)
                return True
        return False

    # ------------------------------------------------------------------ the workers' messages
    def _read_loop(self) -> None:
        while not (self._stop.is_set() and all(sl.dead or not sl.proc.is_alive() for sl in self.slots)):
            with self._lock:
                slots = [sl for sl in self.slots if not sl.dead]
            objs = {}
            for sl in slots:
                objs[sl.conn] = sl
                objs[sl.proc.sentinel] = sl
            if not objs:
                time.sleep(0.1)
                continue
            for obj in mp_wait(list(objs), timeout=0.2):
                slot = objs[obj]
                if obj is slot.conn:
                    try:
                        while slot.conn.poll():
                            self._message(slot, slot.conn.recv())
                    except (EOFError, OSError):
                        self._died(slot)
                    except Exception:
                        log.exception("message from worker %s", slot.address)
                else:
                    self._died(slot)

    def _message(self, slot: _Slot, msg: tuple) -> None:
        what = msg[0]
        if what == "warm":
            slot.warm.set()
            return
        with self._lock:
            if what in ("done", "error", "partdone"):
                serial = msg[1]
                self._runs.pop(serial, None)
                run, slot.run = slot.run, None
                if what == "partdone" and run is not None:
                    fo = self._fanouts.get(run[4])
                    if fo is not None and not fo.slot.dead:
                        try:
                            fo.slot.send(("result", run[3], msg[2], msg[3]))
                        except OSError:
                            log.debug("part result to %s", fo.slot.address, exc_info=True)
                elif run is not None:
                    job_id, key = run[2], run[3]
                    cur = self.futures.get(job_id)
                    if cur is not None and cur.key == key:
                        cur.outcome = msg
                        self._ended.append(job_id)
                if self._fanouts.pop(serial, None) is not None:
                    self._stop_parts(serial)
                self._feed()
            elif what == "fanout":
                _, serial, job_id, parts, modules = msg
                self._fanouts[serial] = _Fanout(slot, serial, job_id, parts, modules)
                self._feed()
            elif what == "want":
                fo = self._fanouts.get(msg[1])
                if fo is not None:
                    if fo.pending:
                        i, _part, _cp = fo.pending.popleft()
                        slot.send(("give", i))
                    else:
                        fo.coordinator_waiting = True
            elif what == "fanout_end":
                if self._fanouts.pop(msg[1], None) is not None:
                    self._stop_parts(msg[1])
        if what in ("done", "error"):
            job_id = msg[2] if len(msg) > 2 else None
            if isinstance(job_id, str):
                self.notifier.notify(job_id)
            self._wake.set()

    def _stop_parts(self, coordinator: int) -> None:
        """The coordinator ended: its parts still running elsewhere are cancelled (cooperative)."""
        for sl in self.slots:
            if sl.run is not None and sl.run[0] == "part" and sl.run[4] == coordinator:
                sl.cancel.value = sl.run[1]

    def _died(self, slot: _Slot) -> None:
        with self._lock:
            if slot.dead:
                return
            slot.dead = True
            run, slot.run = slot.run, None
            if run is not None:
                self._runs.pop(run[1], None)
                if run[0] == "job":
                    cur = self.futures.get(run[2])
                    if cur is not None and cur.key == run[3]:
                        cur.outcome = ("died",)
                        self._ended.append(run[2])
                    fo = self._fanouts.pop(run[1], None)
                    if fo is not None:
                        self._stop_parts(run[1])
                else:  # a part: back to its fan-out, for the coordinator or another worker
                    fo = self._fanouts.get(run[4])
                    if fo is not None:
                        fo.requeue(run[3])
        exitcode = slot.proc.exitcode
        if not self._stop.is_set():
            log.warning("worker %s died (exit code %s); starting another", slot.address, exitcode)
            self._replace(slot)
        self._wake.set()

    def _replace(self, slot: _Slot) -> None:
        """A new process in ``slot``'s place, in a thread (its start takes seconds)."""
        self.restarting.add(slot.address)

        def start() -> None:
            try:
                new = _Slot(slot.index, self.settings)
                with self._lock:
                    self.slots = [new if sl is slot else sl for sl in self.slots]
                new.warm.wait(300)
                with self._lock:
                    self._feed()
            except Exception:
                log.exception("starting a worker in place of %s", slot.address)
            finally:
                self.restarting.discard(slot.address)
                self._refreshed = -1e9
                self._wake.set()

        threading.Thread(target=start, daemon=True, name=f"replace-{slot.address}").start()

    # ------------------------------------------------------------------ the loop's steps
    def _drop(self) -> None:
        self._lost.clear()
        with self._lock:
            self.futures.clear()
            self._waiting.clear()
        self.events_set.clear()

    def _collect(self) -> None:
        s = self.settings
        while True:
            with self._lock:
                if not self._ended:
                    return
                job_id = self._ended.popleft()
                run = self.futures.get(job_id)
                if run is None or run.outcome is None:
                    continue
                del self.futures[job_id]
            out = run.outcome
            if out[0] == "error":
                name, text = out[3], out[4]
                if name == "WrongDatabase":
                    log.error("job %s: %s", job_id, text)
                    self.store.requeue_or_fail(job_id, run.key, text, s.max_attempts, final=True)
                else:
                    self.store.requeue_or_fail(job_id, run.key, f"engine error {name}: {text}", s.max_attempts)
            elif out[0] == "died":
                self.store.requeue_or_fail(job_id, run.key, "the worker running the job died", s.max_attempts)
            elif out[0] == "done" and out[3] == "succeeded":
                # execute_job says "succeeded" only after its conditional outcome update matched
                # (Store.finish returned True): the row is final, and the requeue check's read
                # would find it so. Skipped: it ran in this process just as the job's long poll
                # re-read the row and answered (issue 16). A cancelled or failed run's state is
                # reported whether or not its update matched, so those are still checked.
                pass
            else:  # the task wrote its outcome; anything else means it skipped
                self.store.requeue_or_fail(job_id, run.key, "the task ended without an outcome", s.max_attempts)
            self.notifier.notify(job_id)
            self.events_set.discard(job_id)
            self.restarted.discard(job_id)

    def _reconcile(self) -> None:
        s = self.settings
        for job in self.store.in_flight():
            run = self.futures.get(job.id)
            if run is None or run.key != job.engine_key:
                self.store.requeue_or_fail(job.id, job.engine_key, "the engine lost the task", s.max_attempts)
        for job in self.store.stale(s.heartbeat_timeout):
            with self._lock:
                run = self.futures.pop(job.id, None)
            # kill a frozen worker before anything is written, as the Dask engine retires it
            # first (engine.py, _reconcile): stopped inside a transaction it holds SQLite's write
            # lock, and the requeue would wait out the busy timeout behind it
            slot = run.slot if run is not None else None
            if slot is not None and not slot.dead and slot.stopped():  # frozen, not merely slow: replace it
                log.warning("worker %s is stopped; killing it, another takes its place", slot.address)
                slot.kill()  # its sentinel: _died starts the new process
            self.store.requeue_or_fail(job.id, job.engine_key,
                                       f"no heartbeat from worker {job.worker} for {s.heartbeat_timeout:g} s",
                                       s.max_attempts)
            self.notifier.notify(job.id)

    def _cancel(self) -> None:
        s = self.settings
        for job in self.store.in_flight():
            if not job.cancel_requested:
                continue
            with self._lock:
                run = self.futures.get(job.id)
                if run is not None and run.slot is not None and job.id not in self.events_set:
                    run.slot.cancel.value = run.serial  # the run's cooperative checks see it
                    self.events_set.add(job.id)
                if job.state == "queued":  # dispatched, not claimed: its claim (if it comes) refuses it
                    self.futures.pop(job.id, None)
            if job.state == "queued":
                self.store.force_finish(job.id, "cancelled", "cancelled before it started")
                self.notifier.notify(job.id)
                continue
            waited = (utcnow() - (job.cancel_requested_at or utcnow())).total_seconds()
            if waited > s.cancel_grace and job.id not in self.restarted:
                self.restarted.add(job.id)
                self.store.force_finish(job.id, "cancelled",
                                        f"cancelled: the run did not stop within {s.cancel_grace:g} s, its worker was restarted")
                with self._lock:
                    run = self.futures.pop(job.id, None)
                if run is not None and run.slot is not None and not run.slot.dead:
                    self.restarting.add(run.slot.address)  # until its replacement is ready
                    run.slot.kill()


class _Run:
    """A job held by the pool engine (the Dask engine's future)."""

    def __init__(self, key: str):
        self.key = key
        self.slot: Optional[_Slot] = None
        self.serial = 0
        self.outcome: Optional[tuple] = None


# ---------------------------------------------------------------------- the worker process
class _Local:
    """:data:`backend.jobs.task.LOCAL` in a pool worker: its address, cancel channel, fan-out."""

    def __init__(self, conn, index: int, cancel):
        self.conn, self.cancel = conn, cancel
        self.address = f"local-{index}-{os.getpid()}"
        self.serial = 0
        self.send_lock = threading.Lock()

    def send(self, msg) -> None:
        with self.send_lock:
            self.conn.send(msg)

    def event(self, name: str):
        return _CancelFlag(self.cancel, self.serial)

    def fanout(self, scenario, parts: list, job_id: str, key: str, modules: list, res_dir, mon):
        """Run ``parts`` here and on the idle workers (the engine hands them out); merge."""
        from solvers import run as srun

        from .task import run_part_task
        n = len(parts)
        results: list = [None] * n
        got = [False] * n
        cps = [str(res_dir / "parts" / f"{i:05d}") for i in range(n)]
        serial = self.serial
        self.send(("fanout", serial, job_id, [(i, parts[i], cps[i]) for i in range(n)], modules))
        done = 0
        try:
            self.send(("want", serial))
            while done < n:
                mon.check()
                if not self.conn.poll(0.2):
                    continue
                msg = self.conn.recv()
                if msg[0] == "give":
                    i = msg[1]
                    if not got[i]:
                        results[i] = run_part_task(parts[i], job_id, modules, cps[i])
                        got[i] = True
                        done += 1
                    self.send(("want", serial))
                elif msg[0] == "result":
                    i, ok, value = msg[1], msg[2], msg[3]
                    if not ok:
                        raise value if isinstance(value, BaseException) else RuntimeError(str(value))
                    if not got[i]:
                        results[i] = _load_part(cps[i]) if value == "checkpoint" else value
                        got[i] = True
                        done += 1
                else:
                    continue
                mon.progress(done / n * 0.99, f"{done} of {n} runs done")
        finally:
            self.send(("fanout_end", serial))
        mon.progress(0.99, "merging")
        return srun.merge(scenario, results)


class _CancelFlag:
    def __init__(self, value, serial: int):
        self.value, self.serial = value, serial

    def is_set(self) -> bool:
        return self.value.value == self.serial


def _load_part(cp: str):
    from solvers.results import Result
    return Result.load(cp)


def _worker_main(conn, index: int, modules: list, env: dict, cancel) -> None:
    """A pool worker: import the analyses (in a thread), then run what the engine sends."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the API's to handle; it stops us
    os.environ.update(env)
    from . import task
    local = _Local(conn, index, cancel)
    task.LOCAL = local

    def warm() -> None:
        try:
            from .warm import warm as import_all
            import_all(modules)
        except Exception:  # a plug-in that does not import: the job that needs it says why
            logging.getLogger("trackvib.warm").exception("importing the analyses in advance")
        try:
            local.send(("warm",))
        except OSError:
            pass
    threading.Thread(target=warm, daemon=True, name="trackvib-warm").start()
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return  # the API has gone
        what = msg[0]
        if what == "run":
            _, serial, job_id, key, cfg, max_attempts = msg
            local.serial = serial
            try:
                state = task.execute_job(job_id, key, cfg, max_attempts)
                reply = ("done", serial, job_id, state)
            except BaseException as exc:  # noqa: BLE001 -- reported to the engine, as Dask's erred future
                reply = ("error", serial, job_id, type(exc).__name__, str(exc)[:2000])
            local.send(reply)
        elif what == "part":
            _, serial, job_id, i, part, mods, cp = msg
            local.serial = serial
            try:
                out = task.run_part_task(part, job_id, mods, cp)
                from solvers.results import Result
                reply = ("partdone", serial, True, "checkpoint" if isinstance(out, Result) else out)
            except BaseException as exc:  # noqa: BLE001 -- the coordinator raises it
                reply = ("partdone", serial, False, exc)
            try:
                local.send(reply)
            except Exception:  # an exception that does not pickle: its text
                local.send(("partdone", serial, False, f"{type(reply[3]).__name__}: {reply[3]}"))
        elif what == "stop":
            return


def make_engine(settings: Settings, store: Store) -> Engine:
    """The engine for ``settings``: embedded mode runs on the API's own worker processes
    (:class:`PoolEngine`) unless ``TRACKVIB_ENGINE=dask`` asks for the LocalCluster; an
    external scheduler (``DASK_SCHEDULER_ADDRESS``) always gets the Dask engine
    (:class:`backend.jobs.engine.Engine`). It lives here, not in engine.py: this module imports
    the engine, so the choice between the two lives with the one that knows both."""
    if settings.embedded and settings.engine == "pool":
        return PoolEngine(settings, store)
    return Engine(settings, store)
