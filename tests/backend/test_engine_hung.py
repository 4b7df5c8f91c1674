"""The engine's reconciler against a worker frozen inside one of its database transactions,
with a real SQLite store and a fake Dask client (no processes: fast).

CI found ``test_a_sigstopped_worker_is_avoided_and_restarted`` with its job still ``running``
60 s after the SIGSTOP: a worker stopped while its heartbeat transaction held SQLite's write
lock keeps the lock until the process dies. The reconciler re-queued the stale job first
(waiting the 30 s busy timeout for that lock, then failing the turn) and would have retired
(restarted) the frozen worker only after that write, so it never did, and the lock was
never released. Here the frozen worker is a connection holding ``BEGIN IMMEDIATE`` with an
uncommitted heartbeat, released only when the fake client restarts that worker (as the nanny's
SIGKILL of the process would)."""
from __future__ import annotations

import sqlite3
import threading
import time
from datetime import timedelta
from typing import Optional

from sqlalchemy import update

from backend.core.settings import Settings
from backend.jobs.engine import Engine, _silence
from backend.jobs.models import Job, utcnow
from backend.jobs.store import Store

FROZEN, HEALTHY = "tcp://127.0.0.1:1001", "tcp://127.0.0.1:1002"


class _Future:
    def __init__(self, key):
        self.key = key


class _Client:
    """The calls the reconciler and the retirement make; restarting the frozen worker ends
    the transaction it was stopped in (the nanny kills the process)."""

    def __init__(self, frozen_conn: Optional[sqlite3.Connection] = None, silence: Optional[dict] = None):
        self.frozen_conn = frozen_conn
        self.silence = silence or {}  # worker -> seconds since its last heartbeat, by the scheduler's clock
        self.restarted: list[str] = []
        self.cancelled: list[str] = []

    def cancel(self, futs, force=False):
        self.cancelled += [f.key for f in futs]

    def restart_workers(self, workers, timeout=30, raise_for_error=True):
        self.restarted += list(workers)
        time.sleep(0.3)  # the nanny's kill takes a moment
        if self.frozen_conn is not None:
            self.frozen_conn.rollback()  # the process died: SQLite drops its open transaction and lock
        return {w: "OK" for w in workers}

    def run_on_scheduler(self, fn, *args, **k):
        assert fn is _silence, "the nanny restart succeeded: no removal expected"
        return self.silence.get(args[0])


def _stale_job(db):
    """A store with one job running on FROZEN whose last heartbeat got through 10 s ago."""
    store = Store(f"sqlite:///{db}")
    user, _ = store.add_user("alice")
    job = store.submit(user.id, "receptance", "{}", "h")
    key = store.mark_dispatched(job.id)
    assert store.claim(job.id, key, FROZEN, 1234, max_attempts=3) is not None
    with store.Session.begin() as s:
        s.execute(update(Job).where(Job.id == job.id).values(heartbeat_at=utcnow() - timedelta(seconds=10)))
    return store, job, key


def _engine(tmp_path, store, client) -> Engine:
    settings = Settings(data_dir=tmp_path, heartbeat_timeout=4, dask_scheduler_address="tcp://127.0.0.1:1")
    eng = Engine(settings, store)
    eng.client = client
    eng.worker_addresses = {FROZEN, HEALTHY}
    return eng


def _reconcile_in_thread(eng):
    """Run ``eng._reconcile()`` in a thread and wait 20 s for it: under SQLite's 30 s busy
    timeout, which the old order waited out (and then failed). (thread, errors raised in it)."""
    errors: list[BaseException] = []

    def reconcile():
        try:
            eng._reconcile()
        except BaseException as exc:  # reported by the caller
            errors.append(exc)

    th = threading.Thread(target=reconcile, daemon=True)
    th.start()
    th.join(20)
    return th, errors


def _release(frozen, th) -> None:
    """Free the frozen worker's write lock (if it still holds it), let the reconciler's thread
    finish behind it, close the connection."""
    try:
        frozen.rollback()
    except sqlite3.Error:
        pass
    th.join(40)
    frozen.close()


def test_a_worker_frozen_holding_the_write_lock_is_retired_before_the_requeue_waits_on_it(tmp_path):
    db = tmp_path / "trackvib.db"
    store, job, key = _stale_job(db)

    # the frozen worker: stopped inside its next heartbeat, between the UPDATE and the COMMIT
    frozen = sqlite3.connect(db, timeout=0, isolation_level=None, check_same_thread=False)
    frozen.execute("BEGIN IMMEDIATE")
    frozen.execute("UPDATE jobs SET progress = 0.5 WHERE id = ?", (job.id,))

    eng = _engine(tmp_path, store, _Client(frozen))
    eng.futures[job.id] = _Future(key)
    now = time.monotonic()
    eng._dask_seen = {FROZEN: (100.0, now - 10.0), HEALTHY: (200.0, now)}  # FROZEN silent 10 s
    assert eng.frozen(FROZEN) and not eng.frozen(HEALTHY)

    th, errors = _reconcile_in_thread(eng)
    try:
        assert not th.is_alive(), "the reconciler waited on the frozen worker's lock without retiring it"
        assert not errors, errors
        assert eng.client.restarted == [FROZEN]
        assert eng.client.cancelled == [key]
        j = store.get(job.id)
        assert j.state == "queued" and j.engine_key is None, (j.state, j.message)
        assert "no heartbeat from worker" in j.message, j.message
        # and no job is placed on it meanwhile: the healthy worker only
        free, place, _ = eng._room()
        assert place == {"workers": [HEALTHY], "allow_other_workers": False}, place
    finally:
        _release(frozen, th)


def test_a_stale_jobs_worker_silent_by_the_schedulers_clock_is_retired_and_avoided(tmp_path):
    """The engine sees a worker's ``last_seen`` change only at its 2 s refreshes, so
    :meth:`Engine.frozen` may still say "not yet" when the job's heartbeat times out (here its
    last change was noticed 1 s ago). The job was then re-queued and dispatched at once with no
    worker avoided: back onto the frozen worker, where it waited ``queued`` for Dask's worker
    TTL. The scheduler's own clock (5 s of silence) settles it before the requeue."""
    store, job, key = _stale_job(tmp_path / "trackvib.db")
    eng = _engine(tmp_path, store, _Client(silence={FROZEN: 5.0, HEALTHY: 0.2}))
    eng.futures[job.id] = _Future(key)
    now = time.monotonic()
    eng._dask_seen = {FROZEN: (100.0, now - 1.0), HEALTHY: (200.0, now)}
    assert not eng.frozen(FROZEN)  # the refreshes have not caught up
    eng._reconcile()
    deadline = time.monotonic() + 10
    while not eng.client.restarted and time.monotonic() < deadline:  # the retirement's thread
        time.sleep(0.05)
    assert eng.client.restarted == [FROZEN]
    assert store.get(job.id).state == "queued"
    free, place, _ = eng._room()  # the re-queued job goes to the healthy worker only
    assert place == {"workers": [HEALTHY], "allow_other_workers": False}, place


def test_a_stale_jobs_worker_that_still_heartbeats_the_scheduler_is_left_alone(tmp_path):
    """Only slow (a loaded machine): the job is re-queued, the worker is not restarted."""
    store, job, key = _stale_job(tmp_path / "trackvib.db")
    eng = _engine(tmp_path, store, _Client(silence={FROZEN: 0.4, HEALTHY: 0.2}))
    eng.futures[job.id] = _Future(key)
    now = time.monotonic()
    eng._dask_seen = {FROZEN: (100.0, now - 1.0), HEALTHY: (200.0, now)}
    eng._reconcile()
    time.sleep(0.5)
    assert eng.client.restarted == [] and not eng.suspects
    assert store.get(job.id).state == "queued"
    assert eng._room()[1] == {}


def test_a_heartbeat_holds_the_write_lock_for_one_statement(tmp_path):
    """The beat is most of a worker's time in a transaction (twice a second): one
    ``UPDATE ... RETURNING`` rather than an ORM session's UPDATE then SELECT, so that a SIGSTOP
    is less likely to land while the lock is held (it was: CI, and the probe that stopped a
    real worker at that moment found SQLite's WAL write lock held by the stopped pid)."""
    from sqlalchemy import event

    store, job, key = _stale_job(tmp_path / "trackvib.db")
    seen: list[str] = []
    listener = lambda conn, cursor, statement, *a: seen.append(" ".join(statement.split()))  # noqa: E731
    event.listen(store.engine, "before_cursor_execute", listener)
    try:
        assert store.beat(job.id, key, 0.25, "a quarter") == (True, False)
        assert len(seen) == 1 and seen[0].startswith("UPDATE jobs") and "RETURNING" in seen[0], seen
        store.request_cancel(job.id)
        assert store.beat(job.id, key, 0.5, "half") == (True, True)
        assert store.beat(job.id, "job-other-9", 0.5, "half") == (False, False)  # superseded
    finally:
        event.remove(store.engine, "before_cursor_execute", listener)
    j = store.get(job.id)
    assert j.progress == 0.5 and j.message == "half" and (utcnow() - j.heartbeat_at).total_seconds() < 5


class _StoppedSlot:
    """A pool worker process stopped (SIGSTOP) inside its heartbeat transaction; killing it
    ends that transaction (SQLite drops a dead process's lock)."""
    dead = False
    address = "local-0-1234"

    def __init__(self, frozen_conn: sqlite3.Connection):
        self.frozen_conn = frozen_conn
        self.killed = False

    def stopped(self) -> bool:
        return not self.killed

    def kill(self) -> None:
        self.killed = True
        self.frozen_conn.rollback()


def test_a_pool_worker_frozen_holding_the_write_lock_is_killed_before_the_requeue_waits_on_it(tmp_path):
    """The pool engine (embedded default) likewise: its stale job's stopped process is killed
    before the requeue is written, or the requeue waits out the busy timeout behind the lock
    and fails the turn (the kill came only after it, at the next 2 s refresh)."""
    from backend.jobs.pool import PoolEngine, _Run
    db = tmp_path / "trackvib.db"
    store, job, key = _stale_job(db)
    frozen = sqlite3.connect(db, timeout=0, isolation_level=None, check_same_thread=False)
    frozen.execute("BEGIN IMMEDIATE")
    frozen.execute("UPDATE jobs SET progress = 0.5 WHERE id = ?", (job.id,))
    eng = PoolEngine(Settings(data_dir=tmp_path, heartbeat_timeout=4), store)
    run = _Run(key)
    run.slot = slot = _StoppedSlot(frozen)
    eng.futures[job.id] = run
    th, errors = _reconcile_in_thread(eng)
    try:
        assert not th.is_alive(), "the reconciler waited on the frozen worker's lock without killing it"
        assert not errors, errors
        assert slot.killed
        j = store.get(job.id)
        assert j.state == "queued" and "no heartbeat from worker" in j.message, (j.state, j.message)
    finally:
        _release(frozen, th)
