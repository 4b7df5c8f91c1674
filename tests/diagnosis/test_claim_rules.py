"""Claim rules calibrated on world 2's tuning cases (issue 10: a claim rests on evidence
specific to its cause, set from what a candidate does where its cause is absent;
docs/diagnosis_world2.md, "Calibrated claim rules (2026-12-18, helper i10c)").

Fast: ``core._evaluate_fit`` with the fit, the transfer and the misfits stubbed to the figures
measured on the tuning cases (benchmarks/claim_repeat.py), so that only the claim rule runs,
with each cause's own effect test.
"""
from __future__ import annotations

import pytest

from solvers.diagnosis import DiagnosisOptions, core
from solvers.diagnosis.causes import REGISTRY
from solvers.diagnosis.causes.speed_error import SPEED_EFFECT_MIN
from solvers.diagnosis.model import Extension
from tests.diagnosis.stubbed_claim import evaluate_stubbed


def _row(monkeypatch, cause, params, after, time_before=0.5):
    """The round-0 row of ``cause`` with its fit stubbed to ``params`` and the validated
    misfits to ``after`` (kind → misfit after the fit; every misfit is 1 before it, the time
    misfit ``time_before``: below WAVEFORM_KNOWN_RMSD, the waveform predicted)."""
    ext = Extension(speed=20.0 * params.get("speed_factor", 1.0))
    monkeypatch.setattr(core, "parameter_uncertainty", lambda fit, ctx, base: {})

    def misfit(ctx, e, k):
        before = time_before if k == "time" else 1.0
        return after.get(k, before) if e == ext else before
    return evaluate_stubbed(monkeypatch, cause, ext, params, misfit, DiagnosisOptions())[0]


def test_the_band_levels_do_not_refuse_a_speed_error(monkeypatch):
    """t-speed_error-0 (true factor 1.054): fitted 1.062, envelope gain 60.0 %, band levels
    11.7 % worse — refused by the former 2 % veto; the band levels move as much under a 1–2 %
    speed change where no speed error is (t-drift-0: −9.5 %), so they no longer refuse it."""
    row = _row(monkeypatch, "speed_error", {"speed_factor": 1.0615, "true_speed_m_s": 21.2},
               {"envelope": 0.400, "spectrum": 1.117})
    assert row["gain_pct"] == pytest.approx(60.0) and row["other_gain_pct"] == pytest.approx(-11.7)
    assert row["effect_significant"] and row["claimed"] and row["claim_basis"] == "gain", row
    assert row["other_view_used"] is False
    assert REGISTRY["speed_error"].other_view_judges is False


@pytest.mark.parametrize("factor,gain_after", [(1.019, 0.836), (0.982, 0.866), (1.0 + SPEED_EFFECT_MIN, 0.5)])
def test_a_spurious_speed_fit_is_refused_by_its_effect_test(monkeypatch, factor, gain_after):
    """Where no speed error is, the fitted factor stays within 1.9 % of 1 (t-foundation_stiffness-0:
    1.019, envelope gain 16.4 %; t-drift-0: 0.982, 13.4 %): the gain threshold alone would claim
    them, the effect test (|factor − 1| > SPEED_EFFECT_MIN, 3.5 %) does not, the band levels
    now being no veto; at the threshold itself it still refuses."""
    row = _row(monkeypatch, "speed_error", {"speed_factor": factor, "true_speed_m_s": 20.0 * factor},
               {"envelope": gain_after, "spectrum": 1.0})
    assert row["gain_pct"] >= row["min_gain_pct"]
    assert not row["effect_significant"] and not row["claimed"], row


def test_other_causes_keep_their_other_view(monkeypatch):
    """The veto stays for the causes it was set for: a spectral fit (the resonance) that makes
    the predicted waveform 11.7 % worse is refused whatever its band-level gain."""
    assert all(REGISTRY[c].other_view_judges for c in REGISTRY if c != "speed_error")
    monkeypatch.setattr(type(REGISTRY["unmodelled_resonance"]), "significant", lambda self, *a, **k: (True, "stub"))
    row = _row(monkeypatch, "unmodelled_resonance", {"frequency_hz": 300.0}, {"spectrum": 0.5, "time": 0.5 * 1.117})
    assert row["gain_pct"] == pytest.approx(50.0) and row["other_gain_pct"] == pytest.approx(-11.7)
    assert row["other_view_used"] is True and not row["claimed"], row
