"""The claim basis on a cause's own evidence (``Cause.evidence_claim``, core's "evidence"
basis): the void's gain on the sleeper/rail transfer.

Synthetic, no diagnosis run (fast): the transfer gain on records with a known seat, and the
orchestrator's rule on a cause whose evidence claim is given.
"""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from solvers.diagnosis.causes import hanging_sleeper as hs
from solvers.diagnosis.causes.base import Fit
from solvers.diagnosis.model import Extension

ROOT = Path(__file__).resolve().parents[2]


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


# ----------------------------------------------------------------------------- the orchestrator's rule
def _row(monkeypatch, *, passed=True, significant=True, time_before=1.0, other_after=1.0, after=0.993):
    """core._evaluate_fit for the void with the fit, the misfits and the void's own tests
    given: validation spectrum misfit 1 → ``after`` (0.7 % gain, below the 10 % threshold: the
    gain basis cannot claim), the other view (time) ``time_before`` → ``other_after``."""
    from solvers.diagnosis import core
    from solvers.diagnosis.inputs import DiagnosisOptions
    fit = Fit("hanging_sleeper", Extension(hanging=(0, 5e-4, 1.0)), {"sleeper": 0, "gap_m": 5e-4})
    monkeypatch.setattr(core, "fit_cause", lambda cause, ctx, base, ev: fit)
    monkeypatch.setattr(core, "transfer", lambda f, val, base: f.ext)

    def misfit(ctx, e, kind):
        with_void = e.hanging is not None
        if kind == "time":
            return (other_after if with_void else 1.0) * time_before
        return after if with_void else 1.0
    monkeypatch.setattr(core, "misfit", misfit)
    monkeypatch.setattr(core, "parameter_uncertainty", lambda f, cal, base: {})
    monkeypatch.setattr(hs.CAUSE, "significant", lambda *a, **k: (significant, "given"))
    monkeypatch.setattr(hs.CAUSE, "evidence_claim", lambda *a, **k: {"passed": passed, "test": "given"})
    ctx = SimpleNamespace(recs=[SimpleNamespace(bands=None)])
    return core._evaluate_fit("hanging_sleeper", ctx, ctx, Extension(), {}, DiagnosisOptions())


def test_a_passing_evidence_claim_claims_below_the_gain_threshold(monkeypatch):
    row = _row(monkeypatch)
    assert row["gain_pct"] == pytest.approx(0.7) and row["gain_pct"] < row["min_gain_pct"]
    assert row["claimed"] and row["claim_basis"] == "evidence", row


@pytest.mark.parametrize("kw", [dict(passed=False), dict(significant=False),
                                dict(time_before=0.5, other_after=1.05),   # known waveform made 5 % worse
                                dict(after=1.05)])                          # band levels made 5 % worse
def test_no_evidence_claim_without_every_condition(monkeypatch, kw):
    """Not claimed when the evidence test fails, the effect test fails, the fit spoils the
    waveform the model predicts (RMSD before < WAVEFORM_KNOWN_RMSD, loss > MAX_WORSE_PCT), or
    spoils the primary misfit by more than MAX_WORSE_PCT."""
    row = _row(monkeypatch, **kw)
    assert not row["claimed"] and row["claim_basis"] is None, row
