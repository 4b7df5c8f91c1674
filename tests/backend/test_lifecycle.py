"""Job lifecycle under unlucky operations (issue 18), against real processes: graceful
restarts during a job, two API processes on one PostgreSQL database, a frozen (SIGSTOPped)
worker. Each starts its own processes; the session's shared cluster is not disturbed."""
from __future__ import annotations

import os
import signal
import subprocess
import time

import httpx
import pytest

from backend.jobs.store import Store
from tests.backend.conftest import DASK, ROOT, base_scenario, child_env, external_cluster, free_port
from tests.backend.test_faults import post, wait_state

pytestmark = pytest.mark.slow
DONE = ("succeeded", "failed", "cancelled")


def test_three_graceful_restarts_during_one_job_do_not_fail_it(server_factory, tmp_path):
    """Was: 'worker lost 3 time(s)' after three restarts though no worker was lost."""
    data = tmp_path / "data"
    srv = server_factory(TRACKVIB_DATA_DIR=data, TRACKVIB_WORKERS=1, TRACKVIB_MAX_ATTEMPTS=3).start()
    jid = post(srv.url, base_scenario(steps=40, dt=0.1))  # 4 s
    store = Store(f"sqlite:///{(data / 'trackvib.db').resolve()}")
    for i in range(3):
        assert wait_state(srv.url, jid, ("running",), 40)["state"] == "running"
        srv.stop(signal.SIGTERM)
        j = store.get(jid)
        assert j.state == "interrupted" and j.attempts == 0, (i, j.state, j.attempts)
        srv.start()
    j = wait_state(srv.url, jid, DONE, 60)
    assert j["state"] == "succeeded" and j["attempts"] == 1, j


def _health(url):
    return httpx.get(url + "/api/v1/health", timeout=10).json()


def test_two_api_processes_on_one_database_run_every_job(server_factory, fresh_pg, tmp_path):
    """Was: each reconciler re-queued the other's jobs, 5/5 failed within 6 s. Now one engine
    holds the lease, the other is standby and takes over when the first dies."""
    with external_cluster(tmp_path, fresh_pg) as addr:  # workers of this database (their own URL)
        _two_api_processes(server_factory, fresh_pg, addr, tmp_path)


def _two_api_processes(server_factory, fresh_pg, addr, tmp_path):
    env = dict(TRACKVIB_DB_URL=fresh_pg, TRACKVIB_DATA_DIR=tmp_path / "data", DASK_SCHEDULER_ADDRESS=addr,
               TRACKVIB_ENGINE_LEASE_TTL=3, TRACKVIB_HEARTBEAT_TIMEOUT=8, TRACKVIB_CONCURRENCY=2)
    a = server_factory(**env).start()
    b = server_factory(**env).start()
    roles = {_health(a.url)["engine_role"], _health(b.url)["engine_role"]}
    assert roles == {"active", "standby"}, roles
    ids = [(s.url, post(s.url, base_scenario(steps=3, dt=0.05, i=i))) for i in range(5) for s in (a, b)]
    for url, jid in ids:
        j = wait_state(url, jid, DONE, 60)
        assert j["state"] == "succeeded" and j["attempts"] == 1, j
    active, standby = (a, b) if _health(a.url)["engine_role"] == "active" else (b, a)
    jid = post(standby.url, base_scenario(steps=60, dt=0.1))  # 6 s, runs on the active engine
    assert wait_state(standby.url, jid, ("running",), 30)["state"] == "running"
    os.killpg(active.proc.pid, signal.SIGKILL)  # the active API dies without a word
    active.proc.wait(10)
    end = time.monotonic() + 20
    while _health(standby.url)["engine_role"] != "active" and time.monotonic() < end:
        time.sleep(0.3)
    assert _health(standby.url)["engine_role"] == "active"
    j = wait_state(standby.url, jid, DONE, 90)
    assert j["state"] == "succeeded", j  # re-queued by the new holder and finished


def test_a_sigstopped_worker_is_avoided_and_restarted(server_factory, tmp_path):
    """Was: the re-queued job went back to the frozen worker (Dask still counted it alive)
    and waited 170 s while another worker was idle."""
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = child_env()
    procs = []

    def spawn(args, log):
        p = subprocess.Popen(args, env=env, cwd=ROOT, stdout=open(tmp_path / log, "ab"), stderr=subprocess.STDOUT,
                             start_new_session=True)
        procs.append(p)
        return p
    stopped = None
    try:
        spawn([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], "s.log")
        time.sleep(1.5)
        for i in range(2):
            spawn([DASK, "worker", addr, "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1",
                   "--name", f"w{i}"], f"w{i}.log")
        data = tmp_path / "data"
        srv = server_factory(TRACKVIB_DATA_DIR=data, DASK_SCHEDULER_ADDRESS=addr, TRACKVIB_HEARTBEAT_TIMEOUT=4,
                             TRACKVIB_HEARTBEAT_INTERVAL=0.5).start()
        end = time.monotonic() + 30
        while _health(srv.url)["workers"] < 2 and time.monotonic() < end:
            time.sleep(0.3)
        store = Store(f"sqlite:///{(data / 'trackvib.db').resolve()}")
        jid = post(srv.url, base_scenario(steps=60, dt=0.1))  # 6 s: long enough to be seen running under load
        assert wait_state(srv.url, jid, ("running",), 30)["state"] == "running"
        first = store.get(jid)
        stopped = first.worker_pid
        os.kill(stopped, signal.SIGSTOP)
        t0 = time.monotonic()
        j = wait_state(srv.url, jid, DONE, 60)
        took = time.monotonic() - t0
        assert j["state"] == "succeeded", j
        assert store.get(jid).worker != first.worker  # ran elsewhere
        assert took < 40, took  # heartbeat timeout 4 s + a 6 s run + dispatch; was 170 s
        j2 = wait_state(srv.url, post(srv.url, base_scenario(steps=2, dt=0.05)), DONE, 40)
        assert j2["state"] == "succeeded" and store.get(j2["id"]).worker != first.worker
    finally:
        if stopped:
            try:
                os.kill(stopped, signal.SIGCONT)
            except ProcessLookupError:
                pass
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
