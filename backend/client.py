"""A small Python client of the TrackVib service (httpx): submit, wait, gate, download.

>>> from backend.client import TrackVibClient                      # doctest: +SKIP
>>> c = TrackVibClient("http://127.0.0.1:8000", api_key=None)
>>> job = c.submit(scenario_dict)               # or c.submit(preset="solares-feve")
>>> job = c.wait(job["id"], timeout=600)
>>> failures = check_gates(job["metrics"], ["sleeper.max_peak [m/s^2] > 0.5"])
"""
from __future__ import annotations

import json
import math
import operator
import re
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Optional

import httpx

TERMINAL = ("succeeded", "failed", "cancelled")
_OPS = {"<=": operator.le, ">=": operator.ge, "==": operator.eq, "!=": operator.ne,
        "<": operator.lt, ">": operator.gt}
_GATE = re.compile(r"^\s*(?P<metric>.+?)\s*(?P<op><=|>=|==|!=|<|>)\s*(?P<limit>[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)\s*$")


class ServiceError(RuntimeError):
    """The server answered with an error; ``status`` and ``detail`` say which."""

    def __init__(self, status: int, detail: Any):
        self.status, self.detail = status, detail
        super().__init__(f"HTTP {status}: {_detail_text(detail)}")


def _detail_text(detail: Any) -> str:
    if isinstance(detail, list):  # FastAPI validation errors
        out = []
        for e in detail:
            loc = ".".join(str(p) for p in e.get("loc", []) if p != "body")
            out.append(f"{loc}: {e.get('msg', '')}")
        return "; ".join(out)
    return str(detail)


def parse_gate(text: str) -> tuple[str, str, float]:
    """``"metric > limit"`` → (metric, op, limit). The job fails the gate when the comparison
    is TRUE (``--fail-if``). Metric names may contain spaces and a ``[unit]``."""
    m = _GATE.match(text)
    if not m or m["metric"][-1] in "<>=!":
        raise ValueError(f"--fail-if: cannot read {text!r}; write 'METRIC OP NUMBER' with OP one of "
                         f"{', '.join(_OPS)}, e.g. 'sleeper.max_peak [m/s^2] > 0.5'")
    return m["metric"], m["op"], float(m["limit"])


def metric_values(metrics: Any) -> dict[str, Optional[float]]:
    """``{"name [unit]": value}`` of a job's or result's metrics: the typed list the service
    answers with (``[{"name", "unit", "value", ...}]``) or the mapping older servers and stored
    reports have (``{"name [unit]": value}``). ValueError naming the entry it cannot read."""
    if metrics is None:
        return {}
    if isinstance(metrics, Mapping):
        return dict(metrics.items())
    out: dict[str, Optional[float]] = {}
    for i, m in enumerate(metrics):
        if not isinstance(m, Mapping) or not {"name", "unit", "value"} <= set(m):
            raise ValueError(f"metrics[{i}]: expected an object with name, unit and value, got {str(m)[:200]!r}")
        out[f"{m['name']} [{m['unit']}]"] = m["value"]
    return out


def _find_metric(metrics: dict, name: str) -> Optional[str]:
    if name in metrics:
        return name
    hits = [k for k in metrics if k.split(" [")[0] == name]
    return hits[0] if len(hits) == 1 else None


def evaluate_gates(metrics: Any, gates: list[str]) -> list[dict]:
    """One row per ``--fail-if`` gate: ``{gate, metric, value, op, limit, passed, message}``.

    ``metrics`` is a job's ``metrics`` (the typed list, or the older mapping; see
    :func:`metric_values`). ``passed`` is False when the comparison holds (the gate trips), when
    the result lacks the metric, or when its value is NaN/null."""
    metrics = metric_values(metrics)
    rows = []
    for g in gates:
        name, op, limit = parse_gate(g)
        key = _find_metric(metrics, name)
        row = {"gate": g, "metric": key or name, "value": None, "op": op, "limit": limit, "passed": False}
        if key is None:
            row["message"] = f"gate {g!r}: metric {name!r} is not in the result; available: {', '.join(sorted(metrics))}"
        else:
            v = metrics[key]
            if v is None or not math.isfinite(float(v)):
                row["message"] = f"gate {g!r}: {key} is {v} (not a number)"
            else:
                row["value"] = float(v)
                if _OPS[op](float(v), limit):
                    row["message"] = f"gate failed: {key} = {float(v):.6g} {op} {limit:g}"
                else:
                    row["passed"] = True
                    row["message"] = f"gate holds: {key} = {float(v):.6g}, not {op} {limit:g}"
        rows.append(row)
    return rows


def check_gates(metrics: Any, gates: list[str]) -> list[str]:
    """The reasons the result fails the ``--fail-if`` gates (empty list: all hold).

    A gate on a metric the result lacks, or whose value is NaN/null, fails."""
    return [r["message"] for r in evaluate_gates(metrics, gates) if not r["passed"]]


def junit_xml(job: Optional[dict], gates: list[dict], error: str = "", seconds: float = 0.0) -> str:
    """A JUnit XML report (read by GitHub Actions, GitLab, Jenkins): the suite ``trackvib``
    with a case ``job`` (fails when the job did not succeed) and one case per gate."""
    import xml.etree.ElementTree as ET
    cases = []
    state = (job or {}).get("state", "not run")
    jc = ET.Element("testcase", classname="trackvib.job", name=f"job {(job or {}).get('id', '')}".strip(),
                    time=f"{seconds:.3f}")
    if state != "succeeded":
        f = ET.SubElement(jc, "failure", message=f"job {state}: {(job or {}).get('message', '') or error}"[:500])
        f.text = error or (job or {}).get("error", "") or ""
    cases.append(jc)
    for r in gates:
        c = ET.Element("testcase", classname="trackvib.gate", name=r["gate"], time="0")
        if not r["passed"]:
            ET.SubElement(c, "failure", message=r["message"][:500]).text = r["message"]
        else:
            ET.SubElement(c, "system-out").text = r["message"]
        cases.append(c)
    n_fail = sum(1 for c in cases if c.find("failure") is not None)
    suite = ET.Element("testsuite", name="trackvib", tests=str(len(cases)), failures=str(n_fail), errors="0",
                       skipped="0", time=f"{seconds:.3f}")
    suite.extend(cases)
    root = ET.Element("testsuites", tests=str(len(cases)), failures=str(n_fail))
    root.append(suite)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


class TrackVibClient:
    def __init__(self, server: str, api_key: Optional[str] = None, timeout: float = 60.0):
        headers = {"X-API-Key": api_key} if api_key else {}
        self.http = httpx.Client(base_url=server.rstrip("/"), headers=headers, timeout=timeout)

    def close(self) -> None:
        self.http.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _req(self, method: str, url: str, **kw) -> httpx.Response:
        r = self.http.request(method, url, **kw)
        if r.status_code >= 400:
            try:
                detail = r.json().get("detail", r.text)
            except (ValueError, AttributeError):  # not JSON (a proxy's HTML page), or JSON but not an object
                detail = r.text
            err = ServiceError(r.status_code, detail)
            err.retry_after = r.headers.get("retry-after")
            raise err
        return r

    # ------------------------------------------------------------------ jobs
    def health(self) -> dict:
        return self._req("GET", "/api/v1/health").json()

    def submit(self, scenario: Any = None, *, preset: Optional[str] = None, changes: Optional[dict] = None,
               use_cache: bool = False, name: str = "", retry_429: float = 60.0) -> dict:
        """Submit a scenario (dict, JSON string or pydantic model) or a preset, optionally with
        ``changes`` (dotted path → value, e.g. ``{"speed": 20}``); returns the job.
        A full queue (429) is retried after Retry-After for up to ``retry_429`` seconds."""
        body: dict = {"use_cache": use_cache, "name": name}
        if preset is not None:
            body["preset"] = preset
            if changes:
                body["changes"] = changes
        else:
            if hasattr(scenario, "model_dump"):
                scenario = scenario.model_dump(mode="json")
            elif isinstance(scenario, str):
                scenario = json.loads(scenario)
            body["scenario"] = scenario
        end = time.monotonic() + retry_429
        while True:
            try:
                return self._req("POST", "/api/v1/jobs", json=body).json()
            except ServiceError as exc:
                if exc.status != 429 or time.monotonic() > end:
                    raise
                time.sleep(float(getattr(exc, "retry_after", 2) or 2))

    def get(self, job_id: str, wait: float = 0) -> dict:
        return self._req("GET", f"/api/v1/jobs/{job_id}", params={"wait": wait} if wait else None,
                         timeout=wait + 30).json()

    def wait(self, job_id: str, timeout: Optional[float] = None, poll: float = 30.0) -> dict:
        """Long-poll until the job ends (or ``timeout`` seconds pass); returns the job."""
        end = None if timeout is None else time.monotonic() + timeout
        while True:
            left = poll if end is None else max(0.0, min(poll, end - time.monotonic()))
            job = self.get(job_id, wait=left)
            if job["state"] in TERMINAL or (end is not None and time.monotonic() >= end):
                return job

    def jobs(self, state: Optional[str] = None, kind: Optional[str] = None) -> list[dict]:
        params = {k: v for k, v in (("state", state), ("kind", kind)) if v}
        return self._req("GET", "/api/v1/jobs", params=params).json()["jobs"]

    def cancel(self, job_id: str) -> dict:
        return self._req("DELETE", f"/api/v1/jobs/{job_id}").json()

    def result(self, job_id: str) -> dict:
        return self._req("GET", f"/api/v1/jobs/{job_id}/result").json()

    def series(self, job_id: str, name: str, **params) -> dict:
        return self._req("GET", f"/api/v1/jobs/{job_id}/series/{name}", params=params).json()

    def download(self, job_id: str, path: str | Path, format: str = "json", series: Optional[str] = None) -> Path:
        params = {"format": format}
        if series:
            params["series"] = series
        r = self._req("GET", f"/api/v1/jobs/{job_id}/download", params=params)
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(r.content)
        return p

    def arrays(self, job_id: str, names: Optional[list[str]] = None) -> dict:
        """The result's arrays as numpy arrays (``{name: ndarray}``), fetched as npz: binary,
        about a tenth of the JSON download and no parsing. ``names``: only these arrays."""
        import io

        import numpy as np
        params = {"format": "npz"}
        if names:
            params["series"] = ",".join(names)
        r = self._req("GET", f"/api/v1/jobs/{job_id}/download", params=params)
        with np.load(io.BytesIO(r.content), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}

    # ---------------------------------------------------------- measurements
    def upload(self, path: str | Path, *, kind: str = "measurement", **fields) -> dict:
        p = Path(path)
        data = {"kind": kind, **{k: str(v) for k, v in fields.items() if v is not None}}
        with p.open("rb") as fh:
            return self._req("POST", "/api/v1/measurements", files={"file": (p.name, fh)}, data=data).json()

    def measurements(self) -> list[dict]:
        return self._req("GET", "/api/v1/measurements").json()["measurements"]
