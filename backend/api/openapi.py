"""The OpenAPI document states the service's limits and every response code a route gives.

* the request body of ``POST /api/v1/jobs`` (read by the route itself, so it can be parsed
  off the event loop) is the ``JobCreate`` schema;
* list limits of the settings appear as ``maxItems`` on the scenario's lists (also in
  ``/api/v1/schema``, so the browser's forms know them);
* every operation lists 413 (its body limit), 400 (host not allowed) and, for state-changing
  ones, 403 (cross-site request refused); the routes declare their own 401/404/409/...;
* ``info.description`` ends with a table of all limits and the settings that raise them.
"""
from __future__ import annotations

import json
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from ..core.settings import Settings

#: component schema -> {property: limit key of Settings.limits()}
LIST_LIMITS = {
    "Scenario": {"sensors": "max_sensors"},
    "Train": {"cars": "max_cars"},
    "Track": {"layers": "max_layers"},
    "RailProfile": {"position": "max_profile_points", "elevation": "max_profile_points"},
}

ERROR = {"description": "", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorOut"}}}}
ERROR_SCHEMA = {
    "title": "ErrorOut", "type": "object", "required": ["detail"],
    "properties": {"detail": {"title": "Detail", "description": "What is wrong: a sentence naming the field, or a "
                              "list of {loc, msg, type} (422) [-]",
                              "anyOf": [{"type": "string"}, {"type": "array", "items": {"type": "object"}}]}},
}


def err(description: str) -> dict:
    return {**ERROR, "description": description}


#: Responses shared by the routes (merged into their ``responses=``).
AUTH = {401: err("missing or unknown API key (header X-API-Key or Authorization: Bearer)")}
NOT_FOUND = {404: err("no such object of this user (someone else's id is 'not found' too)")}


def _fmt(n: float) -> str:
    for unit, k in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= k and n % k == 0:
            return f"{int(n // k)} {unit}"
    return f"{n:g}"


def limits_table(s: Settings) -> str:
    rows = [
        ("request body (every route but the upload)", f"{_fmt(s.body_limit)} bytes", "TRACKVIB_BODY_LIMIT"),
        ("upload file", f"{_fmt(s.upload_limit)} bytes", "TRACKVIB_UPLOAD_LIMIT"),
        ("numbers read from one upload", f"{s.upload_max_samples}", "TRACKVIB_UPLOAD_MAX_SAMPLES"),
        ("sensors per scenario", f"{s.max_sensors}", "TRACKVIB_MAX_SENSORS"),
        ("cars per train", f"{s.max_cars}", "TRACKVIB_MAX_CARS"),
        ("continuum layers", f"{s.max_layers}", "TRACKVIB_MAX_LAYERS"),
        ("rail profile points", f"{s.max_profile_points}", "TRACKVIB_MAX_PROFILE_POINTS"),
        ("items of any other list", f"{s.max_list_items}", "TRACKVIB_MAX_LIST_ITEMS"),
        ("estimated job memory", f"{_fmt(s.max_job_memory)} bytes", "TRACKVIB_MAX_JOB_MEMORY"),
        ("estimated job CPU time", f"{s.max_job_seconds:g} s", "TRACKVIB_MAX_JOB_SECONDS"),
        ("queued jobs, all users", f"{s.queue_limit}", "TRACKVIB_QUEUE_LIMIT"),
        ("queued jobs, one user", f"{s.user_queue_limit}", "TRACKVIB_USER_QUEUE_LIMIT"),
        ("parse/validation of one request", f"{s.request_timeout:g} s", "TRACKVIB_REQUEST_TIMEOUT"),
    ]
    return ("\n\n## Limits\n\nRefused with 413 (sizes in bytes) or 422 naming the field (lengths, cost "
            "estimate) or 429 (queue). An administrator raises them with the settings.\n\n"
            "| limit | value | setting |\n|---|---|---|\n" + "\n".join(f"| {a} | {b} | `{c}` |" for a, b, c in rows))


def apply_list_limits(schemas: dict, limits: dict) -> None:
    """Set ``maxItems`` of the limited lists in a dict of component schemas (in place)."""
    for name, props in LIST_LIMITS.items():
        for cand in (name, f"{name}-Input", f"{name}-Output"):
            sch = schemas.get(cand)
            if not sch:
                continue
            for prop, key in props.items():
                p = sch.get("properties", {}).get(prop)
                if p is not None:
                    _set_max(p, limits[key])


def _set_max(p: dict, n: int) -> None:
    if p.get("type") == "array":
        p["maxItems"] = min(n, p.get("maxItems", n))
    for alt in p.get("anyOf", []):
        _set_max(alt, n)


def plain_names(doc: dict) -> dict:
    """Component names without pydantic's module prefix, and each such schema's title made unique.

    Two models of one class name (``IrregularitySpectrum`` of the rig and of the vehicle
    dynamics) become ``solvers__rig__config__IrregularitySpectrum`` and the like, with the same
    ``title``; client generators name classes by title, so they dropped both and every model
    that refers to them (Scenario among them). They become ``RigIrregularitySpectrum`` and
    ``VehicleDynamicsIrregularitySpectrum``, names and titles."""
    comps = doc.get("components", {}).get("schemas", {})
    ren = {}
    for k in comps:
        if "__" in k:
            parts = k.split("__")
            mods = [p for p in parts[:-1] if p not in ("solvers", "backend", "config", "api")]
            new = "".join(w.capitalize() for m in mods for w in m.split("_")) + parts[-1]
            if new not in comps and new not in ren.values():
                ren[k] = new
    if not ren:
        return doc
    text = json.dumps(doc)
    for old, new in ren.items():
        text = text.replace(f'"#/components/schemas/{old}"', f'"#/components/schemas/{new}"')
    doc = json.loads(text)
    comps = doc["components"]["schemas"]
    for old, new in ren.items():
        comps[new] = comps.pop(old)
        comps[new]["title"] = new
    return doc


def install(app: FastAPI, settings: Settings) -> None:
    from solvers.config import Scenario  # noqa: F401  (JobCreate refers to it)

    from .schemas import JobCreate

    def openapi() -> dict[str, Any]:
        if app.openapi_schema:
            return app.openapi_schema
        doc = get_openapi(title=app.title, version=app.version, description=(app.description or "") + limits_table(settings),
                          routes=app.routes)
        comps = doc.setdefault("components", {}).setdefault("schemas", {})
        body = JobCreate.model_json_schema(ref_template="#/components/schemas/{model}")
        defs = body.pop("$defs", {})
        for k, v in defs.items():
            comps.setdefault(k, v)
        # the analysis union as built now, plug-ins included (solvers.config registry): the
        # route models FastAPI made at import (GET /presets/{name}) hold the union of that time
        for name in ("Scenario", "Scenario-Input", "Scenario-Output"):
            if name in comps and "Scenario" in defs:
                comps[name]["properties"]["analysis"] = defs["Scenario"]["properties"]["analysis"]
        comps.setdefault("JobCreate", body)
        comps.setdefault("ErrorOut", ERROR_SCHEMA)
        apply_list_limits(comps, settings.limits())
        for path, ops in doc.get("paths", {}).items():
            for method, op in ops.items():
                r = op.setdefault("responses", {})
                upload = method == "post" and path.startswith("/api/v1/measurements")
                r.setdefault("413", err(f"request body over {_fmt(settings.upload_limit if upload else settings.body_limit)} "
                                        f"bytes ({'TRACKVIB_UPLOAD_LIMIT' if upload else 'TRACKVIB_BODY_LIMIT'})"))
                r.setdefault("400", err("Host header not among the names this server answers to (TRACKVIB_ALLOWED_HOSTS)"))
                if method in ("post", "put", "patch", "delete") and not settings.keys_required:
                    r.setdefault("403", err("cross-site request refused (Origin of another site)"))
                if "422" in r and "$ref" in str(r["422"].get("content", "")) and "HTTPValidationError" in str(r["422"]):
                    r["422"]["description"] = "invalid input; the detail names each field (loc) and the problem (msg)"
        doc = plain_names(doc)
        app.openapi_schema = doc
        return doc

    app.openapi = openapi
