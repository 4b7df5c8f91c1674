"""/docs and /redoc work without internet, and the OpenAPI declares the API-key schemes.

Issue 16: FastAPI's default pages load Swagger UI/ReDoc from a CDN (blank offline), and the
OpenAPI had no ``securitySchemes`` (no Authorize button). No lifespan is needed for these
routes, so the app is used without starting its engine.
"""
from __future__ import annotations

import re

import pytest
from fastapi.testclient import TestClient

from backend.app import create_app
from backend.core.settings import Settings


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    s = Settings(data_dir=tmp_path_factory.mktemp("d"), require_keys=True)
    return TestClient(create_app(s, start_engine=False))


URL_ATTR = re.compile(r"""(?:src|href)\s*=\s*["']([^"']+)["']|url\s*:\s*["']([^"']+)["']""")


@pytest.mark.parametrize("page", ["/docs", "/redoc"])
def test_docs_pages_load_only_local_assets(client, page):
    r = client.get(page)
    assert r.status_code == 200, r.text
    html = r.text
    assert "http://" not in html and "https://" not in html, f"{page} names an external URL"
    urls = [a or b for a, b in URL_ATTR.findall(html)]
    assert urls, f"{page}: no asset found in the page"
    for u in urls:  # every script, stylesheet and the OpenAPI it loads is served here
        a = client.get(u)
        assert a.status_code == 200 and len(a.content) > 0, f"{page}: {u} -> {a.status_code}"
    if page == "/docs":
        assert any(u.endswith("swagger-ui-bundle.js") for u in urls)
    else:
        assert any(u.endswith("redoc.standalone.js") for u in urls)


def test_openapi_declares_the_key_schemes(client):
    doc = client.get("/openapi.json").json()
    schemes = doc["components"]["securitySchemes"]
    assert schemes["ApiKey"] == {**schemes["ApiKey"], "type": "apiKey", "in": "header", "name": "X-API-Key"}
    assert schemes["Bearer"]["type"] == "http" and schemes["Bearer"]["scheme"].lower() == "bearer"
    ops = doc["paths"]["/api/v1/jobs"]
    # a route that needs the user lists both ways to send the key; the health check none
    assert {k for s in ops["post"]["security"] for k in s} == {"ApiKey", "Bearer"}
    assert "security" not in doc["paths"]["/api/v1/health"]["get"]



def test_metrics_route_lists_names_units_meanings(client):
    rows = client.get("/api/v1/metrics", params={"preset": "solares-feve"}).json()
    by = {r["metric"]: r for r in rows}
    assert by["sleeper.max_peak [m/s^2]"]["unit"] == "m/s^2" and by["sleeper.max_peak [m/s^2]"]["meaning"]
    assert {r["kind"] for r in rows} == {"passage"}
    every = client.get("/api/v1/metrics").json()
    assert {"passage", "rig", "vehicle_dynamics"} <= {r["kind"] for r in every}
    rig = client.get("/api/v1/metrics", params={"kind": "rig"}).json()
    assert "dynamic_factor [-]" in {r["metric"] for r in rig}
    r = client.get("/api/v1/metrics", params={"kind": "nope"})
    assert r.status_code == 404 and "kinds:" in r.json()["detail"]
    r = client.get("/api/v1/metrics", params={"kind": "rig", "preset": "solares-feve"})
    assert r.status_code == 422 and "passage" in r.json()["detail"]


def test_metrics_cli(capsys):
    import json

    from backend.service_cli import main
    assert main(["metrics", "--preset", "solares-feve", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert "sleeper.max_peak [m/s^2]" in {r["metric"] for r in rows}
    assert main(["metrics", "nope"]) == 2 and "not an analysis kind" in capsys.readouterr().err
    assert main(["metrics", "rig", "--preset", "tradys"]) == 2


def _resolve(doc, schema):
    while "$ref" in schema:
        schema = doc["components"]["schemas"][schema["$ref"].rsplit("/", 1)[1]]
    return schema


def test_openapi_result_response_is_typed(client):
    """Issue 17: the result's metrics, tables, series and provenance are models in the OpenAPI,
    not free dicts (the browser and generated clients read fields, not parsed keys)."""
    doc = client.get("/openapi.json").json()
    ok = doc["paths"]["/api/v1/jobs/{job_id}/result"]["get"]["responses"]["200"]["content"]["application/json"]["schema"]
    res = _resolve(doc, ok)
    props = res["properties"]
    metric = _resolve(doc, props["metrics"]["items"])
    assert {"name", "unit", "value", "key"} <= set(metric["required"]) and "description" in metric["properties"]
    assert metric["properties"]["unit"]["type"] == "string"
    assert {"number", "null"} == {t.get("type") for t in metric["properties"]["value"]["anyOf"]}
    prov = _resolve(doc, props["provenance"])
    assert {"model", "package_version", "scenario_hash", "inputs_hash", "created", "steps"} <= set(prov["properties"])
    step = _resolve(doc, prov["properties"]["steps"]["items"])
    assert {"name", "parameters"} <= set(step["properties"])
    table = _resolve(doc, props["tables"]["items"])
    column = _resolve(doc, table["properties"]["columns"]["items"])
    assert {"name", "columns", "rows"} <= set(table["properties"]) and {"key", "name", "unit"} <= set(column["properties"])
    series = _resolve(doc, props["series"]["items"])
    assert {"name", "quantity", "unit", "axis", "label", "group", "length"} == set(series["properties"])
    # the job's metrics are the same Metric model
    job = _resolve(doc, doc["components"]["schemas"]["JobOut"])
    assert _resolve(doc, job["properties"]["metrics"]["items"]) == metric


def test_series_info_is_the_solvers_series_meta():
    """One definition of a series' description: the API's SeriesInfo extends solvers.results.SeriesMeta."""
    from backend.api.schemas import SeriesInfo
    from solvers.results import SeriesMeta
    assert issubclass(SeriesInfo, SeriesMeta) and set(SeriesInfo.model_fields) == set(SeriesMeta.model_fields) | {"length"}


def test_openapi_result_carries_the_typed_diagnosis_report(client):
    """Issues 10 and 17: the diagnosis' findings are typed in the result's OpenAPI (verdict,
    findings with parameters, units and misfits, unexplained residual), not a free dict."""
    doc = client.get("/openapi.json").json()
    ok = doc["paths"]["/api/v1/jobs/{job_id}/result"]["get"]["responses"]["200"]["content"]["application/json"]["schema"]
    props = _resolve(doc, ok)["properties"]
    ref = next(s for s in props["diagnosis"]["anyOf"] if "$ref" in s)
    rep = _resolve(doc, ref)
    assert {"verdict", "causes", "top_cause"} <= set(rep["required"])
    assert set(rep["properties"]["verdict"]["enum"]) == {"explained", "none", "unexplained"}
    finding = _resolve(doc, rep["properties"]["findings"]["items"])
    fp = finding["properties"]
    assert {"wheel_flat", "rail_joint", "speed_error"} <= set(fp["cause"]["enum"])
    assert fp["parameters"]["type"] == "object" and "additionalProperties" in fp["parameters"]  # a free name → value mapping
    assert "[%]" in fp["gain_pct"]["description"] and "[dB]" in fp["validation_spectrum_after"]["description"]
    assert "[-]" in fp["validation_time_before"]["description"]
    par = _resolve(doc, fp["parameter_table"]["items"])
    assert {"name", "value", "unit", "uncertainty"} <= set(par["properties"])
    un = _resolve(doc, next(s for s in rep["properties"]["unexplained_residual"]["anyOf"] if "$ref" in s))
    assert {"reasons", "unexplained", "chain_faults", "per_data_set"} <= set(un["properties"])
    assert "deprecated copy" in props["info"]["description"]
