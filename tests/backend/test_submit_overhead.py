"""The shortcuts on a job's path (issue 16) give exactly what the code they replace gave.

The submission's NaN check must find exactly the values the item-by-item walk found, and the
worker's one heartbeat thread must beat each job as a thread per job did.
"""
from __future__ import annotations

import json
import math
import random
import sys
import time
from pathlib import Path

import pytest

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
        return _floats(rng, rng.randint(64, 300))
    if k == "ints":
        return [rng.randint(-5, 5) for _ in range(rng.randint(64, 100))]
    if k == "mixed":  # an int among floats prints as an int: must not take the float text
        x = _floats(rng, 80)
        x[rng.randrange(80)] = 3
        return x
    if k == "short":
        return _floats(rng, rng.randint(0, 63))
    if k == "str":
        return rng.choice(["a", "é\x00\"\\", "\x00tvjson-0-0", ""])
    if k == "num":
        return rng.choice([1, -0.0, 2.5, True, None, float("nan")])
    if k == "dict":
        return {rng.choice("zyxabc") + str(i): _doc(rng, depth + 1) for i in range(rng.randint(0, 5))}
    return [_doc(rng, depth + 1) for _ in range(rng.randint(0, 5))]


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
    doc = {"a": _doc(rng), "b": [_doc(rng) for _ in range(3)], "big": [1e308, 1e308, 1.0], "huge": [1.0, 10 ** 400, float("nan")],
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

    def beats(j):
        return [t - t0 for k, t in list(store.calls) if k == j]

    def wait_for(cond, timeout=20.0):          # polls: no fixed sleep decides the outcome under load
        deadline = time.monotonic() + timeout
        while not cond() and time.monotonic() < deadline:
            time.sleep(0.01)
        return cond()

    t0 = time.monotonic()
    a = _Monitor(store, "a", "job-a-1", 0.2)
    b = _Monitor(store, "b", "job-b-1", 0.05)  # due sooner than the thread's next look: wakes it
    assert threading.active_count() <= max(n0, 1) + 1  # one thread for both jobs
    assert wait_for(lambda: len(beats("b")) >= 3), beats("b")
    b.stop()
    nb = len(beats("b"))
    assert wait_for(lambda: len(beats("a")) >= 3), beats("a")
    a.stop()
    na = len(beats("a"))
    time.sleep(0.3)                             # longer than both intervals: a stopped job gets no beat
    ba, bb = beats("a"), beats("b")
    assert len(ba) == na and len(bb) == nb, (ba, bb)
    # the k-th beat (k = 1, 2, ...) not before k intervals after the start: the first one
    # interval after it, then every interval, never more often (a late beat under load may
    # come later, never sooner)
    assert all(t >= (k + 1) * 0.2 - 1e-3 for k, t in enumerate(ba)), ba
    assert all(t >= (k + 1) * 0.05 - 1e-3 for k, t in enumerate(bb)), bb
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
