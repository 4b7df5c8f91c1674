"""Jobs: submit, list, get (long-poll), cancel, result, series (decimated), download, SSE."""
from __future__ import annotations

import asyncio
import json
import time
from pathlib import Path as FsPath
from typing import Iterator, Literal, Optional

import numpy as np
from fastapi import APIRouter, Depends, HTTPException, Path, Query, Request, Response
from fastapi.responses import StreamingResponse

from solvers.results import Result

from ...jobs.models import TERMINAL, Job, User
from ...jobs.store import QueueFull, Store
from ..deps import current_user, get_store
from ..errors import RequestError
from ..openapi import AUTH, NOT_FOUND, err
from ..prepare import prepare_job
from ..schemas import JobList, JobOut, JobState, ResultOut, SeriesInfo, SeriesOut, SignalAnalysis, clean
from ..resultfiles import ResultFiles, decimate_minmax  # noqa: F401 (re-exported)
from ..signal import signal_analysis

router = APIRouter(prefix="/api/v1/jobs", tags=["jobs"], responses={**AUTH})

JobId = Path(..., min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$", description="Job id [-]")
#: Most names in ``download?series=`` (after removing repeats) [-].
MAX_DOWNLOAD_SERIES = 200


def _own(store: Store, job_id: str, user: User, light: bool = True) -> Job:
    j = store.get(job_id, user.id, light=light)
    if j is None:
        raise HTTPException(404, f"job {job_id!r}: not found")
    return j


def _uploads(store: Store, data_dir: FsPath, user_id: int, refs: list) -> dict:
    """Ownership of the uploads a scenario names (someone else's id is 'not found')."""
    out = {}
    for mid, field in refs:
        m = store.measurement(mid, user_id)
        if m is None:
            raise RequestError(404, f"{field}: measurement {mid!r} not found (upload it to /api/v1/measurements)")
        out[mid] = {"path": str((data_dir / m.path / "series.json").resolve()), "kind": m.kind,
                    "channels": [c["channel"] for c in m.channels]}
    return out


@router.post("", status_code=202, response_model=JobOut,
             openapi_extra={"requestBody": {"required": True, "content": {
                 "application/json": {"schema": {"$ref": "#/components/schemas/JobCreate"}}}}},
             responses={202: {"description": "accepted: state `queued`, its message says whether the engine has it already "
                                           "('dispatched to the engine') or it waits for a free worker", "headers": {"Warning": {
                            "description": "299 trackvib \"...\" for each deprecated spelling the scenario used that "
                                           "still loads (a rail profile's x/z: write position/elevation) [-]",
                            "schema": {"type": "string"}}}},
                        200: {"model": JobOut, "description": "use_cache: an earlier identical job"},
                        **NOT_FOUND,
                        422: err("invalid scenario (the detail names each field), a field a worker would refuse, "
                                 "or a cost estimate over TRACKVIB_MAX_JOB_MEMORY / TRACKVIB_MAX_JOB_SECONDS "
                                 "(type 'cost_limit', ctx gives the estimate)"),
                        429: err("queue full (all users, or this user's share); retry after Retry-After seconds"),
                        503: err("the request process ended abnormally; retry")})
async def submit(request: Request, response: Response,
                 user: User = Depends(current_user), store: Store = Depends(get_store)) -> JobOut:
    """Submit ``{"scenario": {...}}`` or ``{"preset": name}`` (body: JobCreate).

    The body is parsed, size-checked, validated and costed in a request process
    (:mod:`backend.api.prepare`), so a large or hostile body never stalls the service."""
    settings = request.app.state.settings
    offload = request.app.state.offload
    body = await request.body()
    limits = {**settings.limits(), "modules": list(settings.analysis_modules)}
    out = await offload.run("body", prepare_job, body, limits)
    if "refs" in out:
        uploads = await asyncio.to_thread(_uploads, store, settings.data_dir, user.id, out["refs"])
        out = await offload.run("body", prepare_job, body, limits, uploads)
    h = out["scenario_hash"]
    if out.get("deprecations"):  # RFC 7234 warn-code 299: the body used names that will be refused later
        response.headers["Warning"] = ", ".join(
            '299 trackvib "' + m.replace("\\", "\\\\").replace('"', '\\"') + '"' for m in out["deprecations"])
    if out["use_cache"]:
        old = await asyncio.to_thread(store.cached, user.id, h)
        if old is not None:
            response.status_code = 200
            return JobOut.of(old, cached=True)
    engine = request.app.state.engine

    def admit_and_dispatch() -> Job:
        # in this thread (the engine thread need not wake for it), the job inserted already
        # dispatched when it is the next to go and there is room (Engine.admit)
        j = engine.admit(lambda dispatch: store.admit(
            user.id, out["kind"], out["scenario_json"], h, out["name"], queue_limit=settings.queue_limit,
            user_limit=settings.user_queue_limit, dispatch=dispatch))
        return j
    try:
        job = await asyncio.to_thread(admit_and_dispatch)
    except QueueFull as exc:
        who = "jobs are waiting already" if exc.scope == "queue" else "of your jobs are waiting already"
        raise HTTPException(429, f"queue: {exc.limit} {who} "
                                 f"({'TRACKVIB_QUEUE_LIMIT' if exc.scope == 'queue' else 'TRACKVIB_USER_QUEUE_LIMIT'}); "
                                 "retry later", headers={"Retry-After": "5"}) from None
    response.headers["Location"] = f"/api/v1/jobs/{job.id}"
    return JobOut.of(job)


@router.get("", response_model=JobList)
def list_jobs(state: Optional[JobState] = None,
              kind: Optional[str] = Query(None, max_length=50, description="Analysis kind [-]"),
              limit: int = Query(100, ge=1, le=1000, description="Most jobs returned [-]"),
              offset: int = Query(0, ge=0, le=10**9, description="Jobs skipped, newest first [-]"),
              user: User = Depends(current_user), store: Store = Depends(get_store)) -> JobList:
    return JobList(jobs=[JobOut.of(j) for j in store.list(user.id, state, kind, limit, offset)])


@router.get("/{job_id}", response_model=JobOut, responses={**NOT_FOUND})
async def get_job(request: Request, job_id: str = JobId,
                  wait: float = Query(0, ge=0, le=300, description="Long-poll: wait up to this long for the job to end [s]"),
                  user: User = Depends(current_user), store: Store = Depends(get_store)) -> JobOut:
    """The job. With ``wait``, the answer comes when the job ends or after ``wait`` seconds:
    the engine wakes waiting requests when it sees a job end (the row is re-read at least
    once a second as well)."""
    end = time.monotonic() + wait
    notifier = request.app.state.engine.notifier
    while True:
        f = notifier.register(job_id)  # before the read: an end notified meanwhile is not missed
        try:
            j = await asyncio.to_thread(_own, store, job_id, user)
            left = end - time.monotonic()
            if j.state in TERMINAL or left <= 0:
                return JobOut.of(j)
            await notifier.wait(job_id, min(1.0, left), f)
        finally:
            notifier.discard(job_id, f)


@router.get("/{job_id}/scenario", responses={**NOT_FOUND, 200: {"content": {"application/json": {}},
            "description": "The scenario as submitted (JSON object)"}})
def job_scenario(job_id: str = JobId, user: User = Depends(current_user), store: Store = Depends(get_store)) -> Response:
    """The scenario a job was submitted with, whatever its state (a failed or cancelled job
    included): what "clone and edit" loads into the form."""
    j = _own(store, job_id, user, light=False)
    if j.kind == "validation":
        raise HTTPException(409, f"job {job_id}: a validation job has no scenario")
    return Response(j.scenario_json or "{}", media_type="application/json")


@router.delete("/{job_id}", status_code=202, response_model=JobOut, responses={**NOT_FOUND})
def cancel(request: Request, job_id: str = JobId, user: User = Depends(current_user),
           store: Store = Depends(get_store)) -> JobOut:
    j = _own(store, job_id, user)
    if j.state in TERMINAL:
        return JobOut.of(j)
    j = store.request_cancel(job_id)
    request.app.state.engine.wake(cancel=True)
    return JobOut.of(j)


def _result_dir(store: Store, request: Request, job_id: str, user: User) -> FsPath:
    j = _own(store, job_id, user)
    if j.state != "succeeded" or not j.result_dir:
        raise HTTPException(409, f"job {job_id}: no result, the job is {j.state}")
    if j.kind == "validation":
        raise HTTPException(409, f"job {job_id}: a validation job; see /api/v1/validation")
    return request.app.state.settings.data_dir / j.result_dir


def _result(store: Store, request: Request, job_id: str, user: User) -> Result:
    d = _result_dir(store, request, job_id, user)
    try:
        return Result.load(d)
    except FileNotFoundError:
        raise HTTPException(410, f"job {job_id}: result files are missing") from None


RESULT_ERRORS = {**NOT_FOUND, 409: err("the job has no result (not succeeded, or a validation job)"),
                 410: err("the result files are missing")}


@router.get("/{job_id}/result", response_model=ResultOut, responses=RESULT_ERRORS)
async def result(request: Request, job_id: str = JobId, user: User = Depends(current_user),
                 store: Store = Depends(get_store)) -> ResultOut:
    # ``async`` with the database and file work in one thread: as a plain ``def`` route FastAPI
    # ran the route in its thread pool and then, in a second round trip, the response model's
    # validation too (two hand-overs each way on every job's path instead of one)
    return await asyncio.to_thread(_result_out, store, request, job_id, user)


def _result_out(store: Store, request: Request, job_id: str, user: User) -> ResultOut:
    f = ResultFiles(_result_dir(store, request, job_id, user))
    try:
        r = f.result
        series = [SeriesInfo(**s.model_dump(), length=int(np.prod(f.shape(s.name))) if s.name in f.names else 0)
                  for s in r.series]
    finally:
        f.close()
    return ResultOut.of(job_id, r, series)


@router.get("/{job_id}/series/{name}", response_model=SeriesOut, responses=RESULT_ERRORS)
def series(request: Request, job_id: str = JobId,
           name: str = Path(..., min_length=1, max_length=300, description="Array name [-]"),
           max_points: int = Query(2000, ge=2, le=200000, description="Most points returned [-]"),
           t0: Optional[float] = Query(None, allow_inf_nan=False, description="Lowest abscissa kept [axis unit]"),
           t1: Optional[float] = Query(None, allow_inf_nan=False, description="Highest abscissa kept [axis unit]"),
           user: User = Depends(current_user), store: Store = Depends(get_store)) -> SeriesOut:
    f = ResultFiles(_result_dir(store, request, job_id, user))
    try:
        meta = f.meta
        if name not in meta or name not in f.names:
            raise HTTPException(404, f"series {name[:100]!r}: not in this result; available: {', '.join(sorted(meta))[:4000]}")
        s = meta[name]
        y = np.asarray(f.array(name), dtype=float)
        if y.ndim != 1:
            raise HTTPException(422, f"series {name!r}: has shape {y.shape}; only 1-D series are served here (download the JSON)")
        if s.axis and s.axis in f.names and int(np.prod(f.shape(s.axis))) == y.size:
            x = np.asarray(f.array(s.axis), dtype=float).ravel()
            axis_unit = meta[s.axis].unit if s.axis in meta else ""
        else:
            x, axis_unit = np.arange(y.size, dtype=float), ""
    finally:
        f.close()
    sel = np.ones(y.size, bool)
    if t0 is not None:
        sel &= x >= t0
    if t1 is not None:
        sel &= x <= t1
    x, y = x[sel], y[sel]
    n = y.size
    xd, yd = decimate_minmax(x, y, max_points)
    # the legend's max and RMS: of the whole range, not of the decimated points (min/max
    # decimation keeps the peak but not the RMS)
    fin = y[np.isfinite(y)]
    rms = float(np.sqrt(np.mean(fin * fin))) if fin.size else None
    peak = float(np.max(np.abs(fin))) if fin.size else None
    return SeriesOut(name=name, quantity=s.quantity, unit=s.unit, label=s.label, axis=s.axis, axis_unit=axis_unit,
                     x=clean(xd.tolist()), y=clean(yd.tolist()), n_total=n, decimated=yd.size < n, rms=rms, peak=peak)


@router.get("/{job_id}/signal/{name}", response_model=SignalAnalysis,
            responses={**RESULT_ERRORS, 422: err("not a time history; a channel of another quantity; no overlap")})
async def signal(request: Request, job_id: str = JobId,
                 name: str = Path(..., min_length=1, max_length=300, description="Predicted time history [-]"),
                 measurement: Optional[str] = Query(None, min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$",
                                                    description="Measurement id to compare with [-]"),
                 channel: Optional[str] = Query(None, max_length=300, description="Measured channel (default: the first) [-]"),
                 shift_s: Optional[float] = Query(None, ge=-1e6, le=1e6, allow_inf_nan=False,
                                                  description="Manual shift, measured time = predicted time + shift [s]; omitted: automatic"),
                 max_lag_s: Optional[float] = Query(None, gt=0, le=1e6, allow_inf_nan=False,
                                                    description="Largest automatic shift searched [s]; default the longer record"),
                 max_points: int = Query(4000, ge=2, le=200000, description="Most points per time trace [-]"),
                 weighting: Optional[Literal["Wk", "Wm", "KB"]] = Query(
                     None, description="Frequency weighting of both records: Wk (ISO 2631-1 annex A), Wm (ISO 2631-2), "
                                       "on acceleration; KB (DIN 4150-2), on velocity [-]"),
                 user: User = Depends(current_user), store: Store = Depends(get_store)) -> SignalAnalysis:
    """Spectrum and 1/3-octave band levels of a predicted time history; with ``measurement``,
    the measured channel against it: aligned on the first axle (RMS-envelope cross-correlation,
    or ``shift_s``), overlay, residual, RMSD, paper-000 criteria, spectra, coherence and band
    levels of both on the same axes (:mod:`solvers.signals.compare`)."""
    d = _result_dir(store, request, job_id, user)
    meas = None
    if measurement is not None:
        m = store.measurement(measurement, user.id)
        if m is None:
            raise HTTPException(404, f"measurement: {measurement!r} not found")
        if m.kind != "measurement":
            raise HTTPException(422, f"measurement: {m.filename} is a rail profile, not a time series")
        meas = {"id": m.id, "filename": m.filename,
                "path": str((request.app.state.settings.data_dir / m.path / "series.json").resolve())}
    out = await request.app.state.offload.run("signal analysis", signal_analysis, str(d), name, meas, channel,
                                              shift_s, max_lag_s, max_points, weighting)
    return SignalAnalysis(**clean(out))


#: Values formatted per chunk of a streamed download (bounded memory whatever the result size).
CHUNK = 20_000


def _json_numbers(a: np.ndarray) -> Iterator[str]:
    """A JSON array of ``a`` (NaN/inf as null), in chunks."""
    flat = np.asarray(a)
    if flat.dtype.kind == "c":
        yield json.dumps(clean(flat.tolist()))
        return
    if flat.ndim != 1:  # nested lists: small arrays only in practice; keep exact structure
        yield json.dumps(clean(flat.tolist()))
        return
    yield "["
    for i in range(0, flat.size, CHUNK):
        part = json.dumps(clean(flat[i:i + CHUNK].tolist()))[1:-1]
        yield ("," if i else "") + part
    yield "]"


def _stream_json(f: ResultFiles) -> Iterator[bytes]:
    try:
        head = clean(f.result.manifest())  # the typed form, also for a manifest older code wrote
        text = json.dumps(head)
        yield (text[:-1] + (', "arrays": {' if head else '"arrays": {')).encode()
        for k, name in enumerate(f.names):
            yield ((", " if k else "") + json.dumps(name) + ": ").encode()
            for part in _json_numbers(f.array(name)):
                yield part.encode()
        yield b"}}"
    finally:
        f.close()


def _stream_csv(f: ResultFiles, names: list[str], axis: Optional[str]) -> Iterator[bytes]:
    try:
        meta = f.meta
        cols = [np.asarray(f.array(n), dtype=float).ravel() for n in names]
        heads = [f"{n} [{meta[n].unit}]" if n in meta else n for n in names]
        if axis:
            cols.insert(0, np.asarray(f.array(axis), dtype=float).ravel())
            heads.insert(0, f"{axis} [{meta[axis].unit}]" if axis in meta else axis)
    finally:
        f.close()
    yield (",".join(_csv_field(h) for h in heads) + "\r\n").encode()
    n = cols[0].size
    for i in range(0, n, CHUNK):
        block = np.column_stack([c[i:i + CHUNK] for c in cols])
        yield "".join(",".join(map(repr, row)) + "\r\n" for row in block.tolist()).encode()


def _csv_field(s: str) -> str:
    return '"' + s.replace('"', '""') + '"' if any(c in s for c in ',"\r\n') else s


def build_download(result_dir: str, fmt: str, names: list, axis: Optional[str], out: str) -> str:
    """Write a download file (runs in a request process: formatting a million rows is
    seconds of GIL-holding work the API's event loop must not share). Temporary name, then
    rename: identical requests reuse the file."""
    import os
    f = ResultFiles(FsPath(result_dir))
    tmp = FsPath(out).with_name(f".{FsPath(out).name}.{os.getpid()}.tmp")
    tmp.parent.mkdir(parents=True, exist_ok=True)
    if fmt in ("npz", "hdf5"):
        try:
            _write_binary(f, fmt, names or f.names, tmp)
            os.replace(tmp, out)
        finally:
            f.close()
            tmp.unlink(missing_ok=True)
        return out
    parts = _stream_json(f) if fmt == "json" else _stream_csv(f, names, axis)
    try:
        with open(tmp, "wb") as fh:
            for chunk in parts:
                fh.write(chunk)
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


def _write_binary(f: ResultFiles, fmt: str, names: list, path: FsPath) -> None:
    """The named arrays as npz (numpy's own format, read with ``np.load(allow_pickle=False)``)
    or HDF5 (one dataset per array with ``unit``, ``quantity`` and ``axis`` attributes; the
    metrics, provenance and series descriptions as JSON attributes of the file)."""
    if fmt == "npz":
        with open(path, "wb") as fh:
            np.savez_compressed(fh, **{n: f.array(n) for n in names})
        return
    import h5py
    with h5py.File(path, "w") as h5:
        for n in names:
            ds = h5.create_dataset(n.replace("/", "%2F"), data=f.array(n), compression="gzip")
            m = f.meta.get(n)
            if m is not None:
                ds.attrs.update({"unit": m.unit, "quantity": m.quantity, "axis": m.axis or "", "label": m.label})
        man = f.result.manifest()  # the typed form, also for a manifest older code wrote
        for k in ("kind", "metrics", "provenance", "series", "warnings"):
            h5.attrs[k] = json.dumps(man.get(k), allow_nan=True)


def _check_names(d: FsPath, series: Optional[str]) -> list[str]:
    """The array names of an npz/HDF5 download (all when ``series`` is empty); 404 for unknown."""
    f = ResultFiles(d)
    try:
        if not series:
            return []
        names = list(dict.fromkeys(s.strip() for s in series.split(",") if s.strip()))
        if len(names) > MAX_DOWNLOAD_SERIES:
            raise HTTPException(422, f"series: {len(names)} names; at most {MAX_DOWNLOAD_SERIES} per download")
        missing = [n for n in names if n not in f.names]
        if missing:
            raise HTTPException(404, f"series: {', '.join(missing[:20])[:2000]} not in this result; "
                                     f"available: {', '.join(sorted(f.names))[:4000]}")
        return names
    finally:
        f.close()


def _check_download(d: FsPath, series: Optional[str]) -> tuple[list[str], Optional[str], Optional[dict]]:
    """(names, axis, metrics) of a download request; the checks need only the file headers."""
    f = ResultFiles(d)
    try:
        if not series:
            return [], None, f.result.metrics
        names = list(dict.fromkeys(s.strip() for s in series.split(",") if s.strip()))  # repeats once
        if len(names) > MAX_DOWNLOAD_SERIES:
            raise HTTPException(422, f"series: {len(names)} names; at most {MAX_DOWNLOAD_SERIES} per download")
        missing = [n for n in names if n not in f.names]
        if missing:
            raise HTTPException(404, f"series: {', '.join(missing[:20])[:2000]} not in this result; "
                                     f"available: {', '.join(sorted(f.meta))[:4000]}")
        sizes = {n: int(np.prod(f.shape(n))) for n in names}
        if len(set(sizes.values())) != 1:
            raise HTTPException(422, "series: the named series differ in length; download them separately")
        axis = f.meta[names[0]].axis if names[0] in f.meta else None
        if not (axis and axis in f.names and axis not in names and int(np.prod(f.shape(axis))) == sizes[names[0]]):
            axis = None
        return names, axis, None
    finally:
        f.close()


MEDIA = {"json": "application/json", "csv": "text/csv", "npz": "application/octet-stream", "hdf5": "application/x-hdf5"}


@router.get("/{job_id}/download", responses={200: {"content": {"text/csv": {}, "application/json": {},
                                                                "application/octet-stream": {}, "application/x-hdf5": {}},
                                                     "description": "the result, streamed from a file"},
                                                **RESULT_ERRORS,
                                                422: err("series of different lengths, or too many names")})
async def download(request: Request, job_id: str = JobId,
                   format: Literal["json", "csv", "npz", "hdf5"] = Query("json", description="json: manifest and arrays as text; csv: metrics or series columns; npz: the arrays in numpy's format (np.load); hdf5: the arrays as datasets with unit attributes, the manifest as file attributes [-]"),
                   series: Optional[str] = Query(None, max_length=20_000,
                                                 description=f"CSV: comma-separated series names (same length; repeats ignored; at most {MAX_DOWNLOAD_SERIES}); default: the metrics. npz/hdf5: the arrays to include; default: all"),
                   user: User = Depends(current_user), store: Store = Depends(get_store)) -> Response:
    """The whole result as JSON (manifest plus every array), or CSV: the metrics table, or
    the named series as columns (with their common axis first), or the arrays as npz or
    HDF5 (binary: a tenth of the JSON's size and no parsing; all of them, or ``series``). The file is written once by
    a request process under ``results/<job>/downloads/`` (repeated names count once, so
    ``a,a,a`` is ``a``) and streamed from disk; an identical request reuses it."""
    import hashlib

    from fastapi.responses import FileResponse
    d = await asyncio.to_thread(_result_dir, store, request, job_id, user)
    if format == "npz" and not series:  # the stored file itself: no copy, no work
        if not (d / "arrays.npz").is_file():
            raise HTTPException(410, f"job {job_id}: result files are missing")
        return FileResponse(d / "arrays.npz", media_type=MEDIA["npz"],
                            headers={"Content-Disposition": f'attachment; filename="{job_id}.npz"'})
    if format == "json":
        names, axis, metrics = [], None, None
        if not (d / "manifest.json").is_file():
            raise HTTPException(410, f"job {job_id}: result files are missing")
    elif format in ("npz", "hdf5"):
        names, axis, metrics = await asyncio.to_thread(_check_names, d, series), None, None
    else:
        names, axis, metrics = await asyncio.to_thread(_check_download, d, series)
    if metrics is not None:
        body = "metric,value\r\n" + "".join(f"{_csv_field(k)},{float(v)!r}\r\n" if v is not None else f"{_csv_field(k)},nan\r\n"
                                             for k, v in metrics.items())
        return Response(body, media_type="text/csv",
                        headers={"Content-Disposition": f'attachment; filename="{job_id}-metrics.csv"'})
    key = hashlib.sha256(json.dumps([format, names, axis]).encode()).hexdigest()[:20]
    out = d / "downloads" / f"{key}.{format}"
    if not out.is_file():
        await request.app.state.offload.run("download", build_download, str(d), format, names, axis, str(out))
    fname = {"json": f"{job_id}.json", "csv": f"{job_id}-series.csv", "npz": f"{job_id}.npz", "hdf5": f"{job_id}.h5"}[format]
    return FileResponse(out, media_type=MEDIA[format],
                        headers={"Content-Disposition": f'attachment; filename="{fname}"'})


@router.get("/{job_id}/events", response_class=StreamingResponse,
            responses={200: {"content": {"text/event-stream": {}},
                             "description": "SSE: `progress` events carrying JobOut JSON, then `end`"}, **NOT_FOUND})
async def events(request: Request, job_id: str = JobId, user: User = Depends(current_user),
                 store: Store = Depends(get_store)) -> StreamingResponse:
    """Server-sent events: one ``progress`` event (JobOut JSON) whenever state, progress or
    message change (polled from the database every 0.25 s; jobs write at most 1 Hz), and an
    ``end`` event when the job is over."""
    j = await asyncio.to_thread(_own, store, job_id, user)

    async def gen():
        last, idle = None, 0.0
        yield "retry: 2000\n\n"
        job = j
        while True:
            out = JobOut.of(job)
            sig = (out.state, out.progress, out.message)
            if sig != last:
                last, idle = sig, 0.0
                yield f"event: progress\ndata: {out.model_dump_json()}\n\n"
            if out.state in TERMINAL:
                yield f"event: end\ndata: {out.model_dump_json()}\n\n"
                return
            if await request.is_disconnected():
                return
            await asyncio.sleep(0.25)
            idle += 0.25
            if idle >= 15:
                idle = 0.0
                yield ": keep-alive\n\n"
            job = await asyncio.to_thread(store.get, job_id, user.id, True)
            if job is None:
                return

    return StreamingResponse(gen(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})
