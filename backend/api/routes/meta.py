"""Health, presets, the scenario schema, and the verification table."""
from __future__ import annotations

import asyncio
import hashlib
import json
from typing import Optional
from datetime import timedelta

from fastapi import APIRouter, Depends, HTTPException, Path, Query, Request, Response

import solvers
from solvers.config import Scenario, scenario_schema

from ...jobs.models import User, utcnow
from ...jobs.store import QueueFull, Store, as_dt
from ..deps import current_user, get_store
from ..openapi import AUTH, NOT_FOUND, apply_list_limits, err
from ..schemas import Health, MetricInfo, PresetInfo, ValidationOut, ValidationRequest, ValidationRow, clean

router = APIRouter(prefix="/api/v1", tags=["meta"])


@router.get("/health", response_model=Health)
async def health(request: Request, store: Store = Depends(get_store)) -> Health:
    """Liveness and readiness: database, engine, workers. Answers on the event loop (the
    database counts in a thread), so it stays fast while other requests are heavy."""
    st = request.app.state
    detail, ok = "", True
    try:
        queued, running = await asyncio.to_thread(lambda: (store.count(["queued"]), store.count(["running"])))
    except Exception as exc:  # any database failure is the health answer's subject, not an error of it
        queued = running = 0
        ok, detail = False, f"database: {type(exc).__name__}: {exc}"
    eng = st.engine
    workers = eng.n_workers() if eng is not None and eng.ready.is_set() else 0
    if eng is None or not eng.ready.is_set():
        ok, detail = False, detail or "engine: not started"
    elif eng.error:
        ok, detail = False, detail or f"engine: {eng.error}"
    elif workers == 0:
        ok, detail = False, detail or "engine: no worker connected; jobs wait in the queue"
    role = eng.role if eng is not None and eng.ready.is_set() else "standby"
    if ok and role == "standby":
        detail = f"standby: the engine of {eng.lease_holder or 'another API process'} runs the jobs of this database"
    return Health(status="ok" if ok else "degraded", version=solvers.__version__,
                  engine="embedded" if st.settings.embedded else st.settings.dask_scheduler_address,
                  workers=workers, queued=queued, running=running,
                  keys_required=st.settings.keys_required, detail=detail, engine_role=role)


def _presets_module():
    import solvers.presets as p
    return p


@router.get("/presets", response_model=list[PresetInfo])
def presets() -> list[PresetInfo]:
    p = _presets_module()
    return [PresetInfo(**{k: d.get(k, "") for k in ("name", "title", "description", "analysis")})
            for d in p.list_presets()]


@router.get("/presets/{name}", response_model=Scenario, responses={**NOT_FOUND})
def preset(name: str = Path(..., min_length=1, max_length=200, description="Preset name [-]")) -> Scenario:
    try:
        return _presets_module().get_preset(name)
    except KeyError as exc:
        raise HTTPException(404, f"preset: {exc.args[0] if exc.args else name}") from None


@router.get("/metrics", response_model=list[MetricInfo], responses={**NOT_FOUND})
def metric_names(kind: Optional[str] = Query(None, max_length=50, description="Analysis kind; default: every kind [-]"),
                 preset: Optional[str] = Query(None, max_length=200, description="A preset: its analysis, with its sensor names filled in [-]")
                 ) -> list[MetricInfo]:
    """Every metric name an analysis produces, with its unit and meaning (the names
    ``--fail-if`` gates and ``JobOut.metrics`` use). Placeholders in braces stand for names
    the scenario gives (``{sensor}``: a sensor's name)."""
    from solvers import metrics as M
    scenario = None
    if preset is not None:
        try:
            scenario = _presets_module().get_preset(preset)
        except KeyError as exc:
            raise HTTPException(404, f"preset: {exc.args[0] if exc.args else preset}") from None
        if kind is not None and kind != scenario.analysis.kind:
            raise HTTPException(422, f"kind: {kind!r} is not the analysis of preset {preset!r} ({scenario.analysis.kind})")
        kind = scenario.analysis.kind
    if kind is not None and kind not in M.CATALOGUE:
        raise HTTPException(404, f"kind: {kind!r} is not an analysis kind; kinds: {', '.join(M.kinds())}")
    return [MetricInfo(kind=k, **r) for k in ([kind] if kind else M.kinds()) for r in M.describe(k, scenario)]


@router.get("/schema")
def schema(request: Request) -> dict:
    """The scenario JSON Schema (drives the browser forms), with this server's list limits
    as ``maxItems``."""
    sch = scenario_schema()
    defs = dict(sch.get("$defs", {}))
    defs["Scenario"] = sch
    apply_list_limits(defs, request.app.state.settings.limits())
    return sch


def _selection(cases: list[str]) -> tuple[list[str], str, str]:
    ids = sorted({c.strip() for c in cases if c.strip()})
    unknown = []
    if ids:  # the registry imports every solver (seconds); only a selection needs it here
        from solvers.validation import all_cases
        known = all_cases()
        unknown = [i for i in ids if i not in known]
    if unknown:
        raise HTTPException(404, f"cases: unknown verification case(s) {', '.join(unknown)[:2000]}; known: {', '.join(sorted(known))}")
    sel = json.dumps({"cases": ids})
    return ids, sel, hashlib.sha256(sel.encode()).hexdigest()


def _table(store: Store, settings, key: str, refresh: bool = False) -> Optional[ValidationOut]:
    done = store.latest("validation", ["succeeded"], scenario_hash=key)
    fresh = done is not None and done.finished_at is not None and \
        utcnow() - done.finished_at < timedelta(seconds=settings.validation_ttl)
    if done is not None and fresh and not refresh:
        rows = json.loads((settings.data_dir / done.result_dir / "validation.json").read_text())
        return ValidationOut(state="succeeded", job_id=done.id, computed_at=as_dt(done.finished_at),
                             rows=[ValidationRow(**clean(r)) for r in rows])
    pending = store.latest("validation", ["queued", "running"], scenario_hash=key)
    if pending is not None:
        return ValidationOut(state=pending.state, job_id=pending.id, computed_at=None, rows=[])
    if done is not None and not refresh:  # computed, but older than the TTL: still shown
        rows = json.loads((settings.data_dir / done.result_dir / "validation.json").read_text())
        return ValidationOut(state="succeeded", job_id=done.id, computed_at=as_dt(done.finished_at),
                             rows=[ValidationRow(**clean(r)) for r in rows], stale=True)
    return None


@router.get("/validation", response_model=ValidationOut, responses={**AUTH, **NOT_FOUND})
def validation(request: Request,
               cases: Optional[str] = Query(None, max_length=4000, description="Comma-separated case ids; default: every case"),
               user: User = Depends(current_user), store: Store = Depends(get_store)) -> ValidationOut:
    """The verification table as last computed (or the state of the job computing it).
    Reading never starts work: ``POST /api/v1/validation`` computes it. 404 when it was never
    computed for this selection of cases."""
    settings = request.app.state.settings
    _, _, key = _selection(cases.split(",") if cases else [])
    out = _table(store, settings, key)
    if out is None:
        raise HTTPException(404, "validation: not computed yet for this selection; POST /api/v1/validation "
                                 "to compute it")
    return out


@router.post("/validation", response_model=ValidationOut, status_code=202,
             responses={200: {"model": ValidationOut, "description": "a fresh table (or its job) exists already"},
                        **AUTH, **NOT_FOUND, 429: err("queue full; retry after Retry-After seconds")})
def compute_validation(request: Request, response: Response, body: Optional[ValidationRequest] = None,
                       user: User = Depends(current_user), store: Store = Depends(get_store)) -> ValidationOut:
    """Compute the verification table (a ``validation`` job on the workers; it can take
    minutes), or return the fresh one (200) or the job already computing it (200). The job
    counts against the queue limits like any other."""
    body = body or ValidationRequest()
    settings = request.app.state.settings
    _, sel, key = _selection(body.cases)
    out = _table(store, settings, key, refresh=body.refresh)
    if out is not None and not (out.state == "succeeded" and body.refresh):
        response.status_code = 200
        return out
    try:
        job = store.admit(user.id, "validation", sel, key, "verification table",
                          queue_limit=settings.queue_limit, user_limit=settings.user_queue_limit)
    except QueueFull as exc:
        raise HTTPException(429, f"queue: {exc.limit} jobs are waiting already; retry later",
                            headers={"Retry-After": "5"}) from None
    request.app.state.engine.wake()
    return ValidationOut(state=job.state, job_id=job.id, computed_at=None, rows=[])
