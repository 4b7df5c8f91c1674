"""No claim from a fit whose key parameter lies at a bound of its search (core.bound_test,
Cause.search_bounds; docs/diagnosis_world2.md "Fits at their search bound").

A fit pinned at the edge of the range it searched says the optimum lies outside that range or
the extension soaks up another effect: it is no evidence of the parameter's value. Fast:
``core._evaluate_fit`` with the fit, transfer and misfits stubbed (tests/diagnosis/stubbed_claim),
so only the claim rule runs, each cause with its own effect test and stated search bounds.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from solvers.diagnosis import DiagnosisOptions, core
from solvers.diagnosis.causes import REGISTRY
from solvers.diagnosis.causes.base import HALF_BAND, SearchBound
from solvers.diagnosis.causes.sensor_bandwidth import corner_search_low
from solvers.diagnosis.causes.speed_error import SPEED_FACTOR_TOL, SPEED_SEARCH
from solvers.diagnosis.context import _bands
from solvers.diagnosis.model import Extension
from tests.diagnosis.stubbed_claim import evaluate_stubbed


def _row(monkeypatch, cause, params, ext, after, sigma=None, time_before=0.5):
    """The round-0 row of ``cause``: its fit stubbed to ``params`` on ``ext``, the validated
    misfits to ``after`` (kind → misfit after; 1 before, the time misfit ``time_before``), the
    parameters' 1-σ to ``sigma``."""
    monkeypatch.setattr(core, "parameter_uncertainty", lambda fit, ctx, base: dict(sigma or {}))

    def misfit(ctx, e, k):
        before = time_before if k == "time" else 1.0
        return after.get(k, before) if e == ext else before
    return evaluate_stubbed(monkeypatch, cause, ext, params, misfit, DiagnosisOptions())[0]


def _speed(monkeypatch, factor, gain_after=0.853, sigma=None):
    return _row(monkeypatch, "speed_error", {"speed_factor": factor, "true_speed_m_s": 20.0 * factor},
                Extension(speed=20.0 * factor), {"envelope": gain_after, "spectrum": 1.0}, sigma)


def test_a_speed_factor_at_its_search_bound_is_not_claimed(monkeypatch):
    """The held-out report's case in stub: a speed factor of 0.804 against the search's 0.8,
    envelope gain 14.7 % (threshold 5 %), effect test passed (|0.196| > 3.5 %): claimed before
    the bound rule; now refused, with the reason in the finding's text."""
    row = _speed(monkeypatch, 0.804)
    assert row["gain_pct"] == pytest.approx(14.7) and row["effect_significant"]
    assert not row["claimed"] and row["claim_basis"] is None, row
    assert set(row["at_search_bound"]) == {"speed_factor"}
    hit = row["at_search_bound"]["speed_factor"]
    assert hit["side"] == "lower" and hit["bound"] == SPEED_SEARCH[0]
    assert hit["tolerance"] == pytest.approx(SPEED_FACTOR_TOL)
    t = row["bound_test"]
    assert t.startswith("not claimed") and "search bound 0.8" in t and "outside the range searched" in t, t


@pytest.mark.parametrize("factor", [1.245, 1.25, 0.79])
def test_the_upper_bound_and_beyond_the_bound_count_too(monkeypatch, factor):
    """At the upper bound, and beyond a bound (the waveform refinement searches ±3 % around the
    envelope's estimate, so it can leave the range)."""
    row = _speed(monkeypatch, factor)
    assert row["effect_significant"] and not row["claimed"], row
    assert row["at_search_bound"]["speed_factor"]["side"] == ("upper" if factor > 1 else "lower")


def test_a_speed_factor_inside_the_range_is_claimed(monkeypatch):
    """More than its resolution (SPEED_FACTOR_TOL) inside the range: claimed as before, no bound
    recorded (the tuning cases' speed errors are 5–8 %, fitted 1.058–1.081)."""
    for factor in (0.85, 0.8 + 1.5 * SPEED_FACTOR_TOL, 1.0615):
        row = _speed(monkeypatch, factor)
        assert row["claimed"] and row["claim_basis"] == "gain", (factor, row)
        assert row["at_search_bound"] == {} and row["bound_test"] == ""


def test_a_one_sigma_reaching_the_bound_refuses_the_claim(monkeypatch):
    """0.815 is 1.5 resolutions inside the range: claimed with a 1-σ of 0.005, refused with one
    of 0.02 (the data do not place it inside the range either)."""
    assert _speed(monkeypatch, 0.815, sigma={"speed_factor": 0.005})["claimed"]
    row = _speed(monkeypatch, 0.815, sigma={"speed_factor": 0.02})
    assert not row["claimed"] and row["at_search_bound"]["speed_factor"]["tolerance"] == pytest.approx(0.02)


def test_a_damping_factor_at_its_bound_is_not_claimed(monkeypatch):
    """A layer-damping factor at its lower bound 0.1 (t-layer_damping-2's validation fit landed
    there, docs "Calibrated claim rules"): with a 12 % band-level gain (threshold 10 %) and its
    effect test passed, refused; a factor of 3.46 (t-layer_damping-1, claimed on its gain) not."""
    c = REGISTRY["layer_damping"]
    lo, hi = c.bounds
    for f, claimed in ((lo * 1.05, False), (hi / 1.2, False), (3.46, True)):
        ext = Extension(damping_factor=f)
        row = _row(monkeypatch, "layer_damping", {c.param: f}, ext, {"spectrum": 0.88})
        assert row["effect_significant"] and row["gain_pct"] == pytest.approx(12.0)
        assert row["claimed"] is claimed, (f, row)
        assert (c.param in row["at_search_bound"]) is (not claimed)


def test_search_bound_at_log_and_linear():
    """The tolerance is max(resolution, 1-σ): a ratio on a log range, a distance on a linear one."""
    b = SearchBound(60.0, 2000.0, HALF_BAND, True)
    assert b.at(60.0)[0] == "lower" and b.at(63.0)[0] == "lower" and b.at(64.0) is None
    assert b.at(1900.0)[0] == "upper" and b.at(180.0) is None
    assert b.at(80.0, sigma=30.0)[0] == "lower"          # σ/x = 0.375 > ln(80/60) = 0.288
    assert b.at(55.0)[0] == "lower"                        # beyond the bound
    s = SearchBound(0.8, 1.25, 0.01, False)
    assert s.at(0.809)[0] == "lower" and s.at(0.811) is None and s.at(1.241)[0] == "upper"
    assert math.isclose(s.at(0.8)[2], 0.01)


def test_every_cause_with_a_bounded_search_states_it():
    """The causes whose key parameter is searched over a fixed range state it, with a resolution
    and where it comes from; the corner's lower bound is 60 Hz on the bands from 30 Hz (the one
    the world-2 corners of 60–62 Hz sat at)."""
    bands = _bands(30.0, 1000.0)
    assert corner_search_low(bands) == pytest.approx(60.0)
    rec = type("R", (), {"bands": bands, "fs": 4096.0})()
    ctx = type("C", (), {"recs": [rec], "speed": 20.0, "i0": 0, "i1": 4096 * 4})()
    fits = {"speed_error": {"speed_factor": 1.0}, "sensor_bandwidth": {"corner_frequency_hz": 300.0, "order": 2},
            "unmodelled_resonance": {"frequency_hz": 300.0}, "hanging_sleeper": {"sleeper": 0, "gap_m": 5e-4},
            "wheel_flat": {"axle": 0, "length_m": 0.05}, "corrugation": {"wavelength_m": 0.06, "frequency_at_speed_hz": 333.0},
            "layer_damping": {"damping_factor": 1.0}, "foundation_stiffness": {"ballast_stiffness_factor": 1.0}}
    for name, P in fits.items():
        c = REGISTRY[name]
        sb = c.search_bounds(core.Fit(name, Extension(), P), ctx)
        assert sb, name
        for k, b in sb.items():
            assert k in P and b.lo < P[k] < b.hi and b.why, (name, k, b)
            assert b.at(P[k]) is None, (name, k, b)
            assert (b.resolution > 1) if b.log else (b.resolution > 0)
    assert np.isclose(REGISTRY["sensor_bandwidth"].search_bounds(core.Fit("sensor_bandwidth", Extension(), fits["sensor_bandwidth"]), ctx)["corner_frequency_hz"].lo, 60.0)
