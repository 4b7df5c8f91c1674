"""REST API on an in-process app with the real embedded engine (2 worker processes: the pool
engine by default; ``TRACKVIB_ENGINE=dask`` runs the same tests on a LocalCluster)."""
from __future__ import annotations

import datetime
import json
import time

import numpy as np
import pytest

from backend.client import metric_values
from tests.backend.conftest import base_scenario, sweep_scenario, wait_job


@pytest.fixture
def c(app_env):
    return app_env["client"]


@pytest.fixture
def A(app_env):
    return app_env["alice"]


@pytest.fixture
def B(app_env):
    return app_env["bob"]


def submit(c, H, **double):
    r = c.post("/api/v1/jobs", json={"scenario": base_scenario(**double)}, headers=H)
    assert r.status_code == 202, r.text
    return r.json()


def test_health_schema_presets(c, A):
    h = c.get("/api/v1/health").json()
    assert h["status"] == "ok" and h["workers"] == 2 and h["keys_required"] is True
    s = c.get("/api/v1/schema").json()
    assert "track" in s["properties"] and "analysis" in s["properties"]
    names = [p["name"] for p in c.get("/api/v1/presets").json()]
    assert "solares-feve" in names
    sc = c.get("/api/v1/presets/solares-feve").json()
    assert sc["speed"] > 0
    r = c.get("/api/v1/presets/no-such-preset")
    assert r.status_code == 404 and "no-such-preset" in r.json()["detail"]
    r = c.post("/api/v1/jobs", json={"preset": "no-such-preset"}, headers=A)
    assert r.status_code == 404 and "no-such-preset" in r.json()["detail"]
    paths = c.get("/openapi.json").json()["paths"]
    for p in ("/api/v1/jobs", "/api/v1/jobs/{job_id}", "/api/v1/jobs/{job_id}/events",
              "/api/v1/measurements", "/api/v1/validation", "/api/v1/jobs/{job_id}/series/{name}"):
        assert p in paths


def test_keys_required(c, A):
    assert c.get("/api/v1/jobs").status_code == 401
    r = c.get("/api/v1/jobs", headers={"X-API-Key": "tv_wrong"})
    assert r.status_code == 401 and "unknown key" in r.json()["detail"]
    assert c.get("/api/v1/jobs", headers={"Authorization": "Bearer " + A["X-API-Key"]}).status_code == 200


def test_bad_input_is_4xx_with_detail_and_service_keeps_serving(c, A):
    n_before = len(c.get("/api/v1/jobs", headers=A).json()["jobs"])
    r = c.post("/api/v1/jobs", content=b'{"scenario": {"speed": 3', headers={**A, "content-type": "application/json"})
    assert r.status_code == 422 and "json" in json.dumps(r.json()["detail"]).lower()
    bad = base_scenario()
    bad["speed"] = -5
    r = c.post("/api/v1/jobs", json={"scenario": bad}, headers=A)
    assert r.status_code == 422
    assert any("speed" in [str(x) for x in e["loc"]] for e in r.json()["detail"])
    bad = base_scenario()
    bad["track"]["ballast"]["stiffness"] = "NaN"
    r = c.post("/api/v1/jobs", json={"scenario": bad}, headers=A)
    assert r.status_code == 422 and any("stiffness" in [str(x) for x in e["loc"]] for e in r.json()["detail"])
    r = c.post("/api/v1/jobs", json={"scenario": base_scenario(), "preset": "solares-feve"}, headers=A)
    assert r.status_code == 422 and "exactly one" in json.dumps(r.json()["detail"])
    assert c.get("/api/v1/health").json()["status"] == "ok"
    assert len(c.get("/api/v1/jobs", headers=A).json()["jobs"]) == n_before  # nothing stored, nothing lost


def test_job_lifecycle_result_series_download(c, A):
    j = submit(c, A, steps=5, dt=0.02, n=100_000)
    assert j["state"] == "queued" and j["kind"] == "receptance" and len(j["scenario_hash"]) == 64
    j = wait_job(c, j["id"], A)
    assert j["state"] == "succeeded", j
    assert j["progress"] == 1.0 and j["attempts"] == 1 and metric_values(j["metrics"])["peak [m/s^2]"] == pytest.approx(7.5)
    r = c.get(f"/api/v1/jobs/{j['id']}/result", headers=A).json()
    assert {s["name"]: s["length"] for s in r["series"]} == {"t": 100_000, "a": 100_000}
    # min/max decimation keeps the spike at sample n/3 and the extremes of the sine
    s = c.get(f"/api/v1/jobs/{j['id']}/series/a", params={"max_points": 400}, headers=A).json()
    assert s["decimated"] and len(s["y"]) <= 400 and s["n_total"] == 100_000
    assert max(s["y"]) == 7.5 and min(s["y"]) == pytest.approx(-1.0, abs=1e-6)
    assert s["axis"] == "t" and s["axis_unit"] == "s" and np.all(np.diff(s["x"]) > 0)
    w = c.get(f"/api/v1/jobs/{j['id']}/series/a", params={"t0": 10.0, "t1": 10.1, "max_points": 5000}, headers=A).json()
    assert not w["decimated"] and w["n_total"] == 101 and min(w["x"]) >= 10.0 and max(w["x"]) <= 10.1
    assert c.get(f"/api/v1/jobs/{j['id']}/series/nope", headers=A).status_code == 404
    d = c.get(f"/api/v1/jobs/{j['id']}/download", params={"format": "json"}, headers=A).json()
    assert len(d["arrays"]["a"]) == 100_000 and metric_values(d["metrics"])["peak [m/s^2]"] == 7.5
    csv = c.get(f"/api/v1/jobs/{j['id']}/download", params={"format": "csv"}, headers=A).text.splitlines()
    assert csv[0] == "metric,value" and any(l.startswith("peak [m/s^2],7.5") for l in csv)
    csv = c.get(f"/api/v1/jobs/{j['id']}/download", params={"format": "csv", "series": "a"}, headers=A).text.splitlines()
    assert csv[0] == "t [s],a [m/s^2]" and len(csv) == 100_001
    # the result is files under the data dir
    assert (c.app.state.settings.data_dir / "results" / j["id"] / "manifest.json").is_file()


def test_cache_by_scenario_hash(c, A, B):
    j = wait_job(c, submit(c, A, steps=1, dt=0.01, tag="cache")["id"], A)
    body = {"scenario": base_scenario(steps=1, dt=0.01, tag="cache"), "use_cache": True}
    r = c.post("/api/v1/jobs", json=body, headers=A)
    assert r.status_code == 200 and r.json()["id"] == j["id"] and r.json()["cached"] is True
    r = c.post("/api/v1/jobs", json=body, headers=B)  # bob has no such job: runs anew
    assert r.status_code == 202 and r.json()["id"] != j["id"]
    r = c.post("/api/v1/jobs", json={**body, "use_cache": False}, headers=A)
    assert r.status_code == 202 and r.json()["id"] != j["id"]


def test_isolation_between_users(c, A, B):
    j = submit(c, A, steps=1, dt=0.01)
    wait_job(c, j["id"], A)
    for method, url in (("GET", f"/api/v1/jobs/{j['id']}"), ("DELETE", f"/api/v1/jobs/{j['id']}"),
                        ("GET", f"/api/v1/jobs/{j['id']}/result"), ("GET", f"/api/v1/jobs/{j['id']}/events"),
                        ("GET", f"/api/v1/jobs/{j['id']}/series/a"), ("GET", f"/api/v1/jobs/{j['id']}/download")):
        r = c.request(method, url, headers=B)
        assert r.status_code == 404, (method, url, r.status_code)
    assert j["id"] not in [x["id"] for x in c.get("/api/v1/jobs", headers=B).json()["jobs"]]
    assert j["id"] in [x["id"] for x in c.get("/api/v1/jobs", headers=A).json()["jobs"]]


def test_failing_job_says_why(c, A):
    j = wait_job(c, submit(c, A, steps=4, dt=0.01, fail="boom in step 2")["id"], A)
    assert j["state"] == "failed" and "boom in step 2" in j["message"] and "ValueError" in j["error"]
    r = c.get(f"/api/v1/jobs/{j['id']}/result", headers=A)
    assert r.status_code == 409 and "failed" in r.json()["detail"]
    assert c.get("/api/v1/jobs", params={"state": "failed"}, headers=A).json()["jobs"][0]["id"] == j["id"]
    assert all(x["kind"] == "receptance" for x in c.get("/api/v1/jobs", params={"kind": "receptance"}, headers=A).json()["jobs"])


def test_cancel_running_job_stops_within_seconds(c, A):
    j = submit(c, A, steps=400, dt=0.05)  # 20 s if not cancelled
    for _ in range(100):
        if c.get(f"/api/v1/jobs/{j['id']}", headers=A).json()["state"] == "running":
            break
        time.sleep(0.1)
    t0 = time.monotonic()
    r = c.delete(f"/api/v1/jobs/{j['id']}", headers=A)
    assert r.status_code == 202 and r.json()["cancel_requested"]
    j = wait_job(c, j["id"], A, timeout=10)
    assert j["state"] == "cancelled" and time.monotonic() - t0 < 5, j
    assert "cancelled by the user" in j["message"]


def test_cancel_of_a_solver_that_does_not_yield_restarts_its_worker(c, A):
    j = submit(c, A, steps=60, dt=0.5, ignore_cancel=True)  # 30 s, never calls progress
    for _ in range(100):
        if c.get(f"/api/v1/jobs/{j['id']}", headers=A).json()["state"] == "running":
            break
        time.sleep(0.1)
    c.delete(f"/api/v1/jobs/{j['id']}", headers=A)
    j = wait_job(c, j["id"], A, timeout=15)
    assert j["state"] == "cancelled" and "worker was restarted" in j["message"], j
    # the cluster keeps working afterwards (the restart runs beside the engine loop)
    j2 = wait_job(c, submit(c, A, steps=2, dt=0.01)["id"], A, timeout=60)
    assert j2["state"] == "succeeded"
    engine = c.app.state.engine
    for _ in range(300):  # the restarted worker is back before the next test counts workers
        if not engine.restarting:
            break
        time.sleep(0.1)
    assert not engine.restarting


def test_cancel_queued_job(c, A):
    r = c.post("/api/v1/jobs", json={"scenario": base_scenario(steps=1)}, headers=A).json()
    r = c.delete(f"/api/v1/jobs/{r['id']}", headers=A).json()
    j = wait_job(c, r["id"], A, timeout=10)
    assert j["state"] in ("cancelled", "succeeded")  # it may have run before the cancel landed
    if j["state"] == "cancelled":
        assert j["attempts"] <= 1


def test_task_arguments_carry_no_database_url(c, A, app_env):
    """The Dask scheduler holds every task's arguments in clear (a broker would store them):
    the database URL, which for PostgreSQL can carry a password, is not among them; the
    workers open the database of their own environment (set on the LocalCluster's nannies, or
    on the pool engine's worker processes when they start). The pool engine's messages to its
    workers are checked the same way."""
    engine, settings = app_env["app"].state.engine, app_env["settings"]
    seen = []
    if getattr(engine, "kind", "dask") == "pool":  # the pool engine's messages to its workers
        from backend.jobs import pool
        real_send = pool._Slot.send

        def spy_send(slot, msg):
            if msg[0] == "run":
                seen.append(("execute_job", msg[2:], {}))
            return real_send(slot, msg)
        pool._Slot.send = spy_send
        undo = lambda: setattr(pool._Slot, "send", real_send)
    else:
        real = engine.client.submit

        def spy(fn, *args, **kw):
            seen.append((getattr(fn, "__name__", ""), args, kw))
            return real(fn, *args, **kw)
        engine.client.submit = spy
        undo = lambda: delattr(engine.client, "submit")  # the Client's own method again
    try:
        j = submit(c, A, steps=1, dt=0.01, probe="db-url")
        done = wait_job(c, j["id"], A)
    finally:
        undo()
    assert done["state"] == "succeeded", done  # the worker found the database without being told
    calls = [(a, kw) for name, a, kw in seen if name == "execute_job"]
    assert calls, seen
    db_file = str((settings.data_dir / "trackvib.db").resolve())
    for args, kw in calls:
        text = repr((args, kw))
        assert settings.database_url not in text and db_file not in text and "sqlite" not in text, text
        assert "db_url" not in args[2], args[2]


def test_long_poll_returns_when_done(c, A):
    """The long poll ends when the job ends, not when its wait runs out. Measured from the
    job's own end (finished_at), so a loaded machine's slow worker start does not count: the
    poll may return at most 3 s after the end (its fallback re-read is 1 s) and before its
    20 s wait is over."""
    j = submit(c, A, steps=10, dt=0.05)
    t0 = time.monotonic()
    r = c.get(f"/api/v1/jobs/{j['id']}", params={"wait": 20}, headers=A).json()
    returned = datetime.datetime.now(datetime.timezone.utc)
    dt = time.monotonic() - t0
    assert r["state"] == "succeeded" and dt < 19, (dt, r)
    end = datetime.datetime.fromisoformat(r["finished_at"].replace("Z", "+00:00"))
    if end.tzinfo is None:
        end = end.replace(tzinfo=datetime.timezone.utc)
    assert (returned - end).total_seconds() < 3, (returned, r["finished_at"])
    t0 = time.monotonic()
    c.get(f"/api/v1/jobs/{j['id']}", params={"wait": 20}, headers=A)
    assert time.monotonic() - t0 < 1  # already over: no waiting


def test_a_submission_dispatches_its_job_itself(c, A, app_env, monkeypatch):
    """The submit's thread dispatches the job right after admitting it (Engine.dispatch_now):
    the engine thread's wake is not on a job's path. With the engine loop's turns made empty
    (and its period long, so no turn holds the lock when the submit comes), the job is still
    dispatched, runs, and its long poll ends (woken by the worker's datagram)."""
    eng = app_env["app"].state.engine
    monkeypatch.setattr(eng, "_turn", lambda: None)
    monkeypatch.setattr(eng.settings, "poll_interval", 30.0)
    time.sleep(0.5)  # a turn under way ends; the loop then waits for a wake
    try:
        j = submit(c, A, steps=1, dt=0.01)
        t0 = time.monotonic()
        r = c.get(f"/api/v1/jobs/{j['id']}", params={"wait": 20}, headers=A).json()
        assert r["state"] == "succeeded" and r["attempts"] == 1, r
        assert time.monotonic() - t0 < 15
    finally:
        monkeypatch.undo()
        eng.wake()  # back to the usual period



def test_a_submission_is_admitted_and_dispatched_in_one_write(c, A, app_env, monkeypatch):
    """With room in the engine and no other job waiting, the submission inserts its job already
    dispatched (Store.admit(dispatch=True), Engine.admit): the separate dispatch statement is
    not on the job's path any more (issue 16). The engine loop's turns are made empty, so only
    the submit's thread can dispatch; the job runs with one dispatch and one attempt."""
    eng = app_env["app"].state.engine
    store = app_env["app"].state.store
    calls = []
    real = store.dispatch_next
    monkeypatch.setattr(eng, "_turn", lambda: None)
    monkeypatch.setattr(eng.settings, "poll_interval", 30.0)
    monkeypatch.setattr(store, "dispatch_next", lambda n: calls.append(n) or real(n))
    time.sleep(0.5)  # a turn under way ends; the loop then waits for a wake
    calls.clear()  # (that turn's look at the queue)
    try:
        j = submit(c, A, steps=1, dt=0.01)
        r = c.get(f"/api/v1/jobs/{j['id']}", params={"wait": 20}, headers=A).json()
        assert r["state"] == "succeeded" and r["attempts"] == 1, r
        assert store.get(j["id"]).dispatches == 1
        assert calls == []  # dispatched by the admission itself
    finally:
        monkeypatch.undo()
        eng.wake()  # back to the usual period

def test_sse_progress_stream(c, A):
    j = submit(c, A, steps=20, dt=0.1)
    events = []
    with c.stream("GET", f"/api/v1/jobs/{j['id']}/events", headers=A) as r:
        assert r.headers["content-type"].startswith("text/event-stream")
        ev = None
        for line in r.iter_lines():
            if line.startswith("event: "):
                ev = line[7:]
            elif line.startswith("data: "):
                events.append((ev, json.loads(line[6:])))
                if ev == "end":
                    break
    kinds = [e for e, _ in events]
    assert kinds[-1] == "end" and events[-1][1]["state"] == "succeeded"
    prog = [d["progress"] for e, d in events if e == "progress"]
    assert prog == sorted(prog) and len(set(prog)) >= 3  # intermediate progress was streamed


def test_fan_out_sweep_spreads_over_workers(c, A):
    vals = [4e7, 5e7, 6e7, 7e7, 8e7, 9e7]
    r = c.post("/api/v1/jobs", json={"scenario": sweep_scenario(vals, steps=4, dt=0.1)}, headers=A)
    assert r.status_code == 202 and r.json()["kind"] == "sweep"
    j = wait_job(c, r.json()["id"], A, timeout=60)
    assert j["state"] == "succeeded", j
    res = c.get(f"/api/v1/jobs/{j['id']}/result", headers=A).json()
    rows = {t["name"]: t["rows"] for t in res["tables"]}["sweep"]
    assert [row["stiffness [N/m]"] for row in rows] == vals  # each part ran with its own value
    pids = {row["pid [-]"] for row in rows}
    assert len(pids) == 2, pids  # both worker processes ran parts
    parts = sorted((c.app.state.settings.data_dir / "results" / j["id"] / "parts").iterdir())
    assert len(parts) == len(vals) and all((p / "manifest.json").is_file() for p in parts)  # checkpoints


def test_validation_table_is_computed_as_a_job(c, A):
    """The full table runs as one job (deduplicated, progress per case, cancellable); a
    selection of cases is computed and cached the same way. POST computes, GET only reads."""
    from solvers.validation import all_cases
    r = c.post("/api/v1/validation", json={"refresh": True}, headers=A).json()
    assert r["rows"] == [] and r["state"] in ("queued", "running")
    assert c.post("/api/v1/validation", json={}, headers=A).json()["job_id"] == r["job_id"]  # no second job
    assert c.get("/api/v1/validation", headers=A).json()["job_id"] == r["job_id"]
    for _ in range(100):
        j = c.get(f"/api/v1/jobs/{r['job_id']}", headers=A).json()
        if j["state"] == "running" and j["message"].startswith("case "):
            break
        time.sleep(0.1)
    assert j["kind"] == "validation" and j["message"].startswith("case "), j
    c.delete(f"/api/v1/jobs/{r['job_id']}", headers=A)
    assert wait_job(c, r["job_id"], A, timeout=15)["state"] == "cancelled"
    assert c.get("/api/v1/validation", params={"cases": "no-such-case"}, headers=A).status_code == 404
    assert c.post("/api/v1/validation", json={"cases": ["no-such-case"]}, headers=A).status_code == 404
    cases = all_cases()
    one = "hertz-circular" if "hertz-circular" in cases else sorted(cases)[0]  # a closed form: fast
    r = c.post("/api/v1/validation", json={"cases": [one]}, headers=A).json()
    if r["state"] != "succeeded":
        assert wait_job(c, r["job_id"], A, timeout=60)["state"] == "succeeded"
        r = c.get("/api/v1/validation", params={"cases": one}, headers=A).json()
    assert r["state"] == "succeeded" and [x["id"] for x in r["rows"]] == [one]
    assert {"passed", "source", "metric"} <= set(r["rows"][0])
    again = c.post("/api/v1/validation", json={"cases": [one]}, headers=A)
    assert again.status_code == 200 and again.json()["job_id"] == r["job_id"]  # cached


@pytest.mark.slow  # > 10 s (a cold worker imports every solver first): full suite only
def test_cancel_of_a_running_verification_case_stops_within_2_s_without_a_worker_restart(c, A):
    """Issue 16 item 5. The calibration-recovery case runs ~19 s in one case function that takes
    no progress callback; the ambient cancel check (solvers.cooperative) reaches the solver loops
    it calls (benchmarks/bench_cancel.py --gaps: at most 0.5 s between checks). Without it the
    case runs on past cancel_grace (2 s here) and the worker is restarted."""
    case = "calibration-recovery"
    r = c.post("/api/v1/validation", json={"cases": [case], "refresh": True}, headers=A).json()
    for _ in range(300):
        j = c.get(f"/api/v1/jobs/{r['job_id']}", headers=A).json()
        if j["state"] == "running" and j["message"].startswith(f"case {case}"):
            break
        assert j["state"] in ("queued", "running"), j
        time.sleep(0.05)
    time.sleep(1.0)  # inside the case's loops
    t0 = time.monotonic()
    assert c.delete(f"/api/v1/jobs/{r['job_id']}", headers=A).status_code == 202
    while True:
        j = c.get(f"/api/v1/jobs/{r['job_id']}", headers=A).json()
        if j["state"] not in ("queued", "running") or time.monotonic() - t0 > 15:
            break
        time.sleep(0.05)
    took = time.monotonic() - t0
    assert j["state"] == "cancelled" and j["message"] == "cancelled by the user", j  # not "worker was restarted"
    assert took < 2.0, f"cancel took {took:.2f} s"


@pytest.mark.slow  # > 10 s: full suite only (make test)
def test_job_that_kills_its_worker_every_time_fails_with_the_reason(c, A, app_env):
    j = submit(c, A, steps=4, dt=0.05, die=True)
    j = wait_job(c, j["id"], A, timeout=90)
    assert j["state"] == "failed", j
    assert "worker" in j["message"] and "gave up after 3 attempt(s)" in j["message"], j["message"]
    assert j["attempts"] == app_env["settings"].max_attempts == 3
    j2 = wait_job(c, submit(c, A, steps=1, dt=0.01)["id"], A, timeout=60)  # the cluster recovered
    assert j2["state"] == "succeeded"


def test_real_preset_passage_through_the_service(c, A):
    """The Solares preset (paper 000 passage, the real solver) as a job: the decimated
    accelerogram keeps the record's extremes, and a metric gate reads the stored metrics."""
    from backend.client import check_gates
    r = c.post("/api/v1/jobs", json={"preset": "solares-feve"}, headers=A)
    assert r.status_code == 202 and r.json()["kind"] == "passage"
    j = wait_job(c, r.json()["id"], A, timeout=120)
    assert j["state"] == "succeeded", j
    peak = metric_values(j["metrics"])["sleeper.max_peak [m/s^2]"]
    assert check_gates(j["metrics"], [f"sleeper.max_peak > {peak * 1.01}"]) == []
    assert check_gates(j["metrics"], [f"sleeper.max_peak [m/s^2] > {peak * 0.99}"])
    res = c.get(f"/api/v1/jobs/{j['id']}/result", headers=A).json()
    assert {"accelerogram", "spectrum", "third_octave"} <= {s["group"] for s in res["series"]}
    full = c.get(f"/api/v1/jobs/{j['id']}/download", params={"format": "json"}, headers=A).json()["arrays"]["acc_sleeper"]
    s = c.get(f"/api/v1/jobs/{j['id']}/series/acc_sleeper", params={"max_points": 500}, headers=A).json()
    assert s["unit"] == "m/s^2" and s["axis_unit"] == "s" and len(s["y"]) <= 500 < len(full)
    assert max(s["y"]) == max(full) and min(s["y"]) == min(full)  # min/max decimation keeps extremes
    assert res["provenance"]["scenario_hash"] == j["scenario_hash"]


def test_a_receptance_mesh_too_coarse_for_f_max_is_refused_at_submit_naming_the_field(c, A):
    # issue 14: analysis.options.n_elements_per_span = 1 cannot resolve 3 kHz (< 4 elements per bending wavelength)
    from solvers.presets import get_preset
    s = get_preset("ldv-reference").model_dump(mode="json")
    s["analysis"] = {"kind": "receptance", "f_max": 3000.0, "n_freq": 20, "options": {"n_elements_per_span": 1}}
    r = c.post("/api/v1/jobs", json={"scenario": s}, headers=A)
    assert r.status_code == 422, r.text
    assert "n_elements_per_span" in json.dumps(r.json()["detail"])


def test_a_result_stored_by_older_code_is_served_typed(c, A):
    """Issue 17: a manifest.json written before the typed metrics ({"name [unit]": value}) is
    read and served as typed metrics, tables and provenance; the gates and downloads read it."""
    from backend.client import check_gates
    from tests.solvers.test_results import OLD_MANIFEST
    j = wait_job(c, submit(c, A, steps=2, dt=0.01)["id"], A)
    assert j["state"] == "succeeded", j
    d = c.app.state.settings.data_dir / "results" / j["id"]
    (d / "manifest.json").write_text(OLD_MANIFEST)
    np.savez_compressed(d / "arrays.npz", t=np.array([0.0, 0.5, 1.0]), acc_sleeper=np.array([0.0, 3.25, -1.0]))
    res = c.get(f"/api/v1/jobs/{j['id']}/result", headers=A)
    assert res.status_code == 200, res.text
    res = res.json()
    m = {x["key"]: x for x in res["metrics"]}
    assert m["sleeper.max_peak [m/s^2]"]["name"] == "sleeper.max_peak" and m["sleeper.max_peak [m/s^2]"]["unit"] == "m/s^2"
    assert m["sleeper.max_peak [m/s^2]"]["value"] == 3.25 and m["sleeper.max_peak [m/s^2]"]["description"]
    assert m["sleeper.decay_time [s]"]["value"] is None  # NaN: null in JSON
    assert res["provenance"]["steps"] == [{"name": "bandpass", "parameters": {"f_low": 1.0, "f_high": 500.0}}]
    assert res["tables"] == [{"name": "springs", "columns": [{"key": "element", "name": "element", "unit": ""},
                                                             {"key": "stiffness [N/m]", "name": "stiffness", "unit": "N/m"}],
                              "rows": [{"element": "pad", "stiffness [N/m]": 2e8}]}]
    assert {s["name"]: s["length"] for s in res["series"]} == {"t": 3, "acc_sleeper": 3}
    assert check_gates(res["metrics"], ["sleeper.max_peak > 3.3"]) == []
    assert check_gates(res["metrics"], ["sleeper.max_peak [m/s^2] > 3.2"])
    full = c.get(f"/api/v1/jobs/{j['id']}/download", params={"format": "json"}, headers=A).json()
    assert metric_values(full["metrics"])["k1 [N/m]"] == 1.5e8 and full["arrays"]["acc_sleeper"] == [0.0, 3.25, -1.0]
    csv = c.get(f"/api/v1/jobs/{j['id']}/download", params={"format": "csv"}, headers=A).text.splitlines()
    assert csv == ["metric,value", "sleeper.max_peak [m/s^2],3.25", "k1 [N/m],150000000.0", "sleeper.decay_time [s],nan"]
