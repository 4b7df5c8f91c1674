"""``json.dumps`` with the text of long float lists remembered, byte for byte the same output.

Most of a scenario's JSON is its numeric records (the Solares preset's rail profile: 2 x 2 500
floats of a 48 kB document), and most of the time of ``json.dumps`` is ``float.__repr__`` of
them: on one job's path the same profile was formatted three times (the canonical text and
hash at submission, the hash of the scenario the worker runs, the result's manifest), 1.4-1.6 ms
each on an idle core. :func:`dumps` gives the C encoder the document with each long list of
floats replaced by a placeholder and splices in that list's text, taken from a bounded memo
keyed by the list's exact bit pattern (float64 bytes, so ``-0.0`` and ``0.0`` differ) and the
separator; a list seen before (the same profile in the next job, in this process) costs a
conversion to an array and a dictionary look-up instead of 2 500 ``repr`` calls.

The output equals ``json.dumps(obj, **kwargs)`` exactly (tested against it): the encoder writes
a list of floats the same wherever it stands, a placeholder is a string no document can hold
(a fresh random token per call), and only lists whose every item is a ``float`` are memoised
(an ``int`` item prints differently from its float). Hashes computed from this text
(:func:`solvers.config.canonical_json`) are therefore unchanged.
"""
from __future__ import annotations

import json
import secrets
import threading
from collections import OrderedDict
from typing import Any

import numpy as np

#: Lists shorter than this are left to the encoder (a look-up would cost more than it saves).
MIN_ITEMS = 64
#: Most characters of remembered text, all entries together (LRU beyond it).
MEMO_CHARS = 16 * 2**20

_memo: "OrderedDict[tuple, str]" = OrderedDict()
_memo_chars = 0
_lock = threading.Lock()
_stats = {"hits": 0, "misses": 0}


def _list_text(items: list, item_sep: str, allow_nan: bool) -> str:
    """The encoder's text of a list of floats (remembered)."""
    global _memo_chars
    key = (np.array(items, dtype=np.float64).tobytes(), item_sep, allow_nan)
    with _lock:
        text = _memo.get(key)
        if text is not None:
            _memo.move_to_end(key)
            _stats["hits"] += 1
            return text
    text = json.dumps(items, separators=(item_sep, ":"), allow_nan=allow_nan)
    with _lock:
        _stats["misses"] += 1
        if key not in _memo:
            _memo[key] = text
            _memo_chars += len(text)
            while _memo_chars > MEMO_CHARS and _memo:
                _, old = _memo.popitem(last=False)
                _memo_chars -= len(old)
    return text


def _is_float_list(o: list) -> bool:
    return len(o) >= MIN_ITEMS and set(map(type, o)) == {float}


def dumps(obj: Any, *, sort_keys: bool = False, separators: tuple[str, str] | None = None,
          allow_nan: bool = True) -> str:
    """``json.dumps(obj, sort_keys=..., separators=..., allow_nan=...)``, the same text, with
    long float lists' text remembered (see the module docstring). ``obj`` is not modified."""
    item_sep = separators[0] if separators is not None else ", "
    token = "\x00tvjson-" + secrets.token_hex(8) + "-"
    texts: list[str] = []

    def walk(o: Any) -> Any:
        """``o`` with float lists replaced by placeholders (containers copied only where one was)."""
        if isinstance(o, dict):
            out = None
            for k, v in o.items():
                w = walk(v)
                if w is not v:
                    if out is None:
                        out = dict(o)
                    out[k] = w
            return o if out is None else out
        if isinstance(o, list):
            if _is_float_list(o):
                if not allow_nan:  # let the encoder raise exactly as it would
                    return o
                texts.append(_list_text(o, item_sep, allow_nan))
                return f"{token}{len(texts) - 1}"
            out = None
            for i, v in enumerate(o):
                if isinstance(v, (dict, list)):
                    w = walk(v)
                    if w is not v:
                        if out is None:
                            out = list(o)
                        out[i] = w
            return o if out is None else out
        return o

    doc = walk(obj)
    text = json.dumps(doc, sort_keys=sort_keys, separators=separators, allow_nan=allow_nan)
    if not texts:
        return text
    for i, t in enumerate(texts):
        placeholder = json.dumps(f"{token}{i}")
        if text.count(placeholder) != 1:  # cannot happen (a random token); if it did: the plain encoder
            return json.dumps(obj, sort_keys=sort_keys, separators=separators, allow_nan=allow_nan)
        text = text.replace(placeholder, t, 1)
    return text


def memo_stats() -> dict:
    """Hits, misses and the size of the memo (for tests and measurements)."""
    with _lock:
        return {**_stats, "entries": len(_memo), "chars": _memo_chars}
