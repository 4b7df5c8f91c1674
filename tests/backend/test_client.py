"""backend.client against the real service (uvicorn + external Dask + PostgreSQL)."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from backend.client import ServiceError, TrackVibClient, check_gates, metric_values, parse_gate
from tests.backend.conftest import base_scenario, sweep_scenario

DATA = Path(__file__).resolve().parents[1] / "data"


def test_parse_gate():
    assert parse_gate("sleeper.max_peak [m/s^2] > 0.5") == ("sleeper.max_peak [m/s^2]", ">", 0.5)
    assert parse_gate("x<=-1e-3") == ("x", "<=", -1e-3)
    for bad in ("x >> 1", "x > ", "> 3", "x ~ 3", "x > abc"):
        with pytest.raises(ValueError, match="--fail-if"):
            parse_gate(bad)


def test_check_gates():
    m = {"peak [m/s^2]": 7.5, "rms [m/s^2]": 1.0, "undefined [-]": None}
    assert check_gates(m, ["peak > 10", "rms [m/s^2] >= 1.5"]) == []
    assert check_gates(m, ["peak > 5"]) == ["gate failed: peak [m/s^2] = 7.5 > 5"]
    assert check_gates(m, ["rms == 1"]) == ["gate failed: rms [m/s^2] = 1 == 1"]
    assert "not a number" in check_gates(m, ["undefined < 1"])[0]  # NaN never passes silently
    assert "not in the result" in check_gates(m, ["nope > 1"])[0]


def test_client_round_trip(pg_server, tmp_path):
    with TrackVibClient(pg_server["url"], pg_server["key"]) as c:
        assert c.health()["status"] == "ok"
        job = c.submit(base_scenario(steps=3, dt=0.02, via="client"))
        assert job["state"] == "queued"
        job = c.wait(job["id"], timeout=60)
        assert job["state"] == "succeeded" and check_gates(job["metrics"], ["peak > 100"]) == []
        assert metric_values(c.result(job["id"])["metrics"])["peak [m/s^2]"] == 7.5
        s = c.series(job["id"], "a", max_points=100)
        assert len(s["y"]) <= 100 and max(s["y"]) == 7.5
        p = c.download(job["id"], tmp_path / "r.json")
        assert json.loads(p.read_text())["kind"] == "receptance"
        assert c.download(job["id"], tmp_path / "a.csv", "csv", series="a").read_text().startswith("t [s],a [m/s^2]")
        again = c.submit(base_scenario(steps=3, dt=0.02, via="client"), use_cache=True)
        assert again["cached"] and again["id"] == job["id"]
        assert job["id"] in [j["id"] for j in c.jobs(state="succeeded")]
        m = c.upload(DATA / "sine_comma.csv")
        assert m["id"] in [x["id"] for x in c.measurements()]
        with pytest.raises(ServiceError) as e:
            c.upload(DATA / "sine_comma.csv", quantity="velocity")
        assert e.value.status == 422 and "velocity" in str(e.value)
        with pytest.raises(ServiceError) as e:
            c.submit(preset="no-such-preset")
        assert e.value.status == 404


def test_fan_out_on_the_external_cluster(pg_server):
    with TrackVibClient(pg_server["url"], pg_server["key"]) as c:
        vals = [4e7, 6e7, 8e7, 1e8]
        job = c.wait(c.submit(sweep_scenario(vals, steps=3, dt=0.1))["id"], timeout=60)
        assert job["state"] == "succeeded", job
        rows = {t["name"]: t["rows"] for t in c.result(job["id"])["tables"]}["sweep"]
        assert [r["stiffness [N/m]"] for r in rows] == vals
        assert len({r["pid [-]"] for r in rows}) == 2  # both dask worker processes computed parts
