"""Faults against real processes: the API as a uvicorn subprocess (``trackvib serve``),
``dask scheduler`` and ``dask worker`` subprocesses, PostgreSQL on 127.0.0.1 (fresh schema)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import httpx
import pytest

from backend.client import metric_values
from backend.jobs.store import Store
from tests.backend.conftest import ROOT, base_scenario, child_env


def post(url, scenario, key=None):
    h = {"X-API-Key": key} if key else {}
    r = httpx.post(url + "/api/v1/jobs", json={"scenario": scenario}, headers=h, timeout=30)
    assert r.status_code == 202, r.text
    return r.json()["id"]


def wait_state(url, job_id, states, timeout, key=None):
    h = {"X-API-Key": key} if key else {}
    end = time.monotonic() + timeout
    while True:
        j = httpx.get(f"{url}/api/v1/jobs/{job_id}", params={"wait": 1}, headers=h, timeout=30).json()
        if j["state"] in states or time.monotonic() > end:
            return j
        time.sleep(0.1)


@pytest.mark.slow  # restarts real API/scheduler processes: 35-60 s on the loaded machine
def test_restart_with_jobs_queued_and_running_finishes_them(server_factory, tmp_path):
    data = tmp_path / "data"
    srv = server_factory(TRACKVIB_DATA_DIR=data, TRACKVIB_WORKERS=1, TRACKVIB_CONCURRENCY=1).start()
    # the first job runs 6 s: the test must see it running, and a state read every ~1 s (wait=1)
    # missed a 2 s run under load once the workers import the analyses before the first job
    ids = [post(srv.url, base_scenario(steps=60 if i == 0 else 20, dt=0.1, i=i)) for i in range(3)]  # one at a time
    j = wait_state(srv.url, ids[0], ("running",), 20)
    assert j["state"] == "running"
    srv.stop(signal.SIGTERM)  # graceful: the running job becomes interrupted, the others stay queued
    store = Store(f"sqlite:///{(data / 'trackvib.db').resolve()}")
    states = {i: store.get(i).state for i in ids}
    assert states[ids[0]] == "interrupted", states
    assert all(s in ("queued", "interrupted") for s in states.values()), states
    srv.start()
    for i in ids:
        j = wait_state(srv.url, i, ("succeeded", "failed", "cancelled"), 40)
        assert j["state"] == "succeeded", j
    # started before and after the restart; the start the shutdown interrupted is given back
    assert store.get(ids[0]).attempts == 1


@pytest.mark.slow  # restarts real API/scheduler processes: 35-60 s on the loaded machine
def test_service_killed_hard_requeues_on_restart(server_factory, tmp_path):
    data = tmp_path / "data"
    srv = server_factory(TRACKVIB_DATA_DIR=data, TRACKVIB_WORKERS=1).start()
    jid = post(srv.url, base_scenario(steps=60, dt=0.1))  # 6 s: long enough to be seen running under load
    assert wait_state(srv.url, jid, ("running",), 20)["state"] == "running"
    os.killpg(srv.proc.pid, signal.SIGKILL)  # API and its LocalCluster die without a word
    srv.proc.wait(10)
    store = Store(f"sqlite:///{(data / 'trackvib.db').resolve()}")
    assert store.get(jid).state == "running"  # what the dead service left behind
    srv.start()
    j = wait_state(srv.url, jid, ("succeeded", "failed"), 40)
    assert j["state"] == "succeeded" and j["attempts"] == 1, j  # the killed service's start is given back


def test_postgres_and_external_cluster_run_jobs(pg_server):
    url, key = pg_server["url"], pg_server["key"]
    h = httpx.get(url + "/api/v1/health").json()
    assert h["engine"] == pg_server["scheduler"] and h["workers"] == 2
    assert httpx.get(url + "/api/v1/jobs").status_code == 401
    jid = post(url, base_scenario(steps=3, dt=0.02), key)
    j = wait_state(url, jid, ("succeeded", "failed"), 30, key)
    assert j["state"] == "succeeded", j
    assert metric_values(j["metrics"])["undefined [-]"] is None  # NaN metric: null in JSON (PostgreSQL refuses NaN in json)
    assert Store(pg_server["db"], create=False).get(jid).state == "succeeded"  # the row is in PostgreSQL


def test_sigkill_of_the_worker_mid_job_reruns_it(pg_server):
    url, key = pg_server["url"], pg_server["key"]
    jid = post(url, base_scenario(steps=40, dt=0.1), key)  # 4 s
    j = wait_state(url, jid, ("running",), 30, key)
    assert j["state"] == "running"
    time.sleep(0.5)
    pid = Store(pg_server["db"], create=False).get(jid).worker_pid
    os.kill(pid, signal.SIGKILL)
    j = wait_state(url, jid, ("succeeded", "failed", "cancelled"), 60, key)
    assert j["state"] in ("succeeded", "failed"), j  # never stuck in running
    if j["state"] == "succeeded":
        assert j["attempts"] >= 2  # it was re-run
        assert Store(pg_server["db"], create=False).get(jid).worker_pid != pid
    else:
        assert "worker" in j["message"]


def _cli(args, env, timeout=120):
    return subprocess.run([sys.executable, "-m", "backend.cli", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_ci_submit_wait_and_gates(pg_server, tmp_path):
    import json
    from concurrent.futures import ThreadPoolExecutor
    url, key, env = pg_server["url"], pg_server["key"], pg_server["env"]
    sc = tmp_path / "sc.json"
    sc.write_text(json.dumps(base_scenario(steps=2, dt=0.01)))
    out = tmp_path / "out"
    bad = tmp_path / "fail.json"
    bad.write_text(json.dumps(base_scenario(steps=2, dt=0.01, fail="model diverged")))
    inv = tmp_path / "inv.json"
    d = base_scenario()
    d["speed"] = -1
    inv.write_text(json.dumps(d))
    k = ["--server", url, "--api-key", key]
    calls = {  # independent invocations, run concurrently: name -> (argv, exit code, text in output)
        "ok": (["submit", str(sc), *k, "--wait", "--fail-if", "peak > 10", "--out", str(out)], 0, "succeeded"),
        "gate": (["submit", str(sc), *k, "--wait", "--fail-if", "peak [m/s^2] > 5"], 1, "gate failed: peak [m/s^2] = 7.5 > 5"),
        "missing": (["submit", str(sc), *k, "--wait", "--fail-if", "nosuch > 1"], 1, "not in the result"),
        "failed": (["submit", str(bad), *k, "--wait"], 1, "model diverged"),
        "invalid": (["submit", str(inv), *k, "--wait"], 2, "speed"),
        "nokey": (["submit", str(sc), "--server", url, "--wait"], 2, "API key"),
        "badgate": (["submit", str(sc), *k, "--fail-if", "peak >> 3"], 2, "--fail-if"),
        "down": (["submit", str(sc), "--server", "http://127.0.0.1:9", "--api-key", key, "--wait"], 3, "cannot reach"),
    }
    with ThreadPoolExecutor(4) as ex:
        res = dict(zip(calls, ex.map(lambda a: _cli(a[0], env), calls.values())))
    for name, (argv, code, text) in calls.items():
        r = res[name]
        assert r.returncode == code and text in r.stderr + r.stdout, (name, r.returncode, r.stderr[-500:])
    assert (out / "result.json").is_file() and "peak [m/s^2]" in (out / "metrics.csv").read_text()
    r = _cli(["jobs", *k], env)
    assert r.returncode == 0 and "succeeded" in r.stdout and "failed" in r.stdout


@pytest.mark.slow  # restarts real API/scheduler processes: 35-60 s on the loaded machine
def test_scheduler_killed_mid_job_the_job_reruns_when_it_is_back(server_factory, tmp_path):
    """SIGKILL of the external scheduler: the job is re-queued (not lost, not stuck in
    running), health says degraded, and once a scheduler and a worker are back (compose
    restarts them) the job runs again and succeeds."""
    from tests.backend.conftest import free_port
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = child_env()
    procs = []

    def spawn(args, log):
        p = subprocess.Popen(args, env=env, cwd=ROOT, stdout=open(tmp_path / log, "ab"),
                             stderr=subprocess.STDOUT, start_new_session=True)
        procs.append(p)
        return p
    sched = ["dask", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"]
    worker = ["dask", "worker", addr, "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"]
    try:
        s = spawn(sched, "s.log")
        time.sleep(1.5)
        w = spawn(worker, "w.log")
        srv = server_factory(TRACKVIB_DATA_DIR=tmp_path / "data", DASK_SCHEDULER_ADDRESS=addr).start()
        jid = post(srv.url, base_scenario(steps=60, dt=0.1))  # 6 s: long enough to be seen running under load
        assert wait_state(srv.url, jid, ("running",), 30)["state"] == "running"
        os.killpg(s.pid, signal.SIGKILL)
        s.wait(10)
        end = time.monotonic() + 20
        while time.monotonic() < end:
            j = httpx.get(f"{srv.url}/api/v1/jobs/{jid}", timeout=10).json()
            h = httpx.get(f"{srv.url}/api/v1/health", timeout=10).json()
            if j["state"] == "queued" and h["status"] == "degraded":
                break
            time.sleep(0.5)
        assert j["state"] == "queued" and h["status"] == "degraded", (j, h)
        spawn(sched, "s.log")
        time.sleep(1.5)
        if w.poll() is None:
            w.wait(20)  # a worker without its scheduler shuts down; compose would restart it
        spawn(worker, "w.log")
        j = wait_state(srv.url, jid, ("succeeded", "failed", "cancelled"), 60)
        assert j["state"] == "succeeded" and j["attempts"] == 2, j
    finally:
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
