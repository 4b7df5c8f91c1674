"""JSON text to Python objects, quickly and with exactly :func:`json.loads`'s results.

A job's path parses the same 48 kB scenario twice as JSON text (the submission's body in a
request process, the result's manifest in the result route), and ``json.loads`` spends most of
that on the rail profile's 5 000 floats (0.8-0.9 ms each time, idle core). pydantic-core's Rust
parser (``pydantic_core.from_json``, a dependency of pydantic) takes 0.16 ms and gives the same
objects: floats correctly rounded as CPython's (checked on 600 000 random doubles), integers of
any length, ``NaN``/``Infinity`` accepted as ``json.loads`` accepts them, the last of duplicate
keys, key order kept. It is stricter in a few places (a lone surrogate escape such as
``"\\ud800"``, text that is not UTF-8, nesting deeper than its limit); whatever it refuses goes
to ``json.loads``, so what is accepted, what is refused and every error message stay
``json.loads``'s (tests/backend/test_jsontext.py).
"""
from __future__ import annotations

import json
from typing import Any, Union

from pydantic_core import from_json


def loads(data: Union[bytes, str]) -> Any:
    """``json.loads(data)``: the same result or the same exception, usually 5x sooner."""
    try:
        return from_json(data, allow_inf_nan=True)
    except ValueError:  # refused by the fast parser: json.loads decides (and words the error)
        return json.loads(data)
