"""A client generated from the live OpenAPI document works (issue 16: "an OpenAPI-generated
client works against the live schema").

openapi-python-client (the maintained Python generator) builds a package from the running
app's /openapi.json; the test then uses it, with the API key through its
AuthenticatedClient, for the calls another tool would make: health, metric names, submit
(preset short form is not run here: it would run real physics; a scenario of the job double
is), wait, result. The generator's HTTP client is the in-process app (TestClient).
"""
from __future__ import annotations

import importlib
import json
import shutil
import subprocess
import sys

import pytest

from conftest import base_scenario


@pytest.fixture(scope="module")
def generated(app_env, tmp_path_factory):
    exe = shutil.which("openapi-python-client") or str(__import__("pathlib").Path(sys.executable).parent / "openapi-python-client")
    tmp = tmp_path_factory.mktemp("gen")
    (tmp / "openapi.json").write_text(json.dumps(app_env["client"].get("/openapi.json").json()))
    (tmp / "cfg.yaml").write_text("post_hooks: []\n")  # no ruff formatting step
    r = subprocess.run([exe, "generate", "--path", str(tmp / "openapi.json"), "--config", str(tmp / "cfg.yaml"),
                        "--meta", "none", "--output-path", str(tmp / "tvgen")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    sys.path.insert(0, str(tmp))
    try:
        yield importlib.import_module("tvgen"), r.stdout + r.stderr
    finally:
        sys.path.remove(str(tmp))


def test_generated_client_submits_waits_and_reads(app_env, generated):
    tv, _ = generated
    from tvgen.api.jobs import get_job_api_v1_jobs_job_id_get as get_job
    from tvgen.api.jobs import result_api_v1_jobs_job_id_result_get as get_result
    from tvgen.api.jobs import submit_api_v1_jobs_post as submit
    from tvgen.api.meta import health_api_v1_health_get as health
    from tvgen.api.meta import metric_names_api_v1_metrics_get as metric_names
    from tvgen.models import JobCreate

    c = app_env["client"]
    key = app_env["alice"]["X-API-Key"]
    client = tv.AuthenticatedClient(base_url="http://testserver", token=key, prefix="", auth_header_name="X-API-Key")
    client.set_httpx_client(c)
    c.headers.pop("X-API-Key", None)
    try:
        c.headers["X-API-Key"] = key  # set_httpx_client bypasses the client's own header set-up
        assert health.sync(client=client).status == "ok"
        names = {m.metric for m in metric_names.sync(client=client, preset="solares-feve")}
        assert "sleeper.max_peak [m/s^2]" in names
        job = submit.sync(client=client, body=JobCreate.from_dict({"scenario": base_scenario(steps=2, dt=0.01)}))
        assert job.state == "queued", job
        j = get_job.sync(job_id=job.id, client=client, wait=30)
        assert j.state == "succeeded", j
        res = get_result.sync(job_id=job.id, client=client)
        typed = {m.key: (m.name, m.unit, m.value) for m in res.metrics}  # typed models, not a free dict
        assert typed["peak [m/s^2]"] == ("peak", "m/s^2", 7.5)
        assert res.provenance.scenario_hash == j.scenario_hash and res.provenance.model
    finally:
        c.headers.pop("X-API-Key", None)


def test_the_generator_drops_no_schema(generated):
    """Two models named alike (IrregularitySpectrum of the rig and of vehicle dynamics) made
    the generator drop Scenario's vehicle-dynamics analysis; the OpenAPI names them apart."""
    _, log = generated
    assert "Unable to" not in log and "Failure to process" not in log, log[-3000:]
