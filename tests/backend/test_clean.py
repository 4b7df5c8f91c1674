"""backend.api.schemas.clean: its one-pass copy of finite number lists gives what the walk gives (issue 16)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from backend.api.schemas import clean


def walk(x):
    """clean as it was: item by item."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: walk(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [walk(v) for v in x]
    return x


def _ident(a, b) -> bool:
    """Same structure, same types, same values (NaN never appears: clean makes it null)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(_ident(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_ident(x, y) for x, y in zip(a, b))
    return a == b


CASES = [
    [1.5, 2, -0.0, 3e-300], [1.0, float("nan")], [float("inf"), 1.0], [float("-inf")], [float("inf"), float("-inf")],
    [1e308, 1e308], [10 ** 400, 1.0], [10 ** 400], [True, False, 1.5], [np.float64(2.5), np.int64(3)],
    [np.float64("nan"), 1.0], (1.0, 2.0), [], [[1.0, float("nan")], [2.0]], [1.0, None], [1.0, "a"],
    [1.0, {"a": float("nan")}], [1.0, (2.0, float("inf"))], ["x", "y"], [None],
    {"profile": {"position": [0.0, 0.1, 0.2], "elevation": [1e-5, float("nan")]}, "n": 3, "s": "t"},
]


@pytest.mark.parametrize("x", CASES, ids=range(len(CASES)))
def test_clean_gives_what_the_walk_gives(x):
    got, want = clean(x), walk(x)
    assert _ident(got, want), (got, want)
    if isinstance(x, list):
        assert got is not x  # a copy, never the caller's list


def test_the_preset_scenario_is_cleaned_unchanged():
    from solvers.presets import get_preset
    d = get_preset("solares-feve").model_dump(mode="json")
    assert _ident(clean(d), walk(d)) and clean(d) == d
