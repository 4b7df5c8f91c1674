"""The shortcuts on a job's path (issue 16) give exactly what the code they replace gave.

``solvers.jsontext.dumps`` must be byte for byte ``json.dumps`` (the scenario hash is taken of
its text: a changed byte would change every hash and miss every cached result), and the
submission's NaN check must find exactly the values the item-by-item walk found.
"""
from __future__ import annotations

import json
import math
import random
import sys
import time
from pathlib import Path

import pytest

from solvers import jsontext

ROOT = Path(__file__).resolve().parents[2]


def _floats(rng: random.Random, n: int) -> list:
    pool = [0.0, -0.0, 1.0, 1e16, 1e-5, 1e-4, 123456789012345680.0, 5e-324, 1.7976931348623157e308,
            float("nan"), float("inf"), float("-inf"), 0.1, 100.0]
    return [rng.choice(pool) if rng.random() < 0.3 else rng.uniform(-1e3, 1e3) * 10 ** rng.randint(-12, 12)
            for _ in range(n)]


def _doc(rng: random.Random, depth: int = 0):
    kinds = ["floats", "ints", "mixed", "short", "str", "num", "dict", "list"] if depth < 4 else ["floats", "str", "num"]
    k = rng.choice(kinds)
    if k == "floats":
        return _floats(rng, rng.randint(jsontext.MIN_ITEMS, 300))
    if k == "ints":
        return [rng.randint(-5, 5) for _ in range(rng.randint(64, 100))]
    if k == "mixed":  # an int among floats prints as an int: must not take the float text
        x = _floats(rng, 80)
        x[rng.randrange(80)] = 3
        return x
    if k == "short":
        return _floats(rng, rng.randint(0, jsontext.MIN_ITEMS - 1))
    if k == "str":
        return rng.choice(["a", "é\x00\"\\", "\x00tvjson-0-0", ""])
    if k == "num":
        return rng.choice([1, -0.0, 2.5, True, None, float("nan")])
    if k == "dict":
        return {rng.choice("zyxabc") + str(i): _doc(rng, depth + 1) for i in range(rng.randint(0, 5))}
    return [_doc(rng, depth + 1) for _ in range(rng.randint(0, 5))]


@pytest.mark.parametrize("seed", range(40))
def test_dumps_is_json_dumps_byte_for_byte(seed):
    rng = random.Random(seed)
    doc = {"a": _doc(rng), "b": [_doc(rng), _doc(rng)], "profile": {"position": _floats(rng, 500)}}
    before = json.dumps(doc, allow_nan=True)  # doc must not be modified either
    for kw in ({}, {"sort_keys": True, "separators": (",", ":")}, {"separators": (", ", ": ")}):
        for _ in range(2):  # the second time from the memo
            assert jsontext.dumps(doc, **kw) == json.dumps(doc, **kw)
    assert json.dumps(doc, allow_nan=True) == before


def test_memo_tells_negative_zero_and_int_items_apart():
    a = [0.0] * 100
    b = [-0.0] * 100
    c = [0.0] * 99 + [0]
    for x in (a, b, c, a, b, c):
        assert jsontext.dumps({"x": x}) == json.dumps({"x": x})
    s0 = jsontext.memo_stats()
    assert jsontext.dumps([a]) == json.dumps([a])
    assert jsontext.memo_stats()["hits"] == s0["hits"] + 1  # a list seen before is not formatted again


def test_dumps_refuses_nan_like_json_when_not_allowed():
    with pytest.raises(ValueError):
        jsontext.dumps({"x": [1.0] * 99 + [float("nan")]}, allow_nan=False)


def test_scenario_hash_unchanged():
    """The canonical text of a real scenario (48 kB, its rail profile) equals json.dumps's, so
    hashes stored by earlier versions still match."""
    sys.path.insert(0, str(ROOT))
    from benchmarks.bench_service import scenario
    from solvers.config import Scenario, canonical_json
    sc = Scenario.model_validate(scenario(steps=0, n=10))
    plain = json.dumps(sc.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    assert canonical_json(sc) == plain
    assert canonical_json(sc) == plain  # from the memo


def _non_finite_reference(obj, path, limit=10):
    """The walk item by item (the code before the one-sum shortcut)."""
    out, stack = [], [(obj, path)]
    while stack and len(out) < limit:
        o, p = stack.pop()
        if isinstance(o, float):
            if not math.isfinite(o):
                out.append(p)
        elif isinstance(o, dict):
            stack.extend((v, p + [k]) for k, v in reversed(list(o.items())))
        elif isinstance(o, list):
            stack.extend((v, p + [i]) for i, v in reversed(list(enumerate(o))))
    return out[:limit]


@pytest.mark.parametrize("seed", range(40))
def test_non_finite_finds_what_the_walk_found(seed):
    from backend.api.prepare import non_finite
    rng = random.Random(seed)
    doc = {"a": _doc(rng), "b": [_doc(rng) for _ in range(3)], "big": [1e308, 1e308, 1.0],
           "flags": [True, False] * 40}
    assert non_finite(doc, ["body"]) == _non_finite_reference(doc, ["body"])


class _FakeStore:
    def __init__(self, cancel_after: int = 10**9):
        self.calls: list[tuple[str, float]] = []
        self.cancel_after = cancel_after

    def beat(self, job_id, key, fraction, message):
        self.calls.append((job_id, time.monotonic()))
        return True, len(self.calls) >= self.cancel_after


def test_one_heartbeat_thread_beats_every_job_on_its_interval():
    """The worker's shared heartbeat thread (one per process, not one per job): each job's
    first beat one interval after its start, then every interval; a stopped job gets no more
    beats; the cancel flag a beat reads reaches the job's check."""
    import threading

    from backend.jobs.task import Cancelled, _Monitor
    store = _FakeStore()
    n0 = threading.active_count()
    t0 = time.monotonic()
    a = _Monitor(store, "a", "job-a-1", 0.2)
    b = _Monitor(store, "b", "job-b-1", 0.05)  # due sooner than the thread's next look: wakes it
    time.sleep(0.45)
    b.stop()
    nb = sum(1 for j, _ in store.calls if j == "b")
    time.sleep(0.3)
    a.stop()
    beats_a = [t - t0 for j, t in store.calls if j == "a"]
    beats_b = [t - t0 for j, t in store.calls if j == "b"]
    assert beats_a and beats_a[0] >= 0.2 - 1e-3  # not before its interval
    assert 2 <= len(beats_a) <= 5, beats_a  # ~0.2, 0.4, 0.6 (0.75 s in all)
    assert beats_b[0] >= 0.05 - 1e-3 and nb >= 3, beats_b
    assert len(beats_b) == nb  # none after stop
    assert threading.active_count() <= max(n0, 1) + 1  # one thread for both jobs
    cstore = _FakeStore(cancel_after=1)
    c = _Monitor(cstore, "c", "job-c-1", 0.05)
    try:
        deadline = time.monotonic() + 5
        while not cstore.calls and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.01)
        with pytest.raises(Cancelled):
            c.check()
    finally:
        c.stop()
