"""Test double of an analysis for the job-engine tests (imported on the Dask workers).

It replaces the runner of the ``receptance`` kind -- in the test processes and the test
workers only (``TRACKVIB_ANALYSIS_MODULES=jobdouble``) -- by a controllable job: the
scenario ``description`` holds JSON ``{"steps": n, "dt": s, "fail": msg, "ignore_cancel":
bool, "die": bool (SIGKILL own worker), "spin": iterations of CPU work instead of sleeping, "n": array length}``. It replaces a built-in kind rather than adding one (a plug-in
could, docs/plugins.md) so that the product's ``sweep`` split/merge stays real and fans out
over these parts. It calls ``progress`` every step like a solver (so cancel reaches it).

The API process imports the analysis modules too (for the contract: schema, metrics,
OpenAPI), so the double replaces the runner only in the processes that validate or run jobs,
the children of a Dask nanny or of the request pool: a test process that starts an app keeps
the real ``receptance`` for the tests that run it later.
"""
from __future__ import annotations

import json
import multiprocessing
import os
import time

import numpy as np

from solvers import run as srun
from solvers.results import Provenance, Result

srun._load()  # product registrations first, so this override wins


def params(scenario) -> dict:
    try:
        return json.loads(scenario.description or "{}")
    except json.JSONDecodeError:
        return {}


def sleepy(scenario, progress=None) -> Result:
    p = params(scenario)
    steps, dt = int(p.get("steps", 5)), float(p.get("dt", 0.02))
    for i in range(steps):
        if progress is not None and not p.get("ignore_cancel"):
            progress(i / steps, f"step {i + 1} of {steps}")
        if p.get("spin"):  # a fixed amount of CPU work instead of sleeping (scale-out benchmark)
            for _ in range(int(p["spin"])):
                np.sqrt(np.arange(2000.0)).sum()
        else:
            time.sleep(dt)
        if p.get("die") and i >= steps // 2:  # the worker process dies hard (every attempt)
            os.kill(os.getpid(), 9)
        if p.get("fail") and i >= steps // 2:
            raise ValueError(f"double: {p['fail']}")
    n = int(p.get("n", 1000))
    t = np.arange(n) / 1000.0
    y = np.sin(2 * np.pi * 5 * t)
    if n > 10:
        y[n // 3] = 7.5  # a spike the decimation must keep
    r = Result(kind="receptance", scenario=scenario.model_dump(mode="json"),
               provenance=Provenance(model="test double", scenario_hash=scenario.scenario_hash()),
               metrics={"peak [m/s^2]": float(np.max(y)), "stiffness [N/m]": scenario.track.ballast.stiffness,
                        "pid [-]": float(os.getpid()), "undefined [-]": float("nan")})
    r.add("t", t, quantity="time", unit="s", group="accelerogram")
    r.add("a", y, quantity="acceleration", unit="m/s^2", axis="t", group="accelerogram")
    return r


if multiprocessing.parent_process() is not None:
    srun.register("receptance", run=sleepy)
