"""The embedded cluster's workers: ready before their first job, and on the API's database.

Each test starts an app of its own (a LocalCluster of one worker): what is checked is the
state of fresh and restarted worker processes, which the session's shared app has long lost."""
from __future__ import annotations

import sys
import time

import pytest
from fastapi.testclient import TestClient

from backend.app import create_app
from backend.core.settings import Settings
from tests.backend.conftest import base_scenario

#: What a worker imports to run a job: the analyses (built-in and the plug-in, the test double).
NEEDED = ("solvers.passage", "solvers.sweep", "solvers.results", "jobdouble", "backend.jobs.task")


def _imported(names=NEEDED) -> list[str]:
    return [m for m in names if m in sys.modules]


def _app(tmp_path, **kw):
    s = Settings(data_dir=tmp_path / "data", workers=1, analysis_modules=["jobdouble"], request_workers=1,
                 poll_interval=0.1, heartbeat_interval=0.3, **kw)
    return create_app(s), s


@pytest.mark.slow  # an app with its own LocalCluster: 10.5 CPU-s of the fast tier (issue 17)
def test_workers_import_the_analyses_before_they_take_a_job_also_after_a_restart(tmp_path):
    """Was: a worker imported the solvers at its first job, so the first job of a fresh cluster and
    the first one on a worker restarted after a cancel waited for the imports (a long poll of a
    0.5 s job took 11.8 s on a loaded machine). Now a worker plug-in imports them on every worker
    (the engine waits for that at its start), and a restarted one starts them when it registers.
    The Dask engine (``engine="dask"``); the pool engine's workers: the next test."""
    app, s = _app(tmp_path, engine="dask")
    with TestClient(app, base_url="http://127.0.0.1") as c:
        engine = app.state.engine
        seen = engine.client.run(_imported)
        assert seen and all(v == list(NEEDED) for v in seen.values()), seen
        (addr,) = seen
        assert engine.client.restart_workers([addr], timeout=120)[addr] == "OK"
        engine.client.wait_for_workers(1, timeout=60)
        end = time.monotonic() + 90  # the restarted process imports too, without a job (in a thread)
        while True:
            seen = engine.client.run(_imported)
            if all(v == list(NEEDED) for v in seen.values()) or time.monotonic() > end:
                break
            time.sleep(0.5)
        assert all(v == list(NEEDED) for v in seen.values()), seen
        t0 = time.monotonic()
        j = c.post("/api/v1/jobs", json={"scenario": base_scenario(steps=10, dt=0.05)}).json()
        r = c.get(f"/api/v1/jobs/{j['id']}", params={"wait": 60}).json()
        assert r["state"] == "succeeded", r
        assert time.monotonic() - t0 < 10, r


@pytest.mark.slow  # an app with its own worker processes, one of them killed and replaced
def test_pool_workers_import_the_analyses_before_they_take_a_job_also_a_replaced_one(tmp_path):
    """The pool engine (embedded default): its workers import the analyses when they start (the
    engine waits for the first ones), and a worker that died is replaced by one that imports them
    too; a job on the replacement then starts without waiting for imports."""
    import os
    import signal
    app, s = _app(tmp_path)
    with TestClient(app, base_url="http://127.0.0.1") as c:
        engine = app.state.engine
        assert engine.kind == "pool"
        (slot,) = engine.slots
        assert slot.warm.is_set()  # before the app served its first request
        old = slot.proc.pid
        os.kill(old, signal.SIGKILL)
        end = time.monotonic() + 120
        while time.monotonic() < end and (engine.slots[0] is slot or not engine.slots[0].warm.is_set()):
            time.sleep(0.2)
        new = engine.slots[0]
        assert new is not slot and new.warm.is_set() and new.proc.pid != old
        assert c.get("/api/v1/health").json()["workers"] == 1
        t0 = time.monotonic()
        j = c.post("/api/v1/jobs", json={"scenario": base_scenario(steps=10, dt=0.05)}).json()
        r = c.get(f"/api/v1/jobs/{j['id']}", params={"wait": 60}).json()
        assert r["state"] == "succeeded", r
        assert time.monotonic() - t0 < 10, r
        assert app.state.store.get(j["id"]).worker == new.address == f"local-0-{new.proc.pid}"


@pytest.mark.slow  # an app with its own LocalCluster: 5.9 CPU-s of the fast tier (issue 17)
def test_a_worker_on_another_database_fails_the_job_naming_the_setting(tmp_path, monkeypatch):
    """Was: the worker's claim found no job (or no job table) in its own database, the task
    raised, and the engine re-queued the job; no start had counted against the attempt limit,
    so the job went round the queue forever. Now it fails at once and says why."""
    other = tmp_path / "other.db"  # an empty database: what a worker opens with a wrong URL
    monkeypatch.setattr(Settings, "worker_env", lambda self: {"TRACKVIB_DB_URL": f"sqlite:///{other}"})
    app, s = _app(tmp_path)
    with TestClient(app, base_url="http://127.0.0.1") as c:
        j = c.post("/api/v1/jobs", json={"scenario": base_scenario(steps=1, dt=0.01)}).json()
        end = time.monotonic() + 60
        while True:
            r = c.get(f"/api/v1/jobs/{j['id']}", params={"wait": 5}).json()
            if r["state"] in ("succeeded", "failed", "cancelled") or time.monotonic() > end:
                break
        assert r["state"] == "failed", r
        assert "TRACKVIB_DB_URL" in r["message"] and "not the API's database" in r["message"], r
        assert str(other) in r["message"] and r["attempts"] == 0, r
        assert app.state.store.get(j["id"]).dispatches == 1  # failed on the first round, not cycled


@pytest.mark.parametrize("tables", [True, False])
def test_execute_job_on_another_database_raises_wrong_database(tmp_path, monkeypatch, tables):
    from backend.jobs.store import Store
    from backend.jobs.task import WrongDatabase, execute_job
    data = tmp_path / "data"
    data.mkdir()
    main = Store(Settings(data_dir=data).database_url)
    other = tmp_path / "other.db"
    if tables:
        Store(f"sqlite:///{other}")
    job = main.submit(main.ensure_user("w").id, "receptance", "{}", "h")
    key = main.mark_dispatched(job.id)
    monkeypatch.setenv("TRACKVIB_DB_URL", f"sqlite:///{other}")
    with pytest.raises(WrongDatabase, match="other.db.*TRACKVIB_DB_URL"):
        execute_job(job.id, key, Settings(data_dir=data).worker_config())
    j = main.get(job.id)
    assert j.state == "queued" and j.attempts == 0  # nothing written to the API's database
