"""The embedded pool engine (backend/jobs/pool.py): chosen by the settings, and the guarantees of
its own code that the shared engine tests (test_api, test_faults, test_lifecycle) do not reach:
the cancel channel's run serials and a frozen (SIGSTOPped) worker."""
from __future__ import annotations

import os
import signal
import time

import pytest
from fastapi.testclient import TestClient

from backend.app import create_app
from backend.core.settings import Settings
from backend.jobs.engine import Engine
from backend.jobs.pool import make_engine
from backend.jobs.store import Store
from tests.backend.conftest import base_scenario


def test_embedded_mode_runs_on_the_pool_unless_dask_is_asked_for(tmp_path, monkeypatch):
    from backend.jobs.pool import PoolEngine
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}")
    monkeypatch.delenv("TRACKVIB_ENGINE", raising=False)
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    assert Settings(data_dir=tmp_path).engine == "pool"
    assert type(make_engine(Settings(data_dir=tmp_path), store)) is PoolEngine
    monkeypatch.setenv("TRACKVIB_ENGINE", "dask")
    assert type(make_engine(Settings(data_dir=tmp_path), store)) is Engine  # the LocalCluster, as before
    monkeypatch.setenv("TRACKVIB_ENGINE", "pool")
    ext = Settings(data_dir=tmp_path, dask_scheduler_address="tcp://127.0.0.1:8786")
    assert type(make_engine(ext, store)) is Engine  # an external cluster is always Dask's
    monkeypatch.setenv("TRACKVIB_ENGINE", "celery")
    with pytest.raises(ValueError, match="engine"):
        Settings(data_dir=tmp_path)


def test_a_cancel_reaches_only_the_run_it_was_meant_for():
    """The worker's cancel channel holds the serial of the run to stop: a cancel set for a run
    that has already ended does not stop the next run on that worker."""
    import multiprocessing

    from backend.jobs.pool import _CancelFlag
    value = multiprocessing.get_context("spawn").Value("q", 0, lock=False)
    first, second = _CancelFlag(value, 7), _CancelFlag(value, 8)
    assert not first.is_set() and not second.is_set()
    value.value = 7
    assert first.is_set() and not second.is_set()


@pytest.mark.slow  # an app with its own worker process, frozen and replaced: ~15 s
def test_a_sigstopped_pool_worker_loses_its_job_and_is_replaced(tmp_path):
    """A worker process that is stopped (SIGSTOP) stops heartbeating: after heartbeat_timeout
    its job is re-queued, the frozen process is killed and a new one runs the job to the end
    (second attempt)."""
    s = Settings(data_dir=tmp_path / "data", workers=1, analysis_modules=["jobdouble"], request_workers=1,
                 poll_interval=0.1, heartbeat_interval=0.3, heartbeat_timeout=3.0)
    app = create_app(s)
    with TestClient(app, base_url="http://127.0.0.1") as c:
        engine = app.state.engine
        (slot,) = engine.slots
        j = c.post("/api/v1/jobs", json={"scenario": base_scenario(steps=30, dt=0.1)}).json()
        end = time.monotonic() + 30
        while c.get(f"/api/v1/jobs/{j['id']}").json()["state"] != "running":
            assert time.monotonic() < end
            time.sleep(0.05)
        r = _final_with_worker_stopped(c, slot.proc.pid, j["id"])
        assert r["state"] == "succeeded" and r["attempts"] == 2, r
        new = engine.slots[0]
        assert new is not slot and not slot.proc.is_alive()
        assert app.state.store.get(j["id"]).worker == new.address


def _final_with_worker_stopped(c, pid: int, job_id: str | None = None, submit: dict | None = None) -> dict:
    """SIGSTOP the worker ``pid``, then (``submit``: post that scenario first) wait up to 90 s
    for the job to end; the stopped process is killed whatever happens (the test's own)."""
    os.kill(pid, signal.SIGSTOP)
    try:
        if submit is not None:
            job_id = c.post("/api/v1/jobs", json={"scenario": submit}).json()["id"]
        end = time.monotonic() + 90
        while True:
            r = c.get(f"/api/v1/jobs/{job_id}", params={"wait": 5}).json()
            if r["state"] in ("succeeded", "failed", "cancelled") or time.monotonic() > end:
                return r
    finally:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


class _FakeSlot:
    dead = False

    def __init__(self):
        self.sent = []

    def send(self, msg):
        self.sent.append(msg)


def test_a_part_whose_worker_died_runs_again_and_fails_after_three_deaths():
    """A fan-out part whose worker died goes back to the pending parts (or straight to the
    coordinator when it waits for work); at the third death the coordinator gets the part's
    failure, as Dask's KilledWorker after its allowed failures, so the job cannot kill workers
    for ever."""
    from backend.jobs.pool import PART_DEATHS, _Fanout
    coord = _FakeSlot()
    fo = _Fanout(coord, 5, "j1", [(0, "p0", "cp0"), (1, "p1", "cp1")], [])
    fo.pending.clear()  # both handed out
    fo.requeue(1)
    assert list(fo.pending) == [(1, "p1", "cp1")] and coord.sent == []
    fo.pending.clear()
    fo.coordinator_waiting = True
    fo.requeue(1)
    assert coord.sent == [("give", 1)] and not fo.pending and not fo.coordinator_waiting
    assert PART_DEATHS == 3
    fo.requeue(1)
    (what, i, ok, text), = coord.sent[1:]
    assert (what, i, ok) == ("result", 1, False) and "KilledWorker" in text and "3 times" in text
    assert not fo.pending


@pytest.mark.slow  # an app with its own worker process, frozen while idle and replaced: ~15 s
def test_an_idle_sigstopped_pool_worker_is_replaced_and_the_job_sent_to_it_runs(tmp_path):
    """A worker stopped while it holds no job has no heartbeat to time out: the engine sees the
    stopped process itself, sends it nothing more, and after half the heartbeat timeout (at
    least 2 s) kills and replaces it; a job submitted meanwhile runs on the new process."""
    s = Settings(data_dir=tmp_path / "data", workers=1, analysis_modules=["jobdouble"], request_workers=1,
                 poll_interval=0.1, heartbeat_interval=0.3, heartbeat_timeout=3.0)
    app = create_app(s)
    with TestClient(app, base_url="http://127.0.0.1") as c:
        engine = app.state.engine
        (slot,) = engine.slots
        r = _final_with_worker_stopped(c, slot.proc.pid, submit=base_scenario(steps=2, dt=0.05))
        assert r["state"] == "succeeded" and r["attempts"] == 1, r
        assert engine.slots[0] is not slot and not slot.proc.is_alive()
        assert app.state.store.get(r["id"]).worker == engine.slots[0].address


def test_a_succeeded_run_costs_no_requeue_check_and_a_skipped_one_is_requeued(tmp_path):
    """The task reports "succeeded" only after its outcome update matched, so the engine does not
    read the row again for it (the read ran in the API process just as the job's long poll
    answered, issue 16); a run that ended without an outcome ("skipped") is still re-queued."""
    from backend.jobs.pool import PoolEngine, _Run
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}")
    user = store.ensure_user("u")
    eng = PoolEngine(Settings(data_dir=tmp_path), store)
    calls = []
    real = store.requeue_or_fail
    store.requeue_or_fail = lambda *a, **k: calls.append(a) or real(*a, **k)
    jobs = {}
    for what in ("succeeded", "skipped"):
        j = store.admit(user.id, "receptance", "{}", what, queue_limit=10, user_limit=10, dispatch=True)
        assert store.claim(j.id, j.engine_key, "local-0-1", 1, 3) is not None
        if what == "succeeded":
            assert store.finish(j.id, j.engine_key, "succeeded", "done")
        run = _Run(j.engine_key)
        run.outcome = ("done", 1, j.id, what)
        eng.futures[j.id] = run
        eng._ended.append(j.id)
        jobs[what] = j.id
    eng._collect()
    assert [c[0] for c in calls] == [jobs["skipped"]]
    assert store.get(jobs["succeeded"]).state == "succeeded"
    skipped = store.get(jobs["skipped"])
    assert skipped.state == "queued" and "without an outcome" in skipped.message
    assert not eng.futures
