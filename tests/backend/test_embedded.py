"""The embedded defaults: local user, loopback-only without keys, queue limit 429, static
frontend at /, keys stored hashed. These use the app without starting the engine (nothing
is dispatched, so queued jobs stay queued)."""
from __future__ import annotations

import sqlite3

import pytest
from fastapi.testclient import TestClient

from backend.app import create_app
from backend.core.settings import Settings
from tests.backend.conftest import base_scenario


@pytest.fixture
def quiet_app(tmp_path):
    front = tmp_path / "front"
    front.mkdir()
    (front / "index.html").write_text("<!doctype html><title>TrackVib</title>")
    s = Settings(data_dir=tmp_path / "data", queue_limit=3, frontend_dir=front, request_workers=1)
    app = create_app(s, start_engine=False)
    with TestClient(app, base_url="http://127.0.0.1") as c:  # key-less mode answers to loopback names only
        yield c, s


def test_loopback_default_needs_no_key_and_other_hosts_do():
    assert Settings().host == "127.0.0.1" and not Settings().keys_required
    assert Settings(host="0.0.0.0").keys_required and Settings(host="192.168.1.5").keys_required
    assert not Settings(host="::1").keys_required
    assert Settings(host="0.0.0.0", require_keys=False).keys_required is False  # explicit opt-out only
    assert Settings().database_url.startswith("sqlite:///") and Settings().embedded


def test_local_user_and_queue_limit_429(quiet_app):
    c, s = quiet_app
    for _ in range(3):
        assert c.post("/api/v1/jobs", json={"scenario": base_scenario()}).status_code == 202
    r = c.post("/api/v1/jobs", json={"scenario": base_scenario()})
    assert r.status_code == 429 and int(r.headers["retry-after"]) > 0 and "queue" in r.json()["detail"]
    jobs = c.get("/api/v1/jobs").json()["jobs"]
    assert len(jobs) == 3 and all(j["state"] == "queued" for j in jobs)  # nothing lost, nothing extra
    # cancelling a job the engine never saw is immediate, and frees a queue place
    assert c.delete(f"/api/v1/jobs/{jobs[0]['id']}").json()["state"] == "cancelled"
    assert c.post("/api/v1/jobs", json={"scenario": base_scenario()}).status_code == 202


def test_static_frontend_served_at_root(quiet_app):
    c, _ = quiet_app
    r = c.get("/")
    assert r.status_code == 200 and "<title>TrackVib</title>" in r.text
    assert c.get("/api/v1/schema").status_code == 200  # the API is not shadowed


def test_keys_are_stored_hashed(tmp_path):
    from backend.jobs.store import Store, hash_key
    db = tmp_path / "k.db"
    st = Store(f"sqlite:///{db}")
    u, key = st.add_user("carol")
    assert st.user_by_key(key).name == "carol" and st.user_by_key(key + "x") is None
    with pytest.raises(ValueError, match="exists"):
        st.add_user("carol")
    raw = b"".join(p.read_bytes() for p in tmp_path.glob("k.db*"))  # database and WAL
    assert key.encode() not in raw
    rows = sqlite3.connect(db).execute("select key_hash from users").fetchall()
    assert rows == [(hash_key(key),)]
    assert sqlite3.connect(db).execute("pragma journal_mode").fetchone()[0] == "wal"


def test_worker_config_has_no_database_url_the_nannies_get_it():
    """A secret stays out of task payloads (the scheduler keeps them in clear)."""
    import json

    from backend.jobs.task import _masked
    s = Settings(db_url="postgresql://tv:s3cret@db:5432/tv")
    cfg = json.dumps(s.worker_config())
    assert "s3cret" not in cfg and "postgresql" not in cfg and "db_url" not in cfg
    assert s.worker_env() == {"TRACKVIB_DB_URL": "postgresql+psycopg://tv:s3cret@db:5432/tv"}
    assert "s3cret" not in _masked(s.database_url) and "db:5432/tv" in _masked(s.database_url)


def test_a_worker_opens_its_own_database_and_says_when_the_job_is_not_in_it(tmp_path, monkeypatch):
    from backend.jobs.store import Store
    from backend.jobs.task import execute_job, worker_store
    data = tmp_path / "data"
    data.mkdir()
    main = Store(Settings(data_dir=data).database_url)
    other = tmp_path / "other.db"
    Store(f"sqlite:///{other}")
    u = main.ensure_user("w")
    job = main.submit(u.id, "receptance", "{}", "h")
    key = main.mark_dispatched(job.id)
    cfg = Settings(data_dir=data).worker_config()
    monkeypatch.setenv("TRACKVIB_DB_URL", f"sqlite:///{other}")  # a worker set up for another database
    with pytest.raises(RuntimeError, match="not in this worker's database .*other.db.*TRACKVIB_DB_URL"):
        execute_job(job.id, key, cfg)
    assert main.get(job.id).state == "queued" and main.get(job.id).attempts == 0  # nothing written
    monkeypatch.delenv("TRACKVIB_DB_URL")
    assert worker_store(cfg["data_dir"]).url == main.url  # without it: the SQLite file of the data dir
    assert execute_job(job.id, key, cfg) == "failed"  # claimed there ("{}" is no scenario), and recorded
    j = main.get(job.id)
    assert j.state == "failed" and j.attempts == 1 and "ValidationError" in j.message


def test_a_workers_end_datagram_wakes_the_long_poll_waiters_of_that_job_only():
    """The worker's datagram after it recorded an outcome (backend/jobs/task.py notify_end)
    reaches the API's waiters of that job directly, not through Dask's four hand-overs; a
    task without the API's address (scale-out: workers on other hosts) sends nothing."""
    import asyncio

    from backend.jobs.engine import Notifier
    from backend.jobs.task import notify_end

    async def run():
        n = Notifier()
        host, port = await n.listen()
        assert host == "127.0.0.1" and port > 0  # loopback only
        try:
            mine, other = n.register("job1"), n.register("job2")
            notify_end({"notify": [host, port]}, "job1")
            await asyncio.wait_for(mine, 5.0)
            await asyncio.sleep(0.05)
            assert not other.done()
            notify_end({}, "job2")  # no address: nothing sent, nothing raised
            notify_end({"notify": [host, 9]}, "job2")  # a port nobody listens on: nothing raised
            await asyncio.sleep(0.05)
            assert not other.done()
        finally:
            n.close()
    # in a thread of its own: a browser test before it on the same xdist worker leaves
    # playwright's event loop running in this thread (asyncio.run refuses to nest)
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(1) as ex:
        ex.submit(asyncio.run, run()).result(timeout=30)


def test_the_embedded_api_listens_for_the_workers_end_datagrams(quiet_app):
    c, s = quiet_app
    addr = c.app.state.engine.notifier.address
    assert addr is not None and addr[0] == "127.0.0.1"
