"""What a request process does with a submission: parse, check limits, validate, cost.

Runs in the API's request processes (:mod:`backend.core.offload`), never on the event loop:
JSON parsing and pydantic validation hold the GIL for as long as the body is large, so in
a thread they would still stall every other request. Order of the checks, cheapest first,
so that an oversized request costs little:

1. JSON syntax (``body: invalid JSON at line L column C``); non-finite numbers (``NaN``,
   ``Infinity``, which Python's parser accepts) refused with the path of each;
2. list lengths against the limits (sensors, cars, layers, profile points, other lists)
   on the raw JSON, before pydantic builds 40 000 objects;
3. the pydantic contract (errors without the rejected input echoed back);
4. upload references (the API checks ownership in the database, then the series are read
   here);
5. the analysis' up-front checks and cost estimate (:mod:`solvers.costs`): fields a worker
   would refuse, memory and time beyond the limits.
"""
from __future__ import annotations

import json
import math
import warnings
from typing import Any, Optional

from pydantic import ValidationError

from ..core import jsontext
from .errors import RequestError, clean_errors, error

#: Lists of a scenario with their own limit: (path, limit key, setting name). A ``*``
#: matches every item of a list.
#: Where a scenario holds a rail profile (solvers.timeseries.RailProfile).
_PROFILES = (("rail_profile",), ("analysis", "passages", "*", "rail_profile"), ("analysis", "profile"))
#: The profile's arrays, in today's spelling and the deprecated one (x, z) that still loads.
_PROFILE_ARRAYS = ("position", "elevation", "x", "z")
SIZED = (
    (("sensors",), "max_sensors", "TRACKVIB_MAX_SENSORS"),
    (("train", "cars"), "max_cars", "TRACKVIB_MAX_CARS"),
    (("track", "layers"), "max_layers", "TRACKVIB_MAX_LAYERS"),
    *((where + (name,), "max_profile_points", "TRACKVIB_MAX_PROFILE_POINTS")
      for where in _PROFILES for name in _PROFILE_ARRAYS),
)
#: Lists whose items are numbers of a record (bounded by the body size and the cost model).
_DATA_KEYS = {"data", "position", "elevation", "values", "x", "z"}


def parse_json(body: bytes, where: str = "body") -> Any:
    """Parse a JSON body; refuse bad syntax and non-finite numbers, naming where."""
    try:
        obj = jsontext.loads(body)  # json.loads' result, or its error (backend/core/jsontext.py)
    except UnicodeDecodeError:
        raise RequestError(422, [error([where], "the body is not UTF-8 text", "json_invalid")]) from None
    except json.JSONDecodeError as exc:
        raise RequestError(422, [error([where], f"invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}",
                                       "json_invalid")]) from None
    bad = non_finite(obj, [where])
    if bad:
        raise RequestError(422, [error(p, "NaN and Infinity are not numbers (JSON has none); give a finite value",
                                       "finite_number") for p in bad])
    return obj


def non_finite(obj: Any, path: list, out: Optional[list] = None, limit: int = 10) -> list:
    """Paths of the first ``limit`` NaN/Infinity values in a parsed JSON document."""
    out = [] if out is None else out
    stack = [(obj, path)]
    while stack and len(out) < limit:
        o, p = stack.pop()
        if isinstance(o, float):
            if not math.isfinite(o):
                out.append(p)
        elif isinstance(o, dict):
            stack.extend((v, p + [k]) for k, v in reversed(list(o.items())))
        elif isinstance(o, list):
            try:  # a record of numbers: one pass in C. A NaN or an infinite item makes the sum
                # non-finite, so a finite sum clears every item; anything else (an overflowing
                # sum, items that are not numbers) takes the item-by-item look below
                if o and math.isfinite(sum(o, 0.0)):
                    continue
            except (TypeError, OverflowError):
                pass
            if o and all(type(x) is float or type(x) is int for x in o):  # a record: one fast pass
                # only a float can be NaN or infinite; an int is finite however long (and
                # math.isfinite of an int past 1e308 raises OverflowError: the model's own
                # validation refuses it then, naming the field)
                if not all(type(x) is int or math.isfinite(x) for x in o):
                    out.extend(p + [i] for i, x in enumerate(o) if type(x) is float and not math.isfinite(x))
                continue
            stack.extend((v, p + [i]) for i, v in reversed(list(enumerate(o))))
    return out[:limit]


def _walk(obj: Any, path: tuple, prefix: list):
    """(value, location) of every item matching ``path`` (``*`` = each list item)."""
    if not path:
        yield obj, prefix
        return
    head, rest = path[0], path[1:]
    if head == "*":
        if isinstance(obj, list):
            for i, v in enumerate(obj):
                yield from _walk(v, rest, prefix + [i])
    elif isinstance(obj, dict) and head in obj:
        yield from _walk(obj[head], rest, prefix + [head])


def check_sizes(scenario: Any, limits: dict, prefix: list) -> None:
    """Refuse lists longer than their limit (422 naming each; before any model is built)."""
    if not isinstance(scenario, dict):
        return
    errs = []
    for path, key, env in SIZED:
        lim = limits[key]
        for v, loc in _walk(scenario, path, list(prefix)):
            if isinstance(v, list) and len(v) > lim:
                errs.append(error(loc, f"at most {lim} items ({env}), got {len(v)}", "too_long",
                                  max_length=lim, actual_length=len(v)))
    # every other list: the generic limit (records are bounded by the body size instead)
    stack = [(scenario, list(prefix))]
    lim = limits["max_list_items"]
    while stack and len(errs) < 20:
        o, p = stack.pop()
        if isinstance(o, dict):
            stack.extend((v, p + [k]) for k, v in o.items())
        elif isinstance(o, list):
            if p and p[-1] in _DATA_KEYS:
                continue
            if len(o) > lim and not any(tuple(p[len(prefix):]) == s[0] for s in SIZED):
                errs.append(error(p, f"at most {lim} items (TRACKVIB_MAX_LIST_ITEMS), got {len(o)}", "too_long",
                                  max_length=lim, actual_length=len(o)))
                continue
            stack.extend((v, p + [i]) for i, v in enumerate(o) if isinstance(v, (dict, list)))
    if errs:
        raise RequestError(422, errs)


def _loc(field: str, prefix: list) -> list:
    return prefix + [int(x) if x.isdigit() else x for x in field.split(".") if x]


def _field_error(exc: ValueError, prefix: list, type_: str = "value_error") -> RequestError:
    """A ValueError 'dotted.field: message' of the solvers as a 422 naming the field."""
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    field, sep, rest = msg.partition(": ")
    if sep and " " not in field and field:
        return RequestError(422, [error(_loc(field, prefix), rest, type_)])
    return RequestError(422, [error(prefix, msg, type_)])


def import_modules(modules: list[str]) -> None:
    """The analysis plug-ins: entry points and TRACKVIB_ANALYSIS_MODULES (solvers.run.load_plugins)."""
    from solvers import run as srun
    srun.load_plugins(modules)


def prepare_job(body: bytes, limits: dict, uploads: Optional[dict] = None) -> dict:
    """A JobCreate body → what the API stores, or the upload ids it must check first.

    Returns ``{"refs": [[id, field], ...]}`` when the scenario names uploads and ``uploads``
    is None; else ``{"kind", "scenario_json", "scenario_hash", "name", "use_cache", "cost"}``.
    Raises :class:`RequestError` (status, detail) for anything refused.
    """
    from solvers import costs
    from solvers.config import canonical_json

    from .resolve import resolve_with, upload_refs
    from .schemas import JobCreate

    import_modules(limits.get("modules", []))
    d = parse_json(body)
    if not isinstance(d, dict):
        raise RequestError(422, [error(["body"], "expected a JSON object {\"scenario\": {...}} or {\"preset\": name}",
                                       "model_type")])
    if isinstance(d.get("scenario"), dict):
        check_sizes(d["scenario"], limits, ["body", "scenario"])
    try:
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always", DeprecationWarning)
            req = JobCreate.model_validate(d)
    except ValidationError as exc:
        raise RequestError(422, clean_errors(exc.errors(), ["body"])) from None
    # deprecated spellings that still load (a rail profile's x/z): the API says so in a header
    deprecations = list(dict.fromkeys(str(w.message) for w in seen if issubclass(w.category, DeprecationWarning)))
    prefix = ["body", "scenario"]
    scenario = req.scenario
    if req.preset is not None:
        from solvers.presets import get_preset
        try:
            scenario = get_preset(req.preset)
        except KeyError as exc:
            raise RequestError(404, f"preset: {exc.args[0] if exc.args else req.preset}") from None
        prefix = ["preset"]
        if req.changes:
            scenario = apply_changes(scenario, req.changes)
    refs = upload_refs(scenario)
    if refs and uploads is None:
        return {"refs": refs}
    if refs:
        try:
            scenario = resolve_with(scenario, uploads)
        except ValidationError as exc:
            raise RequestError(422, clean_errors(exc.errors(), prefix)) from None
    try:
        cost = costs.estimate(scenario)
    except ValidationError as exc:
        raise RequestError(422, clean_errors(exc.errors(), prefix)) from None
    except (ValueError, KeyError, IndexError) as exc:
        raise _field_error(exc if isinstance(exc, ValueError) else ValueError(str(exc)), prefix) from None
    too_much = costs.check(cost, limits["max_job_memory"], limits["max_job_seconds"])
    if too_much:
        field, _, msg = too_much.partition(": ")
        raise RequestError(422, [error(_loc(field, prefix), msg, "cost_limit",
                                       estimated_memory_bytes=float(cost.memory),
                                       estimated_seconds=float(cost.seconds),
                                       max_job_memory=float(limits["max_job_memory"]),
                                       max_job_seconds=float(limits["max_job_seconds"]))])
    text = canonical_json(scenario)
    import hashlib
    return {"kind": scenario.analysis.kind, "scenario_json": text,
            "scenario_hash": hashlib.sha256(text.encode()).hexdigest(),
            "name": req.name or scenario.name, "use_cache": req.use_cache, "deprecations": deprecations,
            "cost": {"memory [bytes]": cost.memory, "seconds [s]": cost.seconds, "field": cost.field,
                     "detail": cost.detail}}


def apply_changes(scenario, changes: dict):
    """The preset with ``changes`` (dotted path → value) applied and validated; 422 naming each
    path that does not exist and each field the changed scenario refuses."""
    from solvers.config import get_field, with_changes
    bad = []
    for path in changes:
        try:
            get_field(scenario, path)
        except ValueError:
            bad.append(error(["body", "changes", path], f"{path}: no such scenario field in this preset "
                             "(a dotted path such as 'track.ballast.stiffness' or 'sensors.0.depth')", "path_unknown"))
    if bad:
        raise RequestError(422, bad)
    try:
        return with_changes(scenario, changes)
    except ValidationError as exc:
        raise RequestError(422, clean_errors(exc.errors(), ["body", "changes"])) from None
    except (ValueError, KeyError, IndexError, TypeError) as exc:
        raise RequestError(422, [error(["body", "changes"], str(exc), "value_error")]) from None


def warm(modules: list[str]) -> bool:
    """Import what the request work needs (called once when a request process starts)."""
    import solvers.config  # noqa: F401
    import solvers.costs  # noqa: F401
    from solvers import run as srun
    srun._load()
    import solvers.presets  # noqa: F401
    import backend.io  # noqa: F401
    import_modules(modules)
    return True


# --------------------------------------------------------------------------- uploads
def write_series_json(series: list, path) -> None:
    """Write the parsed series as JSON without building it in memory (a list of 16 Mi Python
    floats is half a gigabyte): each array in chunks; temporary name, then rename."""
    import os
    from pathlib import Path

    import numpy as np
    path = Path(path)
    tmp = path.with_name("." + path.name + ".tmp")
    with open(tmp, "w") as fh:
        fh.write("[")
        for k, s in enumerate(series):
            arrays = [n for n in ("data", "position", "elevation") if n in type(s).model_fields]
            head = s.model_dump(mode="json", exclude=set(arrays))
            fh.write(("," if k else "") + json.dumps(head)[:-1])
            for n in arrays:
                a = np.asarray(getattr(s, n), dtype=float)
                fh.write(f', "{n}": [')
                for i in range(0, a.size, 50_000):
                    fh.write(("," if i else "") + json.dumps(a[i:i + 50_000].tolist())[1:-1])
                fh.write("]")
            fh.write("}")
        fh.write("]")
    os.replace(tmp, path)


def read_upload(path: str, filename: str, kind: str, unit, quantity, fs, channel, calibration,
                max_samples: int, mapping: Optional[dict] = None) -> dict:
    """Parse a stored upload (``<dir>/original``) with :mod:`backend.io`, write
    ``<dir>/series.json``; returns the format and the channel descriptions. ``mapping``:
    columns, units, sign, time_column, position_column, elevation_column (see backend.io)."""
    from pathlib import Path

    from backend.io import detect_format, read_measurement, read_profile
    p = Path(path)
    data = p.read_bytes()
    m = dict(mapping or {})
    try:
        if kind == "profile":
            if m.get("time_column"):
                raise RequestError(422, f"{filename}: time_column: a rail profile has no time column; use position_column")
            m.pop("time_column", None)
            series, fmt = [read_profile(data, filename, unit=unit, max_samples=max_samples, **m)], "csv"
        else:
            if m.get("position_column") or m.get("elevation_column"):
                raise RequestError(422, f"{filename}: position_column/elevation_column: only rail profiles have them; "
                                        "use time_column for a measurement")
            m.pop("position_column", None)
            m.pop("elevation_column", None)
            fmt = detect_format(data, filename)
            series = read_measurement(data, filename, unit=unit, quantity=None if quantity == "any" else quantity,
                                      fs=fs, channel=channel, calibration=calibration, max_samples=max_samples, **m)
    except MemoryError:
        raise RequestError(422, f"{filename}: reading it needs more memory than a request may use "
                                "(TRACKVIB_REQUEST_MEMORY_LIMIT); the file declares sizes it cannot hold, "
                                "or split it") from None
    except ValueError as exc:  # MeasurementError, UnitError, pydantic ValidationError (NaN...)
        raise RequestError(422, str(exc)[:4000]) from None
    if not series:
        raise RequestError(422, f"{filename}: no channel could be read")
    del data
    write_series_json(series, p.parent / "series.json")
    return {"format": fmt, "channels": [_channel_info(s) for s in series]}


def upgrade_stored_profile(path: str) -> bool:
    """Rewrite a rail-profile upload's ``series.json`` written with the deprecated keys
    ``x``/``z`` in today's spelling (``position``/``elevation``); True if it did.

    Nothing is lost: the numbers are the same (validated by the one profile model, then
    written by :func:`write_series_json`, temporary name then rename), and the uploaded file
    (``original``) stays beside it. A file already in today's spelling is left alone."""
    from pathlib import Path

    from solvers.timeseries import RAIL_PROFILE_OLD_NAMES, RailProfile
    p = Path(path)
    series = json.loads(p.read_text())
    if not any(isinstance(s, dict) and RAIL_PROFILE_OLD_NAMES.keys() & s.keys() for s in series):
        return False
    write_series_json([RailProfile.from_dict(s) for s in series], p)
    return True


def preview_upload(path: str, filename: str, options: dict) -> dict:
    """What the readers make of a stored file (``backend.io.preview``), JSON-safe."""
    from pathlib import Path

    from backend.io import preview

    from .schemas import clean
    data = Path(path).read_bytes()
    try:
        return clean(preview(data, filename, **options))
    except MemoryError:
        raise RequestError(422, f"{filename}: reading it needs more memory than a request may use") from None
    except ValueError as exc:
        raise RequestError(422, str(exc)[:4000]) from None


def _channel_info(s) -> dict:
    src = getattr(s, "source", None)
    if hasattr(s, "fs"):
        return {"channel": s.channel, "quantity": s.quantity, "unit": s.unit, "fs": s.fs, "t0": s.t0,
                "n_samples": s.n_samples, "original_unit": src.original_unit if src else ""}
    return {"channel": "profile", "quantity": "displacement", "unit": "m", "fs": None, "t0": None,
            "n_samples": s.n_points, "original_unit": src.original_unit if src else ""}
