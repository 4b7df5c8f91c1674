"""Errors of request handling that cross process boundaries, and 422 bodies that never
echo what a client sent (a rejected 48 MiB body must not come back in the answer)."""
from __future__ import annotations

import math
from typing import Any, Iterable, Sequence

#: Longest representation of a rejected value quoted back in a 422 [characters].
MAX_ECHO = 80


class RequestError(Exception):
    """An HTTP error raised in a request process (picklable, unlike HTTPException)."""

    def __init__(self, status: int, detail: Any, headers: dict | None = None):
        super().__init__(status, detail, headers)
        self.status, self.detail, self.headers = status, detail, headers


def short(value: Any) -> Any:
    """A scalar short enough to quote, else a note of its type and size."""
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, (int, float)):
        if isinstance(value, float) and not math.isfinite(value):
            return str(value)
        return value
    if isinstance(value, str):
        return value if len(value) <= MAX_ECHO else f"<string of {len(value)} characters>"
    if isinstance(value, (list, tuple)):
        return f"<list of {len(value)} items>"
    if isinstance(value, dict):
        return f"<object with {len(value)} keys>"
    if isinstance(value, (bytes, bytearray)):
        return f"<{len(value)} bytes>"
    r = repr(value)
    return r if len(r) <= MAX_ECHO else f"<{type(value).__name__}>"


def error(loc: Sequence, msg: str, type_: str = "value_error", **ctx) -> dict:
    e = {"type": type_, "loc": list(loc), "msg": msg}
    if ctx:
        e["ctx"] = {k: short(v) for k, v in ctx.items()}
    return e


def _analysis_kinds() -> set:
    from solvers.config import analysis_kinds  # the registry: built-in kinds and plug-ins
    return set(analysis_kinds())


def clean_errors(errors: Iterable[dict], prefix: Sequence = (), limit: int = 20) -> list[dict]:
    """pydantic/FastAPI error dicts without large inputs: ``input`` only when short, ``ctx``
    values shortened, at most ``limit`` errors (a 40 000-item list can have 40 000)."""
    out = []
    errors = list(errors)
    kinds = _analysis_kinds()
    for e in errors[:limit]:
        loc = list(prefix) + [x for x in e.get("loc", ())]
        # pydantic names the member of the analysis union ("analysis.diagnose.options"): the
        # field the user wrote is analysis.options (as the CLI reports it)
        loc = [x for i, x in enumerate(loc) if not (i > 0 and loc[i - 1] == "analysis" and x in kinds)]
        d = {"type": e.get("type", "value_error"), "loc": loc,
             "msg": str(e.get("msg", ""))[:2000]}
        if "input" in e:
            v = short(e["input"])
            if not (isinstance(v, str) and v.startswith("<")):
                d["input"] = v
        if e.get("ctx"):
            d["ctx"] = {k: short(v) for k, v in e["ctx"].items()}
        out.append(d)
    if len(errors) > limit:
        out.append({"type": "too_many_errors", "loc": list(prefix), "msg": f"{len(errors) - limit} more errors not shown"})
    return out
