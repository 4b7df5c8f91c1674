"""Measurement uploads: accelerograms and rail profiles, read by :mod:`backend.io`.

The upload streams to ``<data dir>/measurements/<user id>/<measurement id>/original`` (the
API never holds it in memory) and is parsed in a request process (:mod:`backend.core.offload`)
by the readers, which execute nothing (no pickle, no eval) and charge every array against
``TRACKVIB_UPLOAD_MAX_SAMPLES`` before reading it; the parsed SI series go to
``series.json`` beside it. The uploaded file name is kept only as metadata and never used to
build a path. The preview is read the same way, from a temporary file.
"""
from __future__ import annotations

import asyncio
import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path as FsPath
from typing import Literal, Optional

from fastapi import APIRouter, Depends, File, Form, HTTPException, Path, Request, Response, UploadFile
from fastapi.responses import StreamingResponse

from ...jobs.models import Measurement, User
from ...jobs.store import Store, new_id
from ..deps import current_user, get_store
from ..errors import RequestError
from ..openapi import AUTH, NOT_FOUND, err
from ..prepare import preview_upload, read_upload, upgrade_stored_profile
from ..schemas import MeasurementData, MeasurementList, MeasurementOut, MeasurementPreview

router = APIRouter(prefix="/api/v1/measurements", tags=["measurements"], responses={**AUTH})

MeasurementId = Path(..., min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$", description="Measurement id [-]")
#: Longest JSON text of a mapping form field (columns, units, sign) [characters].
MAX_OPTION = 100_000

_MAP_DOC = {
    "columns": "JSON object column → channel name, e.g. {\"sleeper_accel_m_s2\": \"sleeper\"}; null drops a column",
    "units": "JSON object column → unit, e.g. {\"acc\": \"g\"}, for columns whose unit the file does not state or whose suffix was misread",
    "sign": "JSON object channel (or column) → +1 or -1, e.g. {\"rail\": -1}",
}


def _json_option(name: str, text: Optional[str]):
    """A JSON-object form field, or a 422 naming the field."""
    if text is None or not text.strip():
        return None
    try:
        v = json.loads(text)
    except json.JSONDecodeError as exc:
        raise HTTPException(422, f"{name}: not valid JSON ({exc.msg} at column {exc.colno}); expected a "
                                 f"{_MAP_DOC[name]}") from None
    if not isinstance(v, dict):
        raise HTTPException(422, f"{name}: expected a {_MAP_DOC[name]}; got a JSON {type(v).__name__}")
    return v


def _mapping(columns, units, sign, time_column, position_column, elevation_column) -> dict:
    return {"columns": _json_option("columns", columns), "units": _json_option("units", units),
            "sign": _json_option("sign", sign), "time_column": time_column or None,
            "position_column": position_column or None, "elevation_column": elevation_column or None}


def _store_file(src, dest_dir: FsPath, limit: int) -> tuple[int, str]:
    """Copy the spooled upload to ``dest_dir/original``; (size, sha256)."""
    dest_dir.mkdir(parents=True, exist_ok=True)
    h, n = hashlib.sha256(), 0
    src.seek(0)
    with open(dest_dir / "original", "wb") as out:
        while True:
            chunk = src.read(1 << 20)
            if not chunk:
                break
            n += len(chunk)
            if n > limit:
                raise RequestError(413, f"file: the upload (at least {n} bytes) exceeds the size limit of {limit} bytes (TRACKVIB_UPLOAD_LIMIT)")
            h.update(chunk)
            out.write(chunk)
    if n == 0:
        raise RequestError(422, "file: the file is empty (0 bytes)")
    return n, h.hexdigest()


def _named(exc: RequestError, filename: str) -> RequestError:
    d = exc.detail
    return RequestError(exc.status, f"{filename}: {d.removeprefix('file: ')}" if isinstance(d, str) else d)


Unit = Form(None, max_length=50, description="Unit when the file does not state it, e.g. 'g' or 'um'")
Quantity = Form("acceleration", description="Expected quantity; 'any' takes each channel's from its unit")
Fs = Form(None, ge=1e-3, le=1e8, allow_inf_nan=False, description="Sample rate when the file has none [Hz], 1e-3 … 1e8")
Channel = Form(None, max_length=300, description="Keep only this channel")
Calibration = Form(None, allow_inf_nan=False, description="WAV: value of a full-scale sample in `unit`")
UPLOAD_ERRORS = {422: err("unreadable file, wrong or missing unit, NaNs, more numbers than TRACKVIB_UPLOAD_MAX_SAMPLES, "
                          "a malformed option; the detail names the problem"),
                 503: err("the request process ended abnormally; retry")}


@router.post("", status_code=201, response_model=MeasurementOut, responses=UPLOAD_ERRORS)
async def upload(request: Request,
                 file: UploadFile = File(..., description="CSV, MAT, UFF58, TDMS, WAV or HDF5 file"),
                 kind: Literal["measurement", "profile"] = Form("measurement", description="Time series or rail profile"),
                 unit: Optional[str] = Unit,
                 quantity: Optional[Literal["acceleration", "velocity", "displacement", "force", "any"]] = Quantity,
                 fs: Optional[float] = Fs,
                 channel: Optional[str] = Channel,
                 calibration: Optional[float] = Calibration,
                 columns: Optional[str] = Form(None, max_length=MAX_OPTION, description=_MAP_DOC["columns"]),
                 units: Optional[str] = Form(None, max_length=MAX_OPTION, description=_MAP_DOC["units"]),
                 sign: Optional[str] = Form(None, max_length=MAX_OPTION, description=_MAP_DOC["sign"]),
                 time_column: Optional[str] = Form(None, max_length=300, description="Text files: the time column when its name does not say"),
                 position_column: Optional[str] = Form(None, max_length=300, description="Profiles: the position column when its name does not say"),
                 elevation_column: Optional[str] = Form(None, max_length=300, description="Profiles: the elevation column when there are several"),
                 user: User = Depends(current_user), store: Store = Depends(get_store)) -> MeasurementOut:
    settings = request.app.state.settings
    filename = os.path.basename(file.filename or "upload")[:300] or "upload"
    mapping = _mapping(columns, units, sign, time_column, position_column, elevation_column)
    mid = new_id()
    rel = f"measurements/{user.id}/{mid}"
    d = settings.data_dir / rel
    try:
        try:
            size, sha = await asyncio.to_thread(_store_file, file.file, d, settings.upload_limit)
        except RequestError as exc:
            raise _named(exc, filename) from None
        info = await request.app.state.offload.run(
            "file", read_upload, str((d / "original").resolve()), filename, kind, unit or None, quantity, fs,
            channel or None, calibration, settings.upload_max_samples, mapping)
    except BaseException:
        shutil.rmtree(d, ignore_errors=True)
        raise
    m = Measurement(id=mid, user_id=user.id, kind=kind, filename=filename, format=info["format"], size=size,
                    sha256=sha, channels=info["channels"], path=rel)
    await asyncio.to_thread(store.add_measurement, m)
    return MeasurementOut.of(await asyncio.to_thread(store.measurement, mid, user.id))


@router.post("/preview", response_model=MeasurementPreview, responses=UPLOAD_ERRORS)
async def preview(request: Request,
                  file: UploadFile = File(..., description="The file to look at (nothing is stored)"),
                  kind: Literal["measurement", "profile"] = Form("measurement", description="Time series or rail profile"),
                  rows: int = Form(10, ge=0, le=200, description="First rows to return [-]"),
                  unit: Optional[str] = Unit,
                  quantity: Optional[Literal["acceleration", "velocity", "displacement", "force", "any"]] = Quantity,
                  fs: Optional[float] = Fs,
                  channel: Optional[str] = Channel,
                  calibration: Optional[float] = Calibration,
                  columns: Optional[str] = Form(None, max_length=MAX_OPTION, description=_MAP_DOC["columns"]),
                  units: Optional[str] = Form(None, max_length=MAX_OPTION, description=_MAP_DOC["units"]),
                  sign: Optional[str] = Form(None, max_length=MAX_OPTION, description=_MAP_DOC["sign"]),
                  time_column: Optional[str] = Form(None, max_length=300, description="Text files: the time column"),
                  position_column: Optional[str] = Form(None, max_length=300, description="Profiles: the position column"),
                  elevation_column: Optional[str] = Form(None, max_length=300, description="Profiles: the elevation column"),
                  user: User = Depends(current_user)) -> MeasurementPreview:
    """What the readers would make of a file, column by column, before it is uploaded.

    The first rows as written, every column's guessed role (time, channel, position,
    elevation, ignored), unit and where the unit came from, the channel name, and the problem
    that stops a column being read; ``ok`` says whether ``POST /measurements`` with the same
    fields would accept the file. Nothing is stored (the file is read from a temporary copy,
    in a request process).
    """
    settings = request.app.state.settings
    filename = os.path.basename(file.filename or "upload")[:300] or "upload"
    mapping = _mapping(columns, units, sign, time_column, position_column, elevation_column)
    tmp = FsPath(tempfile.mkdtemp(prefix="preview-", dir=settings.data_dir))
    try:
        try:
            await asyncio.to_thread(_store_file, file.file, tmp, settings.upload_limit)
        except RequestError as exc:
            raise _named(exc, filename) from None
        out = await request.app.state.offload.run(
            "file", preview_upload, str((tmp / "original").resolve()), filename,
            dict(kind=kind, rows=rows, unit=unit or None, quantity=None if quantity == "any" else quantity, fs=fs,
                 channel=channel or None, calibration=calibration, **mapping))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return MeasurementPreview(**out)


@router.get("", response_model=MeasurementList)
def list_measurements(user: User = Depends(current_user), store: Store = Depends(get_store)) -> MeasurementList:
    return MeasurementList(measurements=[MeasurementOut.of(m) for m in store.measurements(user.id)])


def _own(store: Store, mid: str, user: User) -> Measurement:
    m = store.measurement(mid, user.id)
    if m is None:
        raise HTTPException(404, f"measurement {mid!r}: not found")
    return m


@router.get("/{mid}", response_model=MeasurementOut, responses={**NOT_FOUND})
def get_measurement(mid: str = MeasurementId, user: User = Depends(current_user), store: Store = Depends(get_store)) -> MeasurementOut:
    return MeasurementOut.of(_own(store, mid, user))


def _old_profile_spelling(path) -> bool:
    """Whether a profile's series.json names its arrays x/z (written before the one profile
    model): its head, before the first array, is small, so the first 64 KiB tell."""
    with open(path, "rb") as fh:
        head = fh.read(1 << 16)
    return b'"x": [' in head and b'"position": [' not in head


def _stream_file(head: bytes, path, tail: bytes):
    yield head
    with open(path, "rb") as fh:
        while True:
            chunk = fh.read(1 << 20)
            if not chunk:
                break
            yield chunk
    yield tail


@router.get("/{mid}/data", response_model=MeasurementData,
            responses={**NOT_FOUND, 410: err("the parsed series file is missing")})
async def measurement_data(request: Request, mid: str = MeasurementId, user: User = Depends(current_user),
                           store: Store = Depends(get_store)):
    """The parsed series in SI units (TimeSeries or RailProfile dicts), streamed from the
    stored file (never parsed again in the API). A rail profile stored before the one
    profile model (keys ``x``/``z``) is rewritten once as ``position``/``elevation`` first,
    in a request process (:func:`backend.api.prepare.upgrade_stored_profile`)."""
    m = await asyncio.to_thread(_own, store, mid, user)
    p = request.app.state.settings.data_dir / m.path / "series.json"
    if not p.is_file():
        raise HTTPException(410, f"measurement {mid!r}: the parsed series file is missing")
    if m.kind == "profile" and await asyncio.to_thread(_old_profile_spelling, p):
        await request.app.state.offload.run("measurement", upgrade_stored_profile, str(p))
    head = (json.dumps({"id": m.id, "kind": m.kind})[:-1] + ', "series": ').encode()
    return StreamingResponse(_stream_file(head, p, b"}"), media_type="application/json")


@router.delete("/{mid}", status_code=204, responses={**NOT_FOUND})
def delete_measurement(request: Request, mid: str = MeasurementId, user: User = Depends(current_user),
                       store: Store = Depends(get_store)) -> Response:
    m = _own(store, mid, user)
    root = (request.app.state.settings.data_dir / "measurements").resolve()
    d = (request.app.state.settings.data_dir / m.path).resolve()
    store.delete_measurement(mid)
    if d.is_relative_to(root) and d != root:
        shutil.rmtree(d, ignore_errors=True)
    return Response(status_code=204)
