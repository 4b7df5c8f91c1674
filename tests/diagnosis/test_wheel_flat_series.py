"""The wheel flat's own evidence: impulses one wheel revolution apart on both channels of both
passages (causes.wheel_flat.passage_series, WheelFlat.evidence_claim)."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from solvers.diagnosis.causes import wheel_flat as wf
from solvers.diagnosis.causes.base import Fit
from solvers.diagnosis.context import Ctx
from solvers.diagnosis.model import Extension

R = 0.45
C = 2 * math.pi * R


def _rec(location):
    pa = SimpleNamespace(location=location, n=20000, t0=0.0, fs=5000.0)
    return SimpleNamespace(fw=SimpleNamespace(pa=pa, p=SimpleNamespace(R=R)), fs=5000.0, location=location)


def _ctx(v, label):
    return Ctx([_rec("sleeper"), _rec("rail")], 0, 20000, v, 0.5, label)


@pytest.fixture
def fake_impulses(monkeypatch):
    """impulses() of each (passage label, channel) from a table the test fills."""
    table = {}

    def impulses(ctx, ext):
        t = np.asarray(table.get((ctx.label, ctx.recs[0].fw.pa.location), []), float)
        return t, np.ones_like(t), None, None
    monkeypatch.setattr(wf, "impulses", impulses)
    return table


def _series(t0, v, n, C_=C):
    return [t0 + k * C_ / v for k in range(n)]


def _claim(cal, val):
    return wf.CAUSE.evidence_claim(Fit("wheel_flat", Extension(), {}), cal, val, Extension(), Extension())


def test_a_flats_impacts_on_both_channels_of_both_passages_make_the_claim(fake_impulses):
    cal, val = _ctx(20.0, "p0"), _ctx(26.0, "p1")
    noise = [0.7, 1.9, 2.4]
    # a wheel 2 % larger than the nominal one (a fleet's scatter), the impacts 1 ms apart on the channels
    for lab, v in (("p0", 20.0), ("p1", 26.0)):
        s = _series(1.0, v, 4, 1.02 * C)
        fake_impulses[(lab, "sleeper")] = sorted(s + noise)
        fake_impulses[(lab, "rail")] = sorted([x + 0.001 for x in s])
    ec = _claim(cal, val)
    assert ec["passed"] and ec["runs"] == [4, 4]
    assert ec["circumference_m"][0] == pytest.approx(1.02 * C, rel=1e-3)


def test_no_claim_from_one_passage_one_channel_or_a_wheelbase(fake_impulses):
    cal, val = _ctx(20.0, "p0"), _ctx(26.0, "p1")
    s0, s1 = _series(1.0, 20.0, 4), _series(1.0, 26.0, 4)
    # the series on one passage only
    fake_impulses.update({("p0", "sleeper"): s0, ("p0", "rail"): s0, ("p1", "sleeper"): s1[:2], ("p1", "rail"): s1[:2]})
    ec = _claim(cal, val)
    assert not ec["passed"] and ec["runs"] == [4, 2]
    # the series on one channel of each passage (the other channel's impulses elsewhere: a
    # loose sensor's landings, a rattle)
    fake_impulses.update({("p1", "sleeper"): s1, ("p1", "rail"): [x + 0.02 for x in s1]})
    assert not _claim(cal, val)["passed"]
    # axles passing: two wheelbases (2.5 m, 4 % short of 2πR at the fleet's edge) and the
    # bogie centres 14 m apart: runs of 2, never 3
    axles = np.array([0.0, 2.5, 14.0, 16.5, 20.0, 22.5, 34.0, 36.5])
    for lab, v in (("p0", 20.0), ("p1", 26.0)):
        fake_impulses[(lab, "sleeper")] = fake_impulses[(lab, "rail")] = list(1.0 + axles / v)
    ec = _claim(cal, val)
    assert not ec["passed"] and max(ec["runs"]) <= 2


def test_a_wheel_outside_the_fleets_radius_range_makes_no_series(fake_impulses):
    cal, val = _ctx(20.0, "p0"), _ctx(26.0, "p1")
    for lab, v in (("p0", 20.0), ("p1", 26.0)):
        fake_impulses[(lab, "sleeper")] = fake_impulses[(lab, "rail")] = _series(1.0, v, 5, (1 + 2 * wf.SERIES_C_REL) * C)
    assert _claim(cal, val)["runs"] == [1, 1]


def test_one_channel_has_no_series_claim(fake_impulses):
    one = Ctx([_rec("rail")], 0, 20000, 20.0, 0.5, "p0")
    fake_impulses[("p0", "rail")] = _series(1.0, 20.0, 5)
    assert wf.passage_series(one, Extension())["run"] == 0
    assert wf.CAUSE.evidence_claim(Fit("wheel_flat", Extension(), {}), one, one, Extension(), Extension()) is None


def test_the_effect_test_passes_on_the_series_where_the_fit_missed_the_impacts():
    """a-wheel_flat-1 (world 2): the calibration passage's first-axle time 22 m off put the fit's
    impacts where the data have none; the series in the data still shows the flat."""
    fit = Fit("wheel_flat", Extension(), {"axle": 0, "length_m": 0.0, "depth_m": 0.0, "phase_m": 0.0})
    ctx = _ctx(20.0, "p0")
    ok, why = wf.CAUSE.significant(fit, None, {"wheel_flat": {"revolution_series_run": [3, 4]}}, None, ctx)
    assert ok and "found 3" in why
    ok, _ = wf.CAUSE.significant(fit, None, {"wheel_flat": {"revolution_series_run": [2, 4]}}, None, ctx)
    assert not ok
