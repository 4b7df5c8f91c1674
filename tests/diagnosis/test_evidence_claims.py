"""The claim basis on a cause's own evidence (``Cause.evidence_claim``, core's "evidence"
basis): the corrugation's moving line and the void's gain on the sleeper/rail transfer.

Synthetic, no diagnosis run (fast): the line threshold against the statistics it is derived
from, the line rule on given levels, and the transfer gain on records with a known seat.
"""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from solvers.diagnosis.causes import corrugation as corr
from solvers.diagnosis.causes import hanging_sleeper as hs
from solvers.diagnosis.causes.base import Fit
from solvers.diagnosis.model import Extension

ROOT = Path(__file__).resolve().parents[2]


def test_the_line_threshold_is_the_chance_maximum_of_random_roughness():
    """Without the cause a window's measured/expected power is exponential (mean 1): the
    largest of N windows exceeds the threshold (less its level allowance) with probability
    LINE_FALSE_ALARM. 20 000 draws of N = 200: the binomial 1σ of a 1 % rate is 0.07 %, so
    4σ = 0.28 % (the approximation N e^-x of 1 − (1 − e^-x)^N is 0.5 % high, within it)."""
    rng = np.random.default_rng(3)
    n, trials = 200, 20000
    x = 10 ** ((corr.line_threshold_db(n) - corr.LINE_LEVEL_ALLOWANCE_DB) / 10)
    rate = np.mean(rng.exponential(1.0, (trials, n)).max(axis=1) > x)
    assert rate == pytest.approx(corr.LINE_FALSE_ALARM, abs=4 * math.sqrt(0.01 * 0.99 / trials))
    # more windows searched, a higher threshold
    assert corr.line_threshold_db(2000) > corr.line_threshold_db(200)


def _ctx(speed):
    p = SimpleNamespace(R=0.45, s=0.65)               # world 2's wheel radius and sleeper spacing
    return SimpleNamespace(speed=speed, recs=[SimpleNamespace(fw=SimpleNamespace(p=p))])


def _claim(monkeypatch, levels, v=(10.0, 12.0), lam=0.05, window=2.0, comb_db=0.0):
    """Corrugation.evidence_claim with line_excess giving ``levels`` [dB]: (own frequency on
    calibration, on validation, other passage's frequency on calibration, on validation), each
    line found at v/λ of its passage; every later window (one wheel-revolution or
    sleeper-passing step from the line) gives ``comb_db``."""
    calls = iter(levels)
    monkeypatch.setattr(corr, "line_excess", lambda ctx, base, lam, a, f_at=None, search_rel=0.0: {
        "excess_db": next(calls, comb_db), "window_hz": window, "n_cells": 300,
        "f_hz": ctx.speed / lam if f_at is None else f_at})
    fit = Fit("corrugation", Extension(corrugation=((lam, 2e-5, 0.0),)), {"wavelength_m": lam})
    return corr.CAUSE.evidence_claim(fit, _ctx(v[0]), _ctx(v[1]), Extension(), Extension())


def test_a_member_of_a_comb_that_moves_with_the_speed_is_not_a_corrugation(monkeypatch):
    """A wheel flat's revolution harmonics k·v/(2πR), the sleeper passing's k·v/s: fixed
    wavelengths too, but their neighbours one step away are lines as well."""
    thr = corr.line_threshold_db(300)
    assert not _claim(monkeypatch, [thr + 5, thr + 5, 0.0, 0.0], comb_db=thr + 1)["passed"]


def test_a_line_that_moves_with_the_speed_is_claimed(monkeypatch):
    thr = corr.line_threshold_db(300)
    assert _claim(monkeypatch, [thr + 5, thr + 1, 0.0, 1.0])["passed"]


def test_a_line_fixed_in_frequency_is_not_a_corrugation(monkeypatch):
    """A resonance: as high at the other passage's passing frequency as at its own."""
    thr = corr.line_threshold_db(300)
    assert not _claim(monkeypatch, [thr + 5, thr + 5, thr + 5, thr + 5])["passed"]
    # a broadband excess (a wheel's impacts, a softer seat) is at both frequencies too
    assert not _claim(monkeypatch, [thr + 2, thr + 2, thr, thr])["passed"]


def test_a_line_on_one_passage_only_is_not_claimed(monkeypatch):
    thr = corr.line_threshold_db(300)
    assert not _claim(monkeypatch, [thr + 10, thr - 0.5, 0.0, 0.0])["passed"]


def test_speeds_too_close_to_tell_a_moving_line_are_not_claimed(monkeypatch):
    """10.0 and 10.05 m/s at 50 mm: 200 and 201 Hz, the ±3 % search ranges overlap."""
    thr = corr.line_threshold_db(300)
    assert not _claim(monkeypatch, [thr + 10, thr + 10, 0.0, 0.0], v=(10.0, 10.05))["passed"]


# ----------------------------------------------------------------------------- the void
FS, N, T0, T_FIRST = 5000.0, int(4.5 * 5000), 0.0, 1.0
AXLES = np.array([0.0, 2.5, 15.0, 17.5, 21.0, 23.5, 36.0, 38.5])


def _void_data(void: bool, seed: int, v: float = 8.0):
    """(params, passage ctx): the example scenario's seat; the sleeper channel is the rail
    channel through the hanging transfer while the voided seat's static deflection is below
    the gap (half its peak), through the supported one elsewhere (or everywhere: no void)."""
    from solvers.config import Scenario
    from solvers.diagnosis.model import params_from, void_influence
    prm = params_from(Scenario.model_validate_json((ROOT / "examples" / "diagnosis" / "nominal.json").read_text()))
    x, wv, _ = void_influence(prm)
    t = T0 + np.arange(N) / FS
    xs = v * (t[:, None] - (T_FIRST + AXLES / v)[None, :])
    uv = prm.Q * np.interp(xs, x, wv, left=0.0, right=0.0).sum(axis=1)
    gap = 0.5 * uv.max()
    rail = np.random.default_rng(seed).standard_normal(N)
    w = 2 * np.pi * np.fft.rfftfreq(N, 1 / FS)
    kp, kb = prm.k_p + 1j * w * prm.c_p, prm.k_b + 1j * w * prm.c_b
    R = np.fft.rfft(rail)
    sup = np.fft.irfft(R * kp / (kp + kb - w ** 2 * prm.m_s), N)
    hang = np.fft.irfft(R * kp / (kp - w ** 2 * prm.m_s), N)
    sleeper = np.where(uv > gap, sup, hang) if void else sup
    pp = SimpleNamespace(axles=AXLES)
    rec = lambda loc, y: SimpleNamespace(fw=SimpleNamespace(p=pp, pa=SimpleNamespace(t0=T0, n=N, location=loc)),  # noqa: E731
                                         meas=y, fs=FS)
    ctx = SimpleNamespace(recs=[rec("sleeper", sleeper), rec("rail", rail)], speed=v, t_first=T_FIRST, i0=0, i1=N)
    return prm, ctx, gap


def test_a_void_gains_on_the_transfer_of_another_passage():
    """The gap from the calibration passage's closure, the gain on an independent passage
    (other rail noise): the misfit with the gap is the sensor-free estimate's spread, a
    fraction of the supported seat's ~6 dB; at least the cause's 10 % threshold by far."""
    prm, cal, gap = _void_data(True, 1)
    _, val, _ = _void_data(True, 2)
    tg = hs.transfer_gain(cal, val, prm, fit_gap=1e-3)
    assert tg["gap_from"].startswith("closure")
    assert tg["gap_m"] == pytest.approx(gap, rel=0.2)         # closure_gap's own test tolerance
    assert tg["gain_pct"] >= 50.0, tg


@pytest.mark.parametrize("gap", [1e-4, 3e-4, 1e-3, 4e-3])
def test_a_linear_seat_gains_nothing_on_the_transfer_whatever_the_gap(gap):
    """No void: the supported seat is the model, so any gap predicts a hanging transfer the
    data do not show — the transfer misfit gets worse (gain below 0), never a claim."""
    prm, cal, _ = _void_data(False, 1)
    _, val, _ = _void_data(False, 2)
    tg = hs.transfer_gain(cal, val, prm, fit_gap=gap)
    assert tg["gap_from"] == "the fit"                          # no closure on a linear seat
    assert tg["gain_pct"] < 0.0, tg
