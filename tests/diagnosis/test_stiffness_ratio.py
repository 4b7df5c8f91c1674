"""Foundation stiffness pinned by the sleeper/rail ratio (solvers.diagnosis.causes.foundation_stiffness).

The band levels see a stiffer ballast through the wheel–track (P2) resonance, which the
passing consist's unsprung mass (a nuisance fitted with the factor) moves as well: on world 2's
nominal track f_P2 ∝ k^0.2 above a factor 1 (the pad in series saturates the seat) against
m^−0.5, so the band-level misfit is a flat ridge along (k, m), and the former fit (mass first,
then factor, one round) stopped on it near its start. The sleeper/rail ratio of the same bands
is the rail seat's transfer, which no wheel moves (docs/diagnosis_world2.md, "Stiff ballast,
traced"). Measured there (round 0, flag set survey): v-foundation_stiffness-0 (true 1.762)
fitted 1.523 before, 1.755 with the ratio.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

from solvers.diagnosis.causes.foundation_stiffness import (
    CAUSE,
    PAD_OVER_BALLAST,
    SEAT_COV_BALLAST,
    SEAT_COV_PAD,
    SEAT_SCATTER_FACTORS,
    SEAT_SIGMAS,
)

K_P, K_B, M_S = 90e6, 85e6, 149.0      # world 2's nominal seat (per rail seat), paper 002 table 1


def _lognormal(rng, cov, n):
    s = math.sqrt(math.log(1 + cov ** 2))
    return rng.lognormal(-0.5 * s * s, s, n)


def test_one_sleepers_scatter_band_holds_its_ratio_factor_on_nominal_track():
    """A nominal track (factor 1) whose instrumented sleeper has its own pad and ballast drawn
    with the stated scatter (lognormal, mean 1): the factor its transfer peak reads,
    K̂ = (M_s ω_pk² − k_p)/k_b with ω_pk² = (k_p ε_p + k_b ε_b)/M_s, lies inside
    SEAT_SCATTER_FACTORS (±SEAT_SIGMAS σ) for the normal share of the draws within 0.01
    (Monte Carlo, independent of the linearised σ the constants are derived with; the
    lognormal's skew moves it by ~0.005)."""
    rng = np.random.default_rng(5)
    n = 200_000
    ep, eb = _lognormal(rng, SEAT_COV_PAD, n), _lognormal(rng, SEAT_COV_BALLAST, n)
    w2 = (K_P * ep + K_B * eb) / M_S
    k_hat = (M_S * w2 - K_P) / K_B
    lo, hi = SEAT_SCATTER_FACTORS
    inside = np.mean((k_hat > lo) & (k_hat < hi))
    assert inside == pytest.approx(math.erf(SEAT_SIGMAS / math.sqrt(2)), abs=0.01), inside
    assert PAD_OVER_BALLAST == pytest.approx(K_P / K_B)
    # the band is wider than the cause's effect threshold: a ratio alone cannot claim 1.15
    assert hi > CAUSE.effect and lo < 1 / CAUSE.effect


@pytest.mark.slow  # one world-2 case (generated and cached on first use), one stiffness fit (~1-2 min)
def test_a_stiff_ballast_is_not_traded_for_a_lighter_wheel():
    """v-foundation_stiffness-0 (a seen set; true factor 1.762, consists MT then MM), round 0:
    the factor fitted over the model with the mass fitted (as core does) is within 5 % of the
    truth (measured −0.4 %; the former mass-then-factor fit gave 1.523, −13.5 %)."""
    from claim_rows import case_input

    from solvers.diagnosis.context import make_contexts, split_data
    from solvers.diagnosis.model import Extension
    from solvers.diagnosis.nuisance import unsprung_base
    from tests.diagnosis.world2 import generate, seeds

    case = seeds.BY_ID["v-foundation_stiffness-0"]
    truth = seeds.draw(case)["effects"]["ballast_factor"]
    _, per = make_contexts(case_input(generate.generate_case(case)))
    cal, _, _ = split_data(per)
    fit = CAUSE.fit(cal, unsprung_base(cal, Extension(), CAUSE.metric), {})
    assert fit.parameters["ballast_stiffness_factor"] == pytest.approx(truth, rel=0.05), fit.parameters


@pytest.mark.parametrize("f, fv, gain_ok, claimed", [
    (1.70, 1.70, True, True),      # both views stiff, the ratio gains: claimed
    (1.70, 1.40, True, False),     # the validation seat reads inside one sleeper's scatter
    (1.40, 1.70, True, False),     # the calibration fit does
    (1.70, 1.70, False, False),    # the factor does not lower the validation ratio misfit enough
    (0.40, 0.40, True, False),     # no ratio basis on the soft side (the band levels' side)
])
def test_the_ratio_claim_needs_both_views_above_one_sleepers_scatter(monkeypatch, f, fv, gain_ok, claimed):
    """The evidence claim's rule alone (FoundationStiffness.evidence_claim), its measurements
    stubbed: the validation seat factor (layer_damping.transfer_fit, the damping a nuisance)
    and the validation ratio misfit before/after (a gain of 50 % or 5 % against the 10 %
    threshold)."""
    from types import SimpleNamespace

    from solvers.diagnosis.causes import foundation_stiffness as fs
    from solvers.diagnosis.causes.base import Fit
    from solvers.diagnosis.model import Extension

    monkeypatch.setattr(fs, "channel_pair", lambda recs: (0, 1))
    monkeypatch.setattr(fs, "transfer_fit", lambda ctx, base: {"stiffness_factor": fv, "damping_factor": 1.0})
    monkeypatch.setattr(CAUSE, "transfer", lambda fit, val, base: fit.ext)
    after = 0.5 if gain_ok else 0.95
    monkeypatch.setattr(fs, "misfit", lambda ctx, e, kind: 1.0 if e.ballast_factor == 1.0 else after)
    ctx = SimpleNamespace(recs=[])
    fit = Fit("foundation_stiffness", Extension(ballast_factor=f), {"ballast_stiffness_factor": f})
    ec = CAUSE.evidence_claim(fit, ctx, ctx, Extension(), Extension(), 10.0)
    assert ec["passed"] is claimed, ec["test"]
    assert f < SEAT_SCATTER_FACTORS[1] or ec["validation_ratio_factor"] == fv
