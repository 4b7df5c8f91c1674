"""Analysis plug-ins (docs/plugins.md): a kind added from outside the package joins the scenario
contract, the API's validation, the workers and ``trackvib metrics``.

The plug-in is tests/plugin_sdof.py, the closed-form step response of a single-degree-of-freedom
oscillator; its numbers are checked here against an independent numerical integration of
m·ẍ + c·ẋ + k·x = F0 (scipy.integrate.solve_ivp), not against themselves.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from backend.client import metric_values

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = "tests.plugin_sdof"
KIND = "sdof_step"


def _forget_plugin() -> None:
    """Undo the plug-in's registration in this process (the registries are per process)."""
    from solvers import config as cfg
    from solvers import metrics as M
    from solvers import run as srun
    if cfg._ANALYSIS_MODELS.pop(KIND, None) is not None:
        cfg._rebuild_analysis_union()
    srun._ANALYSES.pop(KIND, None)
    M.CATALOGUE.pop(KIND, None)
    sys.modules.pop(PLUGIN, None)


@pytest.fixture
def plugin():
    _forget_plugin()
    from solvers.run import load_plugins
    load_plugins([PLUGIN])
    yield sys.modules[PLUGIN]
    _forget_plugin()


def _scenario(**analysis) -> dict:
    from solvers.presets import get_preset
    d = get_preset("ldv-reference").model_dump(mode="json")
    d["analysis"] = {"kind": KIND, **analysis}
    return d


def _ode(m, k, zeta, F0, t_end):
    """Reference: the equation of motion integrated numerically (RK45 to rtol 1e-10)."""
    from scipy.integrate import solve_ivp
    c = 2 * zeta * math.sqrt(k * m)
    return solve_ivp(lambda t, y: [y[1], (F0 - c * y[1] - k * y[0]) / m], (0.0, t_end), [0.0, 0.0],
                     method="RK45", rtol=1e-10, atol=1e-16, dense_output=True).sol


def test_the_plugin_kind_is_refused_until_registered():
    from pydantic import ValidationError

    from solvers.config import Scenario, analysis_kinds
    _forget_plugin()
    assert KIND not in analysis_kinds()
    with pytest.raises(ValidationError, match=r"Input tag 'sdof_step' found using 'kind' does not match"):
        Scenario.model_validate(_scenario())


def test_plugin_response_matches_the_equation_of_motion(plugin):
    """The registered analysis runs through solvers.run like a built-in one, and its closed form
    agrees with a numerical integration of the ODE (RK45, rtol 1e-10): the series to 1e-8 of the
    static deflection (the integration reaches 2e-10 over the ~30 periods); the first peak (a zero
    of the integrated velocity), its height and the damped period (to the second peak) to 1e-9
    (the integration reaches 2e-11)."""
    from solvers import metrics as M
    from solvers.config import Scenario, analysis_kinds
    from solvers.run import run
    assert KIND in analysis_kinds() and M.catalogue(KIND)
    m, k, zeta, F0 = 250.0, 1.0e8, 0.05, 50e3
    sc = Scenario.model_validate(_scenario(mass=m, stiffness=k, damping_ratio=zeta, force=F0, duration=0.2))
    calls = []
    res = run(sc, lambda f, msg: calls.append(f))
    assert res.kind == KIND and calls[0] == 0.0 and calls[-1] == 1.0
    t, x = res.arrays["t"], res.arrays["x"]
    sol = _ode(m, k, zeta, F0, 0.2)
    static = F0 / k
    assert np.max(np.abs(x - sol(t)[0])) < 1e-8 * static
    # the peaks of the integrated motion: zeros of its velocity (a maximum of x is flat, its velocity is not)
    from scipy.optimize import brentq
    tp = res.metrics["peak_time [s]"]
    t1 = brentq(lambda u: sol(u)[1], 0.5 * tp, 1.5 * tp, xtol=1e-15)
    t2 = brentq(lambda u: sol(u)[1], 2.5 * tp, 3.5 * tp, xtol=1e-15)  # the next maximum, one damped period on
    assert tp == pytest.approx(t1, rel=1e-9)
    assert res.metrics["peak_displacement [m]"] == pytest.approx(float(sol(t1)[0]), rel=1e-9)
    assert res.metrics["damped_frequency [Hz]"] == pytest.approx(1 / (t2 - t1), rel=1e-9)
    assert res.metrics["natural_frequency [Hz]"] == pytest.approx(math.sqrt(k / m) / (2 * math.pi), rel=1e-12)
    # every metric the run writes is in its catalogue (what trackvib metrics lists)
    assert all(M.lookup(KIND, key) for key in res.metrics)


def test_registration_refuses_a_bad_plugin(plugin):
    from typing import Literal

    from pydantic import BaseModel

    from solvers.config import analysis_kinds
    from solvers.run import analyses, register_analysis

    class NoKind(BaseModel):
        mass: float = 1.0

    class Passage(BaseModel):  # a built-in kind's name: the contract of 'passage' is not replaceable
        kind: Literal["passage"] = "passage"

    class Ok(BaseModel):
        kind: Literal["plugin_ok"] = "plugin_ok"

    with pytest.raises(TypeError, match=r"kind: Literal\['<name>'\] = '<name>'"):
        register_analysis(NoKind, lambda s, p=None: None)
    with pytest.raises(ValueError, match=r"kind: 'passage' is already the analysis solvers.config.PassageAnalysis"):
        register_analysis(Passage, lambda s, p=None: None)
    with pytest.raises(ValueError, match=r"metrics\[0\] of 'plugin_ok': 'peak' is not 'name \[unit\]'"):
        register_analysis(Ok, lambda s, p=None: None, metrics=[("peak", "largest value")])
    assert "plugin_ok" not in analysis_kinds() and "plugin_ok" not in analyses()  # nothing half-registered
    before = analysis_kinds()
    register_analysis(plugin.SdofStepAnalysis, plugin.run, metrics=plugin.METRICS)  # a second import: a no-op
    assert analysis_kinds() == before


@pytest.fixture(scope="module")
def service(tmp_path_factory):
    """The app with the plug-in in TRACKVIB_ANALYSIS_MODULES, one embedded Dask worker."""
    from fastapi.testclient import TestClient

    from backend.app import create_app
    from backend.core.settings import Settings
    _forget_plugin()
    s = Settings(data_dir=tmp_path_factory.mktemp("data"), workers=1, require_keys=True,
                 analysis_modules=[PLUGIN], poll_interval=0.1, heartbeat_interval=0.3)
    app = create_app(s)
    with TestClient(app) as client:
        _, key = app.state.store.add_user("alice")
        yield client, {"X-API-Key": key}
    _forget_plugin()


@pytest.mark.slow  # an app with a Dask worker: ~30 s
def test_the_service_validates_runs_and_lists_the_plugin(service):
    c, H = service
    # the schema the browser's forms are built from offers the kind, with its units
    sch = c.get("/api/v1/schema").json()
    assert sch["properties"]["analysis"]["discriminator"]["mapping"][KIND].endswith("/SdofStepAnalysis")
    assert sch["$defs"]["SdofStepAnalysis"]["properties"]["stiffness"]["description"].endswith("[N/m]")
    doc = c.get("/openapi.json").json()
    assert KIND in doc["components"]["schemas"]["Scenario"]["properties"]["analysis"]["discriminator"]["mapping"]
    # the API's validation (in the request processes): a bad field is a 422 naming it
    r = c.post("/api/v1/jobs", json={"scenario": _scenario(damping_ratio=1.5)}, headers=H)
    assert r.status_code == 422, r.text
    err = r.json()["detail"][0]
    assert err["loc"][-1] == "damping_ratio" and "less than 1" in err["msg"]
    r = c.post("/api/v1/jobs", json={"scenario": _scenario(fs=100.0)}, headers=H)
    assert r.status_code == 422 and "fs: 100 Hz samples the natural frequency" in r.text
    # accepted and run by a Dask worker
    m, k, zeta, F0 = 120.0, 4.0e7, 0.1, 20e3
    r = c.post("/api/v1/jobs", json={"scenario": _scenario(mass=m, stiffness=k, damping_ratio=zeta, force=F0)}, headers=H)
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    end = time.monotonic() + 120
    while True:
        j = c.get(f"/api/v1/jobs/{jid}", params={"wait": 5}, headers=H).json()
        if j["state"] in ("succeeded", "failed", "cancelled") or time.monotonic() > end:
            break
    assert j["state"] == "succeeded", j
    assert j["kind"] == KIND
    mv = metric_values(j["metrics"])   # the service answers with typed metrics (name, unit, value)
    assert {(m["name"], m["unit"]) for m in j["metrics"]} >= {("dynamic_amplification", "-"), ("peak_time", "s")}
    amp = 1 + math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2))
    assert mv["dynamic_amplification [-]"] == pytest.approx(amp, rel=1e-12)
    assert mv["peak_displacement [m]"] == pytest.approx(F0 / k * amp, rel=1e-12)
    sol = _ode(m, k, zeta, F0, 0.2)
    x = c.get(f"/api/v1/jobs/{jid}/series/x", params={"max_points": 10000}, headers=H).json()
    assert x["unit"] == "m" and x["axis_unit"] == "s" and not x["decimated"] and x["n_total"] == 4001
    assert np.max(np.abs(np.asarray(x["y"]) - sol(np.asarray(x["x"]))[0])) < 1e-8 * F0 / k  # as stored by the worker
    # the metric catalogue of the service lists it
    rows = c.get("/api/v1/metrics", params={"kind": KIND}, headers=H).json()
    assert {r["metric"] for r in rows} == {p for p, _ in sys.modules[PLUGIN].METRICS}
    tp = mv["peak_time [s]"]
    assert float(sol(tp)[0]) == pytest.approx(mv["peak_displacement [m]"], rel=1e-9)


def _cli(args, env_extra, cwd):
    env = {k: v for k, v in os.environ.items() if k != "TRACKVIB_ANALYSIS_MODULES"}
    env.update(env_extra)
    return subprocess.run([sys.executable, "-m", "backend.cli", *args], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=120)


@pytest.mark.slow  # five CLI subprocesses: 3.2 CPU-s of the fast tier (issue 17)
def test_trackvib_metrics_lists_a_plugin_from_the_setting_or_an_entry_point(tmp_path):
    py = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    r = _cli(["metrics", KIND], {"PYTHONPATH": py}, tmp_path)
    assert r.returncode == 2 and f"{KIND!r} is not an analysis kind" in r.stderr  # not loaded: unknown
    r = _cli(["metrics", KIND], {"PYTHONPATH": py, "TRACKVIB_ANALYSIS_MODULES": json.dumps([PLUGIN])}, tmp_path)
    assert r.returncode == 0, r.stderr
    assert "peak_displacement [m]" in r.stdout and "natural_frequency [Hz]" in r.stdout
    # an installed distribution declaring the entry point (what `pip install` of a plug-in leaves)
    dist = tmp_path / "site" / "trackvib_sdof_plugin-0.1.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: trackvib-sdof-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[trackvib.analyses]\n{KIND} = {PLUGIN}\n")
    r = _cli(["metrics", "--json"], {"PYTHONPATH": os.pathsep.join([str(tmp_path / "site"), py])}, tmp_path)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    assert {x["metric"] for x in rows if x["kind"] == KIND} >= {"peak_time [s]", "dynamic_amplification [-]"}
    # the "module:function" form: the module is imported, then the function called (here only the
    # call registers the kind, so a loader that skipped it would leave the kind unknown)
    (dist / "entry_points.txt").write_text(f"[trackvib.analyses]\n{KIND} = tests.plugin_setup:setup\n")
    r = _cli(["metrics", KIND], {"PYTHONPATH": os.pathsep.join([str(tmp_path / "site"), py])}, tmp_path)
    assert r.returncode == 0, r.stderr
    assert "peak_displacement [m]" in r.stdout
    # a plug-in that cannot be imported stops the command, naming it
    (dist / "entry_points.txt").write_text(f"[trackvib.analyses]\n{KIND} = tests.no_such_plugin\n")
    r = _cli(["metrics"], {"PYTHONPATH": os.pathsep.join([str(tmp_path / "site"), py])}, tmp_path)
    assert r.returncode == 2 and "analysis plug-in sdof_step = 'tests.no_such_plugin'" in r.stderr
