"""Fixtures of the service tests: an in-process app on a LocalCluster, real uvicorn
processes, real ``dask scheduler``/``dask worker`` processes and a fresh PostgreSQL schema."""
from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path
from typing import Optional

import httpx
import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
PG_BASE = "postgresql+psycopg://postgres@127.0.0.1:5432/test"

from solvers.presets import get_preset  # noqa: E402


def base_scenario(**double) -> dict:
    """The Solares preset with the job double's parameters (kind receptance)."""
    d = get_preset("solares-feve").model_dump(mode="json")
    d["analysis"] = {"kind": "receptance"}
    d["description"] = json.dumps(double)
    return d


def sweep_scenario(values, **double) -> dict:
    d = base_scenario(**double)
    d["analysis"] = {"kind": "sweep", "parameter": "track.ballast.stiffness", "values": list(values),
                     "base_kind": "receptance"}
    return d


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def quiet_dask_env() -> dict:
    """``DASK_*`` variables of the service's own defaults for its embedded cluster
    (backend/jobs/engine.py ``EMBEDDED_DASK_DEFAULTS``: no statistical profiler, the event-loop
    tick each 250 ms, not 20, the system monitor each 2 s, the memory monitor each 250 ms), for
    the real ``dask scheduler``/``dask worker`` processes the tests start, which otherwise run
    Dask's own defaults. Diagnostics only: no heartbeat, timeout or scheduling setting moves.
    Idle, a scheduler and two workers took 2.22 and 2.37 CPU-s per 30 s with Dask's defaults,
    0.44 and 0.45 with these (``external_cluster``, two rounds alternated, nice 10, load ~6;
    issue 17): the session's cluster idles between its tests and under the PostgreSQL API's.
    A variable already set in the environment is kept."""
    from backend.jobs.engine import EMBEDDED_DASK_DEFAULTS

    out: dict = {}

    def walk(d, path):
        for k, v in d.items():
            if isinstance(v, dict):
                walk(v, path + [k])
            else:
                out["DASK_" + "__".join(x.upper().replace("-", "_") for x in path + [k])] = str(v)
    walk(EMBEDDED_DASK_DEFAULTS, [])
    return {k: v for k, v in out.items() if k not in os.environ}


def child_env(**extra) -> dict:
    env = dict(os.environ)
    env.update(quiet_dask_env())
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(HERE), env.get("PYTHONPATH", "")])
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env["TRACKVIB_ANALYSIS_MODULES"] = '["jobdouble"]'
    env.update({k: str(v) for k, v in extra.items()})
    return env


def wait_health(url: str, timeout: float = 40, proc=None) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"server exited with {proc.returncode}")
        try:
            r = httpx.get(url + "/api/v1/health", timeout=2)
            if r.status_code == 200 and r.json()["status"] == "ok" and r.json()["workers"] > 0:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.3)
    raise RuntimeError(f"{url} not healthy after {timeout} s")


class Server:
    """A real ``trackvib serve`` (uvicorn) subprocess."""

    def __init__(self, tmp: Path, **env):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        # one request process, not the default two, unless a test asks: these tests send their
        # requests one at a time, and each process costs ~1.5 CPU-s of imports at every start
        # (issue 17: a restart test starts its server four times)
        env.setdefault("TRACKVIB_REQUEST_WORKERS", 1)
        self.env = child_env(TRACKVIB_PORT=self.port, **env)
        self.log = tmp / f"server-{self.port}.log"
        self.proc = None

    def start(self):
        self.proc = subprocess.Popen([sys.executable, "-m", "backend.service_cli", "serve", "--log-level", "warning"],
                                     cwd=ROOT, env=self.env, stdout=open(self.log, "ab"), stderr=subprocess.STDOUT,
                                     start_new_session=True)
        wait_health(self.url, proc=self.proc)
        return self

    def stop(self, sig=signal.SIGTERM, timeout: float = 30):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        if self.proc is not None:  # leftovers of the process group (LocalCluster nannies)
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


@pytest.fixture
def server_factory(tmp_path):
    made = []

    def make(**env):
        s = Server(tmp_path, **env)
        made.append(s)
        return s
    yield make
    for s in made:
        s.stop()


def _pg_schema():
    """A fresh schema in database ``test``: yields its URL, drops it afterwards."""
    import sqlalchemy as sa
    schema = f"tv_{uuid.uuid4().hex[:10]}"
    eng = sa.create_engine(PG_BASE)
    try:
        with eng.begin() as c:
            c.execute(sa.text(f"CREATE SCHEMA {schema}"))
    except Exception as exc:  # pragma: no cover
        pytest.skip(f"PostgreSQL on 127.0.0.1:5432 unavailable: {exc}")
    yield f"{PG_BASE}?options=-csearch_path%3D{schema}"
    with eng.begin() as c:
        c.execute(sa.text(f"DROP SCHEMA {schema} CASCADE"))
    eng.dispose()


@pytest.fixture(scope="session")
def pg_url():
    """The session's schema (the ``pg_server`` API's database: its engine takes queued jobs)."""
    yield from _pg_schema()


@pytest.fixture
def fresh_pg():
    """A schema of this test alone: no running engine dequeues its jobs (``pg_url``'s does)."""
    yield from _pg_schema()


#: the ``dask`` command of the interpreter running the tests (the venv's), whether or not
#: its bin directory is on PATH (``make test`` calls .venv/bin/python without activating)
DASK = str(Path(sys.executable).with_name("dask")) if Path(sys.executable).with_name("dask").exists() else "dask"


@contextlib.contextmanager
def external_cluster(tmp: Path, db_url: Optional[str] = None, n: int = 2):
    """Real ``dask scheduler`` + ``n`` ``dask worker --nthreads 1`` processes on loopback;
    yields the scheduler address. The workers open the database of their own environment
    (``db_url``: TRACKVIB_DB_URL; None: the SQLite file in the jobs' data dir), as in the
    compose deployment: the URL is not in the tasks' arguments, and the scheduler does not get it."""
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = child_env()
    env.pop("TRACKVIB_DB_URL", None)
    procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, cwd=ROOT, stdout=open(tmp / "sched.log", "wb"),
                              stderr=subprocess.STDOUT, start_new_session=True)]
    wenv = dict(env, **({"TRACKVIB_DB_URL": db_url} if db_url else {}))
    try:
        time.sleep(1.5)
        for i in range(n):
            procs.append(subprocess.Popen([DASK, "worker", addr, "--nthreads", "1", "--nworkers", "1",
                                           "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{i}"],
                                          env=wenv, cwd=ROOT, stdout=open(tmp / f"worker{i}.log", "wb"),
                                          stderr=subprocess.STDOUT, start_new_session=True))
        from distributed import Client
        with Client(addr, timeout=30) as c:
            c.wait_for_workers(n, timeout=40)
        yield addr
    finally:
        for p in reversed(procs):
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for p in procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


@pytest.fixture(scope="session")
def dask_cluster(pg_url, tmp_path_factory):
    """The session's external cluster; its workers serve the ``pg_url`` database."""
    with external_cluster(tmp_path_factory.mktemp("dask"), pg_url) as addr:
        yield addr


@pytest.fixture(scope="session")
def pg_server(dask_cluster, pg_url, tmp_path_factory):
    """The API on PostgreSQL with the external scheduler, keys required (user 'ci')."""
    tmp = tmp_path_factory.mktemp("pgapi")
    env = child_env(TRACKVIB_DB_URL=pg_url, TRACKVIB_DATA_DIR=tmp / "data")
    out = subprocess.run([sys.executable, "-m", "backend.service_cli", "users", "add", "ci"], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    key = out.stdout.strip()
    assert key.startswith("tv_") and "shown once" in out.stderr
    srv = Server(tmp, TRACKVIB_DB_URL=pg_url, TRACKVIB_DATA_DIR=tmp / "data", DASK_SCHEDULER_ADDRESS=dask_cluster,
                 TRACKVIB_REQUIRE_KEYS="true", TRACKVIB_HEARTBEAT_TIMEOUT=8, TRACKVIB_CONCURRENCY=2)
    srv.start()
    yield {"url": srv.url, "key": key, "db": pg_url, "env": env, "scheduler": dask_cluster}
    srv.stop()


# ------------------------------------------------------------------ in-process app
@pytest.fixture(scope="session")
def app_env(tmp_path_factory):
    """The app in-process (TestClient) on the embedded engine's 2 workers (the pool engine by
    default, a LocalCluster with ``TRACKVIB_ENGINE=dask``), keys required,
    with users alice and bob."""
    from fastapi.testclient import TestClient

    from backend.app import create_app
    from backend.core.settings import Settings
    data = tmp_path_factory.mktemp("data")
    s = Settings(data_dir=data, workers=2, require_keys=True, analysis_modules=["jobdouble"],
                 heartbeat_interval=0.3, heartbeat_timeout=20, cancel_grace=2.0, upload_limit=200_000,
                 poll_interval=0.1, validation_ttl=3600)
    app = create_app(s)
    with TestClient(app) as client:
        store = app.state.store
        _, ka = store.add_user("alice")
        _, kb = store.add_user("bob")
        yield {"client": client, "app": app, "settings": s, "alice": {"X-API-Key": ka}, "bob": {"X-API-Key": kb}}


def wait_job(client, job_id, headers, timeout=30) -> dict:
    end = time.monotonic() + timeout
    while True:
        j = client.get(f"/api/v1/jobs/{job_id}", params={"wait": 5}, headers=headers).json()
        if j["state"] in ("succeeded", "failed", "cancelled") or time.monotonic() > end:
            return j
