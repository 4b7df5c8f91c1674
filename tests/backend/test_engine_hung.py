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

from sqlalchemy import update

from backend.core.settings import Settings
from backend.jobs.engine import Engine
from backend.jobs.models import Job, utcnow
from backend.jobs.store import Store

FROZEN, HEALTHY = "tcp://127.0.0.1:1001", "tcp://127.0.0.1:1002"


class _Future:
    def __init__(self, key):
        self.key = key


class _Client:
    """The calls the reconciler and the retirement make; restarting the frozen worker ends
    the transaction it was stopped in (the nanny kills the process)."""

    def __init__(self, frozen_conn: sqlite3.Connection):
        self.frozen_conn = frozen_conn
        self.restarted: list[str] = []
        self.cancelled: list[str] = []

    def cancel(self, futs, force=False):
        self.cancelled += [f.key for f in futs]

    def restart_workers(self, workers, timeout=30, raise_for_error=True):
        self.restarted += list(workers)
        time.sleep(0.3)  # the nanny's kill takes a moment
        self.frozen_conn.rollback()  # the process died: SQLite drops its open transaction and lock
        return {w: "OK" for w in workers}

    def run_on_scheduler(self, *a, **k):
        raise AssertionError("the nanny restart succeeded: no removal expected")


def test_a_worker_frozen_holding_the_write_lock_is_retired_before_the_requeue_waits_on_it(tmp_path):
    db = tmp_path / "trackvib.db"
    store = Store(f"sqlite:///{db}")
    user, _ = store.add_user("alice")
    job = store.submit(user.id, "receptance", "{}", "h")
    key = store.mark_dispatched(job.id)
    assert store.claim(job.id, key, FROZEN, 1234, max_attempts=3) is not None
    with store.Session.begin() as s:  # the last heartbeat that got through, 10 s ago
        s.execute(update(Job).where(Job.id == job.id).values(heartbeat_at=utcnow() - timedelta(seconds=10)))

    # the frozen worker: stopped inside its next heartbeat, between the UPDATE and the COMMIT
    frozen = sqlite3.connect(db, timeout=0, isolation_level=None, check_same_thread=False)
    frozen.execute("BEGIN IMMEDIATE")
    frozen.execute("UPDATE jobs SET progress = 0.5 WHERE id = ?", (job.id,))

    settings = Settings(data_dir=tmp_path, heartbeat_timeout=4, dask_scheduler_address="tcp://127.0.0.1:1")
    eng = Engine(settings, store)
    eng.client = _Client(frozen)
    eng.futures[job.id] = _Future(key)
    eng.worker_addresses = {FROZEN, HEALTHY}
    now = time.monotonic()
    eng._dask_seen = {FROZEN: (100.0, now - 10.0), HEALTHY: (200.0, now)}  # FROZEN silent 10 s
    assert eng.frozen(FROZEN) and not eng.frozen(HEALTHY)

    errors: list[BaseException] = []

    def reconcile():
        try:
            eng._reconcile()
        except BaseException as exc:  # reported below
            errors.append(exc)

    t0 = time.monotonic()
    th = threading.Thread(target=reconcile, daemon=True)
    th.start()
    th.join(15)  # well under SQLite's 30 s busy timeout, which the old order waited out
    took = time.monotonic() - t0
    try:
        assert not th.is_alive(), "the reconciler waited on the frozen worker's lock without retiring it"
        assert not errors, errors
        assert eng.client.restarted == [FROZEN]
        assert eng.client.cancelled == [key]
        j = store.get(job.id)
        assert j.state == "queued" and j.engine_key is None, (j.state, j.message)
        assert "no heartbeat from worker" in j.message, j.message
        assert took < 10, took
        # and no job is placed on it meanwhile: the healthy worker only
        free, place, _ = eng._room()
        assert place == {"workers": [HEALTHY], "allow_other_workers": False}, place
    finally:
        try:
            frozen.rollback()
        except sqlite3.Error:
            pass
        th.join(40)
        frozen.close()
