"""The service under hostile requests (issue 18): each attack of the issue as a regression test.

One key-less loopback app (no engine: nothing runs, submissions stay queued) with its real
request processes; results for the download tests are written straight into its data dir.
The health probe's latency while these run is measured by ``benchmarks/bench_hostile.py``
(performance is not asserted in timed tests).
"""
from __future__ import annotations

import io
import json
import time

import numpy as np
import psutil
import pytest
from fastapi.testclient import TestClient

from backend.app import create_app
from backend.client import metric_values
from backend.core.settings import Settings
from tests.backend.conftest import base_scenario

MiB = 2**20


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    s = Settings(data_dir=tmp_path_factory.mktemp("hostile"), upload_limit=2 * MiB, request_workers=1,
                 queue_limit=1000, user_queue_limit=1000, analysis_modules=["jobdouble"])
    a = create_app(s, start_engine=False)
    with TestClient(a, base_url="http://127.0.0.1") as c:
        a.state.offload.start()  # the request processes' imports done before the first test
        yield c


def post_scenario(c, d, **kw):
    return c.post("/api/v1/jobs", json={"scenario": d, **kw})


def locs(r) -> list[str]:
    return [".".join(str(x) for x in e["loc"]) for e in r.json()["detail"]]


def n_jobs(c) -> int:
    return len(c.get("/api/v1/jobs", params={"limit": 1000}).json()["jobs"])


# ------------------------------------------------------------------ sizes of a scenario
def test_40000_sensors_are_refused_quickly_naming_the_field(app):
    d = base_scenario()
    d["sensors"] = [{"name": f"s{i}", "location": "sleeper"} for i in range(40_000)]  # 1.8 MB
    t = time.monotonic()
    r = post_scenario(app, d)
    assert r.status_code == 422 and locs(r) == ["body.scenario.sensors"], r.text[:500]
    assert "at most 64" in r.json()["detail"][0]["msg"] and "TRACKVIB_MAX_SENSORS" in r.json()["detail"][0]["msg"]
    assert time.monotonic() - t < 30  # was 54 s of a frozen API (loose bound: a shared, loaded machine)
    assert len(r.content) < 2000  # the 1.8 MB body is not echoed


def test_two_million_point_rail_profile_is_refused(app):
    d = base_scenario()
    x = np.arange(2_000_000) * 0.01
    d["rail_profile"] = {"position": x.tolist(), "elevation": np.zeros(x.size).tolist()}
    r = post_scenario(app, d)  # 27 MB: over the body limit before anything parses it
    assert r.status_code == 413 and "TRACKVIB_BODY_LIMIT" in r.json()["detail"]
    d["rail_profile"] = {"position": list(range(300_000)), "elevation": [0] * 300_000}  # 2.6 MB, over the point limit
    r = post_scenario(app, d)
    assert r.status_code == 422, r.text[:300]
    assert set(locs(r)) == {"body.scenario.rail_profile.position", "body.scenario.rail_profile.elevation"}
    assert "TRACKVIB_MAX_PROFILE_POINTS" in r.text and len(r.content) < 2000


def test_other_lists_have_a_limit_too(app):
    d = base_scenario()
    d["defects"] = {"rail_joints": [{"position": 1.0}] * 20_000}
    r = post_scenario(app, d)
    assert r.status_code == 422 and locs(r) == ["body.scenario.defects.rail_joints"]
    assert "TRACKVIB_MAX_LIST_ITEMS" in r.json()["detail"][0]["msg"]


def test_body_over_the_limit_is_413_on_every_route(app):
    big = b"{" + b" " * (16 * MiB + 10) + b"}"
    for method, url in (("POST", "/api/v1/jobs"), ("POST", "/api/v1/validation"), ("DELETE", "/api/v1/jobs/x"),
                        ("GET", "/api/v1/health")):
        r = app.request(method, url, content=big, headers={"content-type": "application/json"})
        assert r.status_code == 413 and "TRACKVIB_BODY_LIMIT" in r.json()["detail"], (url, r.status_code)


def test_rejected_bodies_are_never_echoed(app):
    r = app.post("/api/v1/jobs", json={"scenario": "x" * (4 * MiB)})  # wrong type, 4 MB
    assert r.status_code == 422 and len(r.content) < 2000, len(r.content)
    r = app.post("/api/v1/jobs", json={"scenario": base_scenario(), "name": "n" * 100_000})
    assert r.status_code == 422 and len(r.content) < 2000 and locs(r) == ["body.name"]
    r = app.get("/api/v1/jobs", params={"kind": "k" * 5000})
    assert r.status_code == 422 and len(r.content) < 2000


# ------------------------------------------------------------------ NaN and Infinity
@pytest.mark.parametrize("path", [["track", "ballast", "stiffness"],  # constrained (gt=0)
                                  ["sensors", 0, "x"],  # constrained (finite)
                                  ["defects", "corrugation", 0, "start"],  # unconstrained float (was stored as NaN)
                                  ["defects", "wheel_out_of_round", 0, "phase"]])
@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_nan_and_infinity_are_refused_naming_the_field(app, path, literal):
    d = base_scenario()
    d["analysis"] = {"kind": "time_domain"}
    d["defects"] = {"corrugation": [{"wavelength": 0.05, "amplitude": 1e-5}],
                    "wheel_out_of_round": [{"order": 2, "amplitude": 1e-4}]}
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = "__X__"
    body = json.dumps({"scenario": d}).replace('"__X__"', literal)
    n = n_jobs(app)
    r = app.post("/api/v1/jobs", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text[:300]
    assert locs(r) == ["body.scenario." + ".".join(map(str, path))], r.json()
    assert n_jobs(app) == n  # nothing stored


def test_integer_too_large_for_a_float_is_refused_naming_the_field(app):
    """A JSON integer of 400 digits among a profile's numbers (it overflowed the finite check
    into a 500 before): a 422 naming the item, nothing stored."""
    d = base_scenario()
    d["analysis"] = {"kind": "time_domain"}
    d["rail_profile"] = {"position": [0.0, 0.5, 1.0], "elevation": [0.0, "__X__", 0.0]}
    body = json.dumps({"scenario": d}).replace('"__X__"', "9" * 400)
    n = n_jobs(app)
    r = app.post("/api/v1/jobs", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text[:300]
    assert any(loc.startswith("body.scenario.rail_profile") for loc in locs(r)), r.json()
    assert n_jobs(app) == n


def test_upload_form_fields_are_bounded(app):
    csv = b"a [g]\n0.1\n0.2\n0.3\n"
    for fs in ("1e-300", "nan", "inf", "-5", "1e12"):
        r = app.post("/api/v1/measurements", files={"file": ("a.csv", csv)}, data={"fs": fs})
        assert r.status_code == 422 and "fs" in json.dumps(r.json()["detail"]), (fs, r.text[:300])
    r = app.post("/api/v1/measurements", files={"file": ("a.csv", b"# fs: 1e-300\na [g]\n0.1\n0.2\n0.3\n")})
    assert r.status_code == 422 and "outside" in r.json()["detail"]  # from the file, too
    assert app.post("/api/v1/measurements", files={"file": ("a.csv", csv)}, data={"fs": "1000"}).status_code == 201


# ------------------------------------------------------------------ cost model
@pytest.mark.parametrize("change,field", [
    (lambda d: d["analysis"].update(kind="passage", duration=1e6), "analysis.duration"),
    (lambda d: (d.update(analysis={"kind": "passage"}), d["sensors"][0].update(fs=1e9)), "sensors.0.fs"),
    (lambda d: d.update(analysis={"kind": "time_domain", "options": {"dt": 1e-9}}), "analysis.options.dt"),
    (lambda d: d.update(analysis={"kind": "time_domain", "options": {"track_length": 1e6}}), "analysis.options.track_length"),
    (lambda d: d.update(analysis={"kind": "time_domain", "options": {"duration": 1e6}}), "analysis.options.duration"),
])
def test_cost_model_refuses_what_no_worker_can_run(app, change, field):
    d = base_scenario()
    change(d)
    n = n_jobs(app)
    t = time.monotonic()
    r = post_scenario(app, d)
    assert r.status_code == 422, r.text[:300]
    e = r.json()["detail"][0]
    assert e["type"] == "cost_limit" and ".".join(map(str, e["loc"])) == "body.scenario." + field, e
    assert "TRACKVIB_MAX_JOB" in e["msg"] and e["ctx"]["estimated_memory_bytes"] > 0, e
    assert time.monotonic() - t < 30 and n_jobs(app) == n


def test_every_preset_passes_the_cost_model(app):
    from solvers import costs
    from solvers.presets import get_preset, list_presets
    for p in list_presets():
        c = costs.estimate(get_preset(p["name"]))
        assert c.memory < 1e9 and c.seconds < 600, (p["name"], c)  # far below the limits
        r = app.post("/api/v1/jobs", json={"preset": p["name"]})
        assert r.status_code == 202, (p["name"], r.text[:300])


@pytest.mark.parametrize("change,field", [
    (lambda d: d.update(analysis={"kind": "sweep", "parameter": "track.nope", "values": [1, 2]}), "analysis.parameter"),
    (lambda d: d.update(analysis={"kind": "sweep", "parameter": "track.ballast.stiffness", "values": [1e7, -5]}),
     "analysis.values.1"),
    (lambda d: d.update(analysis={"kind": "calibration", "sensor": "nope", "measured": {
        "channel": "a", "quantity": "acceleration", "unit": "m/s^2", "fs": 1000, "data": [0, 1, 0]}}), "analysis.sensor"),
    (lambda d: d.update(analysis={"kind": "calibration", "sensor": "sleeper", "layers": [0, 99], "measured": {
        "channel": "a", "quantity": "acceleration", "unit": "m/s^2", "fs": 1000, "data": [0, 1, 0]}}), "analysis.layers"),
    (lambda d: (d.update(analysis={"kind": "time_domain"}), d["defects"].update(wheel_flats=[{"axle": 999, "length": 0.05}])),
     "defects.wheel_flats.0.axle"),
    (lambda d: (d.update(analysis={"kind": "time_domain"}), d["defects"].update(hanging_sleepers=[{"sleeper": 10**9, "gap": 1e-3}])),
     "defects.hanging_sleepers.0.sleeper"),
    (lambda d: d.update(analysis={"kind": "diagnose", "passages": [{"records": "oops", "reported_speed": 20}]}),
     "analysis.passages.records"),
    (lambda d: d.update(analysis={"kind": "diagnose", "passages": [{"records": [{
        "channel": "nosuch", "quantity": "acceleration", "unit": "m/s^2", "fs": 4096, "data": [0.0] * 100}],
        "reported_speed": 20}]}), "analysis.passages"),
    (lambda d: d.update(analysis={"kind": "diagnose", "options": {"causes": ["gremlins"]}, "passages": [{"records": [{
        "channel": "sleeper", "quantity": "acceleration", "unit": "m/s^2", "fs": 4096, "data": [0.0] * 100}],
        "reported_speed": 20}]}), "analysis.options"),
])
def test_fields_a_worker_would_refuse_are_refused_at_submission(app, change, field):
    d = base_scenario()
    d["defects"] = {}
    change(d)
    n = n_jobs(app)
    r = post_scenario(app, d)
    assert r.status_code == 422, r.text[:300]
    got = ".".join(map(str, r.json()["detail"][0]["loc"]))
    assert got.startswith("body.scenario." + field), (got, r.json())
    assert n_jobs(app) == n


# ------------------------------------------------------------------ query parameters
@pytest.mark.parametrize("url,params", [
    ("/api/v1/jobs", {"offset": 2**63}), ("/api/v1/jobs", {"limit": 10**6}), ("/api/v1/jobs", {"offset": -1}),
    ("/api/v1/jobs/x", {"wait": 1e9}), ("/api/v1/jobs/x", {"wait": "nan"}),
    ("/api/v1/jobs/x/series/a", {"t0": "nan"}), ("/api/v1/jobs/x/series/a", {"t1": "inf"}),
    ("/api/v1/jobs/x/series/a", {"max_points": 10**9}), ("/api/v1/validation", {"cases": "c" * 5000}),
])
def test_query_parameters_are_bounded(app, url, params):
    r = app.get(url, params=params)
    assert r.status_code == 422, (url, params, r.status_code, r.text[:200])


def test_path_ids_are_bounded(app):
    assert app.get("/api/v1/jobs/" + "a" * 1000).status_code == 422
    assert app.get("/api/v1/jobs/no-such-job").status_code == 404
    assert app.get("/api/v1/measurements/" + "%00").status_code in (404, 422)


# ------------------------------------------------------------------ uploads
def _h5(build) -> bytes:
    import h5py
    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        build(f)
    return buf.getvalue()


def _mat73(build) -> bytes:
    import h5py
    buf = io.BytesIO()
    with h5py.File(buf, "w", userblock_size=512) as f:
        build(f)
    raw = bytearray(buf.getvalue())
    head = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Dec 14 00:00:00 2026 HDF5 schema 1.00 ."
    raw[:128] = head.ljust(116) + b"\x00" * 8 + b"\x00\x02IM"
    return bytes(raw)


def fill_value_bomb(f):
    ds = f.create_dataset("a", shape=(64 * 2**20,), dtype="f8", chunks=(2**20,), fillvalue=1.0)
    ds.attrs["unit"], ds.attrs["fs"] = "g", 1000.0


def gzip_bomb(f):
    for i in range(3):
        ds = f.create_dataset(f"a{i}", data=np.zeros(8 * 2**20), chunks=(2**20,), compression="gzip", compression_opts=9)
        ds.attrs["unit"], ds.attrs["fs"] = "g", 1000.0


def mat_bomb(f):
    ds = f.create_dataset("a", shape=(1, 48 * 2**20), dtype="f8", chunks=(1, 2**20), fillvalue=1.0)
    ds.attrs["MATLAB_class"] = np.bytes_(b"double")
    f.create_dataset("fs", data=np.array([[1000.0]])).attrs["MATLAB_class"] = np.bytes_(b"double")


@pytest.mark.parametrize("name,make", [("fill.h5", lambda: _h5(fill_value_bomb)), ("gzip.h5", lambda: _h5(gzip_bomb)),
                                       ("bomb.mat", lambda: _mat73(mat_bomb))])
def test_upload_bombs_are_refused_and_the_api_memory_stays_flat(app, name, make):
    data = make()
    assert len(data) < 400 * 1024  # a few KiB declaring hundreds of MB
    me = psutil.Process()
    rss0 = me.memory_info().rss
    r = app.post("/api/v1/measurements", files={"file": (name, data)})
    assert r.status_code == 422 and "TRACKVIB_UPLOAD_MAX_SAMPLES" in r.json()["detail"], r.text[:400]
    assert me.memory_info().rss - rss0 < 100 * MiB  # the API process never held the samples
    assert app.get("/api/v1/health").status_code == 200
    ok = app.post("/api/v1/measurements", files={"file": ("ok.csv", b"time [s],a [g]\n0,0.1\n0.001,0.2\n0.002,0.1\n")})
    assert ok.status_code == 201, ok.text  # the request processes still work


def test_sample_budget_counts_every_channel_together(tmp_path):
    from backend.io import read_measurement
    csv = b"time [s],a [g],b [g]\n" + b"".join(f"{i / 1000},0.1,0.2\n".encode() for i in range(3000))
    assert len(read_measurement(csv, "x.csv", max_samples=20_000)) == 2
    with pytest.raises(ValueError, match="TRACKVIB_UPLOAD_MAX_SAMPLES"):
        read_measurement(csv, "x.csv", max_samples=5_000)


# ------------------------------------------------------------------ downloads
@pytest.fixture(scope="module")
def done_job(app):
    """A succeeded job with a 100 000-sample result, written as a worker would."""
    from backend.jobs.models import Job
    from solvers.results import Provenance, Result
    st = app.app.state.store
    settings = app.app.state.settings
    user = app.app.state.local_user
    j = st.submit(user.id, "receptance", "{}", "h", name="done")
    r = Result(kind="receptance", provenance=Provenance(model="test"), metrics={"peak [m/s^2]": 7.5})
    t = np.arange(100_000) / 1000.0
    r.add("t", t, quantity="time", unit="s")
    r.add("a", np.sin(t), quantity="acceleration", unit="m/s^2", axis="t")
    r.add("b", np.cos(t), quantity="acceleration", unit="m/s^2", axis="t")
    r.save(settings.data_dir / "results" / j.id)
    with st.Session.begin() as s:
        row = s.get(Job, j.id)
        row.state, row.result_dir = "succeeded", f"results/{j.id}"
    return j.id


def test_download_amplification_is_deduplicated_and_streamed(app, done_job):
    url = f"/api/v1/jobs/{done_job}/download"
    t = time.monotonic()
    r = app.get(url, params={"format": "csv", "series": ",".join(["a"] * 1000 + ["b"] * 1000)})  # ~4 KB URL
    assert r.status_code == 200 and time.monotonic() - t < 20
    lines = r.text.splitlines()
    assert lines[0] == "t [s],a [m/s^2],b [m/s^2]" and len(lines) == 100_001  # each series once
    again = app.get(url, params={"format": "csv", "series": "a,b,a"})  # the same download: the file is reused
    assert again.status_code == 200 and again.content == r.content
    files = list((app.app.state.settings.data_dir / "results" / done_job / "downloads").iterdir())
    assert len(files) == 1, files  # written once (by a request process), served from disk
    r = app.get(url, params={"format": "csv", "series": ",".join(f"x{i}" for i in range(300))})
    assert r.status_code == 422 and "at most" in r.json()["detail"]
    j = app.get(url).json()
    assert len(j["arrays"]["a"]) == 100_000 and metric_values(j["metrics"])["peak [m/s^2]"] == 7.5


def test_series_decimation_keeps_extremes_vectorised(app, done_job):
    from backend.api.routes.jobs import decimate_minmax
    y = np.random.default_rng(0).standard_normal(100_001)
    y[50_000] = 9.0
    y[123] = np.nan
    x = np.arange(y.size, dtype=float)
    xd, yd = decimate_minmax(x, y, 1000)
    assert yd.size <= 1000 and np.nanmax(yd) == 9.0 and np.nanmin(yd) == np.nanmin(y) and np.all(np.diff(xd) > 0)
    s = app.get(f"/api/v1/jobs/{done_job}/series/a", params={"max_points": 200_000}).json()
    assert s["n_total"] == 100_000 and not s["decimated"]


# ------------------------------------------------------------------ queue and validation
def test_user_limit_and_validation_post_counts(app):
    st = app.app.state.settings
    old = st.user_queue_limit, st.queue_limit
    try:
        n = n_jobs(app)
        assert app.get("/api/v1/validation", params={"cases": "hertz-circular"}).status_code in (404, 200)
        assert n_jobs(app) == n  # a GET starts nothing
        queued = len(app.get("/api/v1/jobs", params={"state": "queued", "limit": 1000}).json()["jobs"])
        st.user_queue_limit = queued + 1
        assert post_scenario(app, base_scenario(tag="u1")).status_code == 202
        r = post_scenario(app, base_scenario(tag="u2"))
        assert r.status_code == 429 and "TRACKVIB_USER_QUEUE_LIMIT" in r.json()["detail"] and r.headers["retry-after"]
        r = app.post("/api/v1/validation", json={"cases": []})
        assert r.status_code == 429  # validation jobs count against the same limits
        st.user_queue_limit = 10_000
        r = app.post("/api/v1/validation", json={"cases": ["hertz-circular"]})
        assert r.status_code in (200, 202) and r.json()["state"] in ("queued", "running", "succeeded")
        again = app.post("/api/v1/validation", json={"cases": ["hertz-circular"]})
        assert again.status_code == 200 and again.json()["job_id"] == r.json()["job_id"]  # no second job
        assert app.get("/api/v1/validation", params={"cases": "hertz-circular"}).json()["job_id"] == r.json()["job_id"]
    finally:
        st.user_queue_limit, st.queue_limit = old


@pytest.mark.parametrize("db", ["sqlite", "postgresql"])
def test_concurrent_submits_never_overshoot_the_limits(db, tmp_path, request):
    from concurrent.futures import ThreadPoolExecutor

    from backend.jobs.store import QueueFull, Store
    # a database of its own: on the session's schema the pg_server's engine dequeues (and fails) these
    # jobs while they are admitted, so more than the limit get in without any race in admit
    url = f"sqlite:///{tmp_path / 'q.db'}" if db == "sqlite" else request.getfixturevalue("fresh_pg")
    st = Store(url)
    u, v = st.ensure_user(f"u-{db}"), st.ensure_user(f"v-{db}")

    def go(i):
        try:
            st.admit(u.id if i % 3 else v.id, "receptance", "{}", "h", queue_limit=10, user_limit=6)
            return "ok"
        except QueueFull as e:
            return e.scope
    with ThreadPoolExecutor(60) as ex:
        out = list(ex.map(go, range(60)))
    assert out.count("ok") == 10 and st.count(["queued"]) == 10, out
    from sqlalchemy import func, select

    from backend.jobs.models import Job
    with st.Session() as s:
        per_user = dict(s.execute(select(Job.user_id, func.count()).where(Job.state == "queued").group_by(Job.user_id)).all())
    assert max(per_user.values()) <= 6, per_user


# ------------------------------------------------------------------ loopback mode
def test_loopback_mode_refuses_foreign_hosts_and_cross_site_posts(app):
    csv = b"time [s],a [g]\n0,0.1\n0.001,0.2\n0.002,0.1\n"
    r = app.get("/api/v1/health", headers={"host": "evil.example"})  # DNS rebinding
    assert r.status_code == 400 and "host" in r.json()["detail"]
    for host in ("localhost:8000", "127.0.0.1", "[::1]:9"):
        assert app.get("/api/v1/health", headers={"host": host}).status_code == 200, host
    r = app.post("/api/v1/measurements", files={"file": ("a.csv", csv)}, headers={"origin": "https://evil.example"})
    assert r.status_code == 403 and "origin" in r.json()["detail"]
    r = app.post("/api/v1/measurements", files={"file": ("a.csv", csv)}, headers={"sec-fetch-site": "cross-site"})
    assert r.status_code == 403
    r = app.delete("/api/v1/jobs/x", headers={"origin": "null"})
    assert r.status_code == 403
    r = app.post("/api/v1/measurements", files={"file": ("a.csv", csv)}, headers={"origin": "http://127.0.0.1:8000"})
    assert r.status_code == 201  # the dashboard itself
    assert app.get("/api/v1/jobs", headers={"origin": "https://evil.example"}).status_code == 200  # reads are not CSRF


def test_host_guard_with_keys_required():
    from backend.app import HostGuard
    g = HostGuard(None, keys_required=True, allowed_hosts=[])
    assert g.hosts is None  # any host: a public server behind its own name
    g = HostGuard(None, keys_required=True, allowed_hosts=["trackvib.example.org"])
    assert g.hosts == {"trackvib.example.org"}


# ------------------------------------------------------------------ OpenAPI
def test_openapi_states_limits_and_every_response_code(app):
    doc = app.get("/openapi.json").json()
    assert "TRACKVIB_BODY_LIMIT" in doc["info"]["description"] and "TRACKVIB_MAX_JOB_MEMORY" in doc["info"]["description"]
    comps = doc["components"]["schemas"]
    scen = comps.get("Scenario") or comps["Scenario-Input"]
    assert scen["properties"]["sensors"]["maxItems"] == 64
    assert comps["RailProfile"]["properties"]["position"]["maxItems"] == 200_000
    assert doc["paths"]["/api/v1/jobs"]["post"]["requestBody"]["content"]["application/json"]["schema"]["$ref"].endswith("JobCreate")
    for path, ops in doc["paths"].items():
        for method, op in ops.items():
            codes = set(op["responses"])
            assert {"413", "400"} <= codes, (path, method)
            if path.startswith("/api/v1/jobs") or path.startswith("/api/v1/measurements"):
                assert "401" in codes, (path, method)
            if "{" in path:
                assert "404" in codes, (path, method)
    assert {"409", "410"} <= set(doc["paths"]["/api/v1/jobs/{job_id}/result"]["get"]["responses"])
    assert {"422", "429"} <= set(doc["paths"]["/api/v1/jobs"]["post"]["responses"])
    sch = app.get("/api/v1/schema").json()
    assert sch["properties"]["sensors"]["maxItems"] == 64 and sch["$defs"]["Train"]["properties"]["cars"]["maxItems"] == 100


# ------------------------------------------------------------------ lifecycle (store level)
def test_restarts_give_the_interrupted_attempt_back(tmp_path):
    from backend.jobs.store import Store
    st = Store(f"sqlite:///{tmp_path / 'r.db'}")
    u = st.ensure_user("x")
    j = st.submit(u.id, "receptance", "{}", "h")
    for n in range(5):  # five service restarts during the same job, each after it started
        key = st.mark_dispatched(j.id)
        assert st.claim(j.id, key, "w", 1, max_attempts=3) is not None
        assert st.interrupt_all("shutdown") == 1
        assert st.get(j.id).state == "interrupted" and st.get(j.id).attempts == 0
        assert st.recover() == 1 and st.get(j.id).state == "queued"
    key = st.mark_dispatched(j.id)  # and a hard kill: left running, then recovered
    st.claim(j.id, key, "w", 1, max_attempts=3)
    assert st.recover() == 1 and st.get(j.id).attempts == 0
    key = st.mark_dispatched(j.id)
    assert st.claim(j.id, key, "w", 1, max_attempts=3).attempts == 1
    assert st.finish(j.id, key, "succeeded", "done")


def test_killed_parts_temp_files_are_cleaned(tmp_path):
    from backend.jobs.task import clean_temp_files
    part = tmp_path / "parts" / "00001"
    part.mkdir(parents=True)
    for n in (".arrays.x1y2.npz", ".manifest.ab.json"):
        (part / n).write_bytes(b"half")
    (part / "manifest.json").write_text("{}")
    (tmp_path / ".validation.json.tmp").write_text("[")
    assert clean_temp_files(tmp_path) == 3
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["manifest.json"]


def test_lease_one_engine_per_database(tmp_path):
    from backend.jobs.store import Store
    st = Store(f"sqlite:///{tmp_path / 'l.db'}")
    assert st.lease() is None and st.lease_claim("A", None)
    assert not st.lease_claim("B", None)  # held
    seen = st.lease()
    assert st.lease_renew("A") and st.lease() != seen
    assert not st.lease_claim("B", seen)  # A renewed since B looked: no takeover
    seen = st.lease()
    assert st.lease_claim("B", seen) and st.lease()[0] == "B"  # A stopped renewing
    assert not st.lease_renew("A")  # A learns it lost the lease
    st.lease_release("B")
    assert st.lease() is None


def test_wide_and_utf16_csv_files_are_recognised():
    """Was 'unknown file format': the sniffer read 4 KiB (a 20 000-column header is longer)
    and refused every file with a NUL byte (UTF-16)."""
    from backend.io import detect_format, read_measurement
    n = 20_000
    head = "time [s]," + ",".join(f"a{i} [g]" for i in range(n)) + "\n"
    rows = "".join(f"{k / 100}," + ",".join("0.1" for _ in range(n)) + "\n" for k in range(3))
    wide = (head + rows).encode()
    assert len(head) > 4096 and detect_format(wide, "wide.csv") == "csv"
    s = read_measurement(wide, "wide.csv", channel=f"a{n - 1}")
    assert len(s) == 1 and s[0].channel == f"a{n - 1}" and s[0].fs == pytest.approx(100.0)
    text = "time [s]\ta [g]\n0.0\t0.1\n0.001\t0.2\n0.002\t0.1\n"
    for enc in ("utf-16", "utf-16-be"):
        data = text.encode(enc) if enc == "utf-16" else b"\xfe\xff" + text.encode(enc)
        assert detect_format(data, "u16.txt") == "csv", enc
        assert read_measurement(data, "u16.txt")[0].data[1] == pytest.approx(0.2 * 9.80665)
