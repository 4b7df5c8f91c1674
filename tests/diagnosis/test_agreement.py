"""Agreement of two independent fits of one cause (issue 10: claim a cause when the fit on the
calibration data and the fit on the validation data agree, not only on its gain).

Fast: each cause's ``agree`` on synthetic parameter pairs, one pair inside and one outside its
tolerance, and the tolerances against the resolution arguments they state (the impact level's
degrees of freedom, the record's Rayleigh resolution, the 1/6-octave bands, the fit's grid).
Slow: the claim path of the orchestrator in world 1 (tests/diagnosis/truth_world.py): a flat
and a corrugation whose gain threshold is raised above their gain (which stays above half of
it) are claimed on the agreement of their two fits; on the nominal track (the control)
nothing is.
(World 1's voided sleeper, 23.5 % against its 25 %, is NOT claimed on agreement: its second
passage's gap fits 0.16 mm against the first's 0.42 mm, truth 0.41 mm — the gap misfit is
many-valued, docs/diagnosis.md.)
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from solvers.diagnosis.causes import REGISTRY
from solvers.diagnosis.causes.base import HALF_BAND, Cause, Fit, Resolution
from solvers.diagnosis.causes.corrugation import CORRUGATION_SCAN_REL
from solvers.diagnosis.causes.hanging_sleeper import GAP_RATIO
from solvers.diagnosis.causes.rail_joint import JOINT_TOL_M
from solvers.diagnosis.causes.wheel_flat import FLAT_LENGTH_RATIO
from solvers.diagnosis.model import Extension
from solvers.diagnosis_schema import CAUSES

RES = Resolution(duration_s=4.0, speeds_m_s=(18.0, 24.0), fs=2048.0)


def _fit(cause, **P):
    return Fit(cause, Extension(), P)


def _flat(axle, L):
    return _fit("wheel_flat", axle=axle, length_m=L, depth_m=L * L / (16 * 0.46), phase_m=0.4)


def _corr(lam, v=18.0):
    return _fit("corrugation", wavelength_m=lam, amplitude_m=2e-5, frequency_at_speed_hz=v / lam)


#: (cause, fit a, fit b, expected agreement, why): each pair a step inside or outside the
#: tolerance the cause states (the tolerance's reason is in its module)
PAIRS = [
    ("wheel_flat", _flat(2, 0.050), _flat(2, 0.060), True, "same axle, lengths 1.20 apart < 1.30"),
    ("wheel_flat", _flat(2, 0.040), _flat(2, 0.060), False, "same axle, lengths 1.50 apart > 1.30"),
    ("wheel_flat", _flat(1, 0.050), _flat(2, 0.050), False, "same length on another axle"),
    ("wheel_flat", _flat(1, 0.0), _flat(1, 0.050), False, "one fit found no flat"),
    ("rail_joint", _fit("rail_joint", position_m=0.60, depth_m=1e-3, half_length_m=0.3),
     _fit("rail_joint", position_m=0.68, depth_m=5e-4, half_length_m=0.4), True, "8 cm apart < 12 cm"),
    ("rail_joint", _fit("rail_joint", position_m=0.60, depth_m=1e-3, half_length_m=0.3),
     _fit("rail_joint", position_m=0.80, depth_m=1e-3, half_length_m=0.3), False, "20 cm apart > 12 cm"),
    ("rail_joint", _fit("rail_joint", position_m=0.60, depth_m=1e-3, half_length_m=0.3, spacing_m=18.0),
     _fit("rail_joint", position_m=0.62, depth_m=1e-3, half_length_m=0.3, spacing_m=18.2), True, "series, spacing 0.2 m < 0.24 m"),
    ("rail_joint", _fit("rail_joint", position_m=0.60, depth_m=1e-3, half_length_m=0.3, spacing_m=18.0),
     _fit("rail_joint", position_m=0.62, depth_m=1e-3, half_length_m=0.3, spacing_m=18.5), False, "series, spacing 0.5 m > 0.24 m"),
    ("rail_joint", _fit("rail_joint", position_m=0.60, depth_m=1e-3, half_length_m=0.3, spacing_m=18.0),
     _fit("rail_joint", position_m=0.60, depth_m=1e-3, half_length_m=0.3), False, "a series against a single dip"),
    ("corrugation", _corr(0.0600), _corr(0.0602, v=24.0), True, "0.33 % apart < 0.5 %"),
    ("corrugation", _corr(0.0600), _corr(0.0630, v=24.0), False, "5 % apart > 0.5 %"),
    ("unmodelled_resonance", _fit("unmodelled_resonance", frequency_hz=300.0, damping_ratio=0.03, gain=1.0, peak_amplification=17.0),
     _fit("unmodelled_resonance", frequency_hz=312.0, damping_ratio=0.05, gain=0.5, peak_amplification=6.0), True, "4 % < half a band (5.9 %)"),
    ("unmodelled_resonance", _fit("unmodelled_resonance", frequency_hz=300.0, damping_ratio=0.03, gain=1.0, peak_amplification=17.0),
     _fit("unmodelled_resonance", frequency_hz=330.0, damping_ratio=0.03, gain=1.0, peak_amplification=17.0), False, "10 % > half a band"),
    ("sensor_bandwidth", _fit("sensor_bandwidth", corner_frequency_hz=200.0, order=2),
     _fit("sensor_bandwidth", corner_frequency_hz=208.0, order=4), True, "4 %, the order not compared"),
    ("sensor_bandwidth", _fit("sensor_bandwidth", corner_frequency_hz=200.0, order=2),
     _fit("sensor_bandwidth", corner_frequency_hz=240.0, order=2), False, "20 % > half a band"),
    ("foundation_stiffness", _fit("foundation_stiffness", ballast_stiffness_factor=0.50),
     _fit("foundation_stiffness", ballast_stiffness_factor=0.55), True, "ratio 1.10 < 1.15, both below 1"),
    ("foundation_stiffness", _fit("foundation_stiffness", ballast_stiffness_factor=0.50),
     _fit("foundation_stiffness", ballast_stiffness_factor=0.62), False, "ratio 1.24 > 1.15"),
    ("foundation_stiffness", _fit("foundation_stiffness", ballast_stiffness_factor=0.95),
     _fit("foundation_stiffness", ballast_stiffness_factor=1.05), False, "either side of nominal"),
    ("layer_damping", _fit("layer_damping", damping_factor=1.6), _fit("layer_damping", damping_factor=1.9), True, "ratio 1.19 < 1.3"),
    ("layer_damping", _fit("layer_damping", damping_factor=1.6), _fit("layer_damping", damping_factor=2.4), False, "ratio 1.5 > 1.3"),
    ("hanging_sleeper", _fit("hanging_sleeper", sleeper=0, gap_m=7e-4), _fit("hanging_sleeper", sleeper=0, gap_m=8e-4), True, "ratio 1.14 < 1.20"),
    ("hanging_sleeper", _fit("hanging_sleeper", sleeper=0, gap_m=5e-4), _fit("hanging_sleeper", sleeper=0, gap_m=8e-4), False, "ratio 1.6 > 1.20"),
    ("hanging_sleeper", _fit("hanging_sleeper", sleeper=0, gap_m=7e-4), _fit("hanging_sleeper", sleeper=1, gap_m=7e-4), False, "another sleeper"),
    ("speed_error", _fit("speed_error", speed_factor=1.05, true_speed_m_s=18.9), _fit("speed_error", speed_factor=1.056, true_speed_m_s=25.3), True, "0.6 % apart < 1 %"),
    ("speed_error", _fit("speed_error", speed_factor=1.05, true_speed_m_s=18.9), _fit("speed_error", speed_factor=1.07, true_speed_m_s=25.7), False, "2 % apart > 1 %"),
    ("speed_error", _fit("speed_error", speed_factor=1.004, true_speed_m_s=18.1), _fit("speed_error", speed_factor=0.997, true_speed_m_s=23.9), False, "either side of 1"),
]


@pytest.mark.parametrize("cause,a,b,expected,why", PAIRS, ids=[f"{p[0]}-{p[4]}" for p in PAIRS])
def test_agreement_of_two_fits(cause, a, b, expected, why):
    ok, reason = REGISTRY[cause].agree(a, b, RES)
    assert ok is expected, (why, reason)
    # symmetric: which data set is the calibration one does not matter
    assert REGISTRY[cause].agree(b, a, RES)[0] is expected, (why, reason)
    assert reason, "the agreement test states its values and tolerance"


def test_every_cause_declares_its_agreement_test():
    """Every catalogue cause has its own ``agree`` (the base class refuses) and covers both
    outcomes above."""
    for c in CAUSES:
        assert type(REGISTRY[c]).agree is not Cause.agree, c
        assert {p[3] for p in PAIRS if p[0] == c} == {True, False}, c


def test_tolerances_follow_their_stated_resolution():
    # a flat's impact level in a 4 ms window, ~7 degrees of freedom: 1-sigma 4.34·√(2/7) dB in
    # power; the amplitude, ∝ length, to 10^(σ/20)
    assert FLAT_LENGTH_RATIO == pytest.approx(10 ** (4.343 * math.sqrt(2 / 7) / 20), rel=0.01)
    # half a 1/6-octave band
    assert HALF_BAND ** 12 == pytest.approx(2.0)
    # half the step of the gap's 13-point log grid over 0.05-4 mm
    step = (math.log(4e-3) - math.log(5e-5)) / 12
    assert math.log(GAP_RATIO) == pytest.approx(step / 2)
    assert JOINT_TOL_M == 0.12


def test_corrugation_tolerance_is_the_record_resolution_when_coarser():
    """A record of T seconds resolves the passing frequency to 1/T: two fits of a 0.06 m
    wavelength at 18 m/s (300 Hz) on 0.5 s windows may differ by 2/(300·0.5) = 1.3 %, on 4 s
    by the scan's 0.5 % only."""
    a, b = _corr(0.0600), _corr(0.0605)     # 0.83 % apart
    short = Resolution(duration_s=0.5, speeds_m_s=(18.0, 18.0), fs=2048.0)
    assert REGISTRY["corrugation"].agree(a, b, short)[0]
    assert not REGISTRY["corrugation"].agree(a, b, RES)[0]
    assert 2 / (300 * 4.0) < CORRUGATION_SCAN_REL < 2 / (300 * 0.5)


#: Causes whose agreement is no claim basis, from what their fits do on data WITHOUT them
#: (world 2 tuning, benchmarks/calibrate_claims.py --agreement): stiffness and damping fit
#: 0.40–0.86 and 1.4–1.9 on every nominal case, alike on both data sets (t-hanging_sleeper-0:
#: damping 1.51 and 1.42, agreeing); the void's spurious gaps agree (t-drift-0: 0.50 and
#: 0.44 mm) while a present void's do not (t-hanging_sleeper-0: 0.91 and 0.62 mm); the
#: resonance's fits on nominal track find one frequency, 430-457 Hz, on both data sets
#: (t-none-0: 450.8 and 456.8 Hz).
NO_AGREEMENT_CLAIMS = {"foundation_stiffness", "layer_damping", "hanging_sleeper", "unmodelled_resonance"}


def test_causes_whose_spurious_fits_agree_are_not_claimed_on_agreement():
    assert {c for c in CAUSES if not REGISTRY[c].agreement_claims} == NO_AGREEMENT_CLAIMS
    for c in NO_AGREEMENT_CLAIMS:
        assert "not claimed on agreement" in REGISTRY[c].agreement_note, c


# --------------------------------------------------------------------------- world 1 (slow)
sys.path.insert(0, str(Path(__file__).parent))


def _diagnose_world1(hidden, causes=None, seed=0, min_gain=None):
    import truth_world as tw

    from solvers.diagnosis import diagnose
    scn, passages = tw.make_passages(hidden, speeds=(18.0, 24.0), seed=seed)
    opts = {"max_causes": 1, **({"causes": causes} if causes else {}), **({"min_gain_pct": min_gain} if min_gain else {})}
    return diagnose(scn, passages, options=opts)


#: Gain thresholds above the gains measured in world 1 on this code (flat 38.4 %, corrugation
#: 51.5 %) that keep those gains above half the threshold (core.AGREEMENT_MIN_GAIN_FRACTION):
#: the gain basis cannot claim, the agreement basis may.
RAISED_PCT = {"wheel_flat": 60.0, "corrugation": 80.0}


@pytest.mark.slow
@pytest.mark.parametrize("cause", ["wheel_flat", "corrugation"])
def test_a_cause_below_its_gain_threshold_is_claimed_on_agreement(cause):
    """World 1's flat and corrugation (test_diagnosis.py's draws, seed PARAM_SEED) with their
    gain threshold raised above their validated gain (RAISED_PCT): the cause fitted
    independently on the second passage (24 m/s) agrees with the first passage's fit (18 m/s),
    and it is claimed on that basis, the verdict saying so. Measured on this code: flat axle 3
    both, lengths 45.7 and 43.2 mm (truth 59 mm: the length's model-form bias, the same on
    both); corrugation 50.48 and 50.41 mm (truth 50.50 mm), 0.14 % apart (tolerance 0.52 %)."""
    from test_diagnosis import PARAM_SEED, TOL, _truth_params, _within, draw

    from solvers.diagnosis.core import AGREEMENT_MIN_GAIN_FRACTION
    hidden = draw(cause, np.random.default_rng([PARAM_SEED, CAUSES.index(cause)]))
    res = _diagnose_world1(hidden, causes=[cause], min_gain={cause: RAISED_PCT[cause]})
    row = res.info["rounds"][0][0]
    assert AGREEMENT_MIN_GAIN_FRACTION * row["min_gain_pct"] <= row["gain_pct"] < row["min_gain_pct"], row["gain_pct"]
    assert row["agreement"] is True and row["validation_fit_significant"], row["agreement_reason"]
    assert row["claimed"] and row["claim_basis"] == "agreement", row
    assert res.info["causes"] == [cause], res.info["summary"]
    assert "agreement of two independent fits" in res.info["summary"]
    truth = _truth_params(cause, hidden)
    for P in (row["parameters"], row["validation_fit_parameters"]):
        for k, tol in TOL[cause].items():
            if k in P:
                assert _within(P[k], truth[k], tol), (k, P[k], truth[k], tol)


@pytest.mark.slow
@pytest.mark.xdist_group("diagnosis-control")     # test_diagnosis.CONTROL_GROUP: the run is shared
def test_the_nominal_track_claims_nothing_on_agreement():
    """The control (world 1, nominal track, seed 1), every candidate fitted with the
    catalogue's thresholds: the candidates whose effect test passed with a positive gain below
    the threshold are refitted on the second passage, and none is claimed, on either basis
    (measured: the corrugation, the only one tested, 180 and 26 mm). The run is
    test_control_reports_none's (test_diagnosis.control_run: the same input and options as
    ``_diagnose_world1(Hidden(), seed=1)``), diagnosed once for both."""
    from test_diagnosis import control_run
    res = control_run()
    rows = res.info["rounds"][0]
    assert not [r["cause"] for r in rows if r["claimed"]], [(r["cause"], r["claim_basis"], r["agreement_reason"]) for r in rows]
    assert res.info["causes"] == ["none"]
    assert any(r["agreement"] is not None for r in rows), "no candidate was tested: the control tests nothing"
    for r in rows:
        assert r["claim_basis"] is None
        if r["cause"] in NO_AGREEMENT_CLAIMS and r["agreement"]:
            assert "not claimed on agreement" in r["agreement_reason"]


# --------------------------------------------------------------------------- the second fit's cost
def _rule_row(monkeypatch, cause, params, opt):
    """``core._evaluate_fit`` of ``cause`` with its fit, the misfits and the effect test stubbed
    (a validated gain of 5 %: positive, below every threshold, above half of the 5 % ones…
    irrelevant here) — only the claim rule's branching runs. Returns (row, the causes whose
    second fit ran)."""
    from solvers.diagnosis.model import Extension
    from tests.diagnosis.stubbed_claim import evaluate_stubbed

    ext = Extension(ballast_factor=0.7)
    monkeypatch.setattr(type(REGISTRY[cause]), "significant", lambda self, *a, **k: (True, "stub"))
    return evaluate_stubbed(monkeypatch, cause, ext, params, lambda ctx, e, k: 0.95 if e == ext else 1.0, opt)


def test_a_cause_that_may_not_claim_on_agreement_skips_its_second_fit(monkeypatch):
    """The second fit costs 19–56 s per case (world 2); for a cause whose agreement is no claim
    basis (stiffness, damping, void, resonance) it cannot change the claim, so it runs only when
    the calibration asks (options.agreement_all_causes). A cause that may claim on agreement
    gets it by default."""
    from solvers.diagnosis import DiagnosisOptions
    P = {"ballast_stiffness_factor": 0.7}
    row, ran = _rule_row(monkeypatch, "foundation_stiffness", P, DiagnosisOptions())
    assert 0 < row["gain_pct"] < row["min_gain_pct"] and not row["claimed"]
    assert ran == [] and row["agreement"] is None
    assert row["agreement_reason"].startswith("not tested: not claimed on agreement"), row["agreement_reason"]
    row, ran = _rule_row(monkeypatch, "foundation_stiffness", P, DiagnosisOptions(agreement_all_causes=True))
    assert ran == ["foundation_stiffness"] and row["agreement"] is False
    row, ran = _rule_row(monkeypatch, "speed_error", {"speed_factor": 1.1, "true_speed_m_s": 22.0},
                         DiagnosisOptions(min_gain_pct={"speed_error": 50.0}))
    assert ran == ["speed_error"], row["agreement_reason"]
