"""The corrugation's claim basis on its own line (causes/corrugation.line_evidence,
Corrugation.evidence_claim): a line at v/λ standing out of the rail channel's spectrum on BOTH
passages at ONE wavelength, not at a sleeper-passing harmonic n·v/s, moving with the speed.

Synthetic records: white noise (the "rest of the spectrum") with or without a sinusoid. The
levels are chosen against LINE_MIN_PROMINENCE_DB: a sinusoid of amplitude A in white noise of
variance σ² over N samples gives, in a Hann periodogram, a line (A/2)²·(Σw)² over the noise's
σ²·Σw² per bin, i.e. a ratio A²·N·(3/8)/(4σ²)·… — the tests use lines 30 dB and more above the
median (world 2's right corrugation lines: +26.7 … +33.3 dB, docs/diagnosis_world2.md) and
≤ 10 dB (the absent cases' fits).
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from solvers.diagnosis.causes import corrugation as C
from solvers.diagnosis.causes.base import Fit
from solvers.diagnosis.model import Extension

FS = 4096.0
T = 3.5
S = 0.65                      # world 2's sleeper spacing (nominal.json)
BANDS = (np.array([20.0]), np.array([1500.0]))
#: world 2's nominal track as the surrogate reads it (params_from(nominal.json): EI [N·m²],
#: m_r [kg/m], pad and ballast stiffness per seat [N/m], half sleeper mass [kg], spacing [m])
TRACK = dict(s=S, EI=4.6851e6, m_r=56.0, k_p=90e6, k_b=85e6, m_s=149.0)


def _ctx(v, lines=(), seed=0, location="rail", amp=1.0, fixed=(), doppler_only=()):
    """A data set at reported speed v [m/s]: white noise of unit variance plus sinusoids at
    v/λ for each λ in ``lines`` and at each fixed frequency in ``fixed`` [Hz], of amplitude ``amp``."""
    rng = np.random.default_rng(seed)
    n = int(T * FS)
    t = np.arange(n) / FS
    y = rng.standard_normal(n)
    for lam in lines:
        y = y + amp * np.sin(2 * math.pi * (v / lam) * t + 0.3)
    for lam in doppler_only:        # the line's radiated images only, none at v/λ itself
        for fd in C.doppler_lines(SimpleNamespace(**TRACK), v / lam, v)[1:]:
            y = y + amp * np.sin(2 * math.pi * fd * t + 0.7)
    for f in fixed:
        y = y + amp * np.sin(2 * math.pi * f * t + 1.1)
    other = SimpleNamespace(fs=FS, meas_bp=rng.standard_normal(n), bands=BANDS, cache={},
                            fw=SimpleNamespace(pa=SimpleNamespace(location="sleeper"), p=SimpleNamespace(**TRACK)))
    rec = SimpleNamespace(fs=FS, meas_bp=y, bands=BANDS, cache={},
                          fw=SimpleNamespace(pa=SimpleNamespace(location=location), p=SimpleNamespace(**TRACK)))
    return SimpleNamespace(recs=[other, rec], i0=0, i1=n, speed=float(v))


LAM = 0.0563                  # 0.0563 m: between s/12 (54.17 mm) and s/11 (59.09 mm)


def test_a_line_on_both_passages_at_one_wavelength_passes():
    cal, val = _ctx(18.0, [LAM], 1, amp=0.5), _ctx(21.0, [LAM], 2, amp=0.5)
    e = C.line_evidence(LAM, cal, val)
    assert e["passed"], e["test"]
    assert e["weaker_prominence_db"] >= C.LINE_MIN_PROMINENCE_DB
    # read on the rail channel, not on the (pure-noise) sleeper channel
    assert all(p["channel"] == "rail" for p in e["passages"])
    # the lines' own wavelengths agree with the fitted one within the line tolerance
    for p in e["passages"]:
        assert abs(p["peak_wavelength_m"] / LAM - 1) <= C.line_tolerance(p["f_hz"], p["duration_s"])


def test_noise_alone_fails():
    e = C.line_evidence(LAM, _ctx(18.0, seed=3), _ctx(21.0, seed=4))
    assert not e["passed"]
    # white noise: the largest of a few bins over the median of a hundred, far below the threshold
    assert e["weaker_prominence_db"] < 12.0


def test_a_line_on_one_passage_only_fails():
    """A line on the calibration passage alone (the t-corrugation-1 validation fit's case, a line
    in one record and not the other): the weaker passage decides."""
    e = C.line_evidence(LAM, _ctx(18.0, [LAM], 5, amp=0.5), _ctx(21.0, seed=6))
    assert not e["passed"]
    assert e["passages"][0]["prominence_db"] >= C.LINE_MIN_PROMINENCE_DB > e["weaker_prominence_db"]


def test_a_line_at_another_wavelength_on_the_second_passage_fails():
    """Two lines, each passage's at another λ (3 % apart: beyond the tolerance): not one corrugation."""
    e = C.line_evidence(LAM, _ctx(18.0, [LAM], 7, amp=0.5), _ctx(21.0, [LAM * 1.03], 8, amp=0.5))
    assert not e["passed"]


def test_a_fixed_line_is_no_corrugation():
    """A resonance-like line at one frequency on both passages: at the λ that puts it on the
    calibration passage's v/λ, the validation passage's v/λ lies elsewhere."""
    f0 = 18.0 / LAM
    e = C.line_evidence(LAM, _ctx(18.0, fixed=[f0], seed=9, amp=0.5), _ctx(21.0, fixed=[f0], seed=10, amp=0.5))
    assert not e["passed"]


def test_equal_speeds_cannot_show_the_motion():
    """Two data sets at one speed (a single passage's halves): a fixed line looks the same, refused."""
    e = C.line_evidence(LAM, _ctx(18.0, [LAM], 11, amp=0.5), _ctx(18.0, [LAM], 12, amp=0.5))
    assert not e["moves"] and not e["passed"]
    assert "do not move" in e["test"]


def test_a_sleeper_passing_harmonic_is_refused():
    """A line at λ = s/12 on both passages is what the sleepers make: refused however prominent."""
    lam = S / 12
    e = C.line_evidence(lam, _ctx(18.0, [lam], 13, amp=0.5), _ctx(21.0, [lam], 14, amp=0.5))
    assert e["weaker_prominence_db"] >= C.LINE_MIN_PROMINENCE_DB
    assert not e["passed"]
    assert "sleeper-passing harmonic n = 12" in e["test"]


def test_the_scan_finds_the_line_and_bounds_the_null():
    cal, val = _ctx(18.0, [LAM], 15, amp=0.5), _ctx(21.0, [LAM], 16, amp=0.5)
    sc = C.line_scan(cal, val, 0.03, 0.3)
    assert sc["wavelength_m"] == pytest.approx(LAM, rel=C.CORRUGATION_SCAN_REL)
    n0 = C.line_scan(_ctx(18.0, seed=17), _ctx(21.0, seed=18), 0.03, 0.3)
    # over ~900 wavelengths the best weaker-passage prominence of pure noise stays below the threshold
    assert n0["weaker_prominence_db"] < C.LINE_MIN_PROMINENCE_DB


def test_evidence_claim_is_the_line_basis():
    """Corrugation.evidence_claim (None before 2026-12-18, helper i11c: the cause had no claim
    basis but its gain and the agreement) reads the line at the calibration fit's wavelength."""
    fit = Fit("corrugation", Extension(corrugation=((LAM, 2e-5, 0.0),)),
              {"wavelength_m": LAM, "amplitude_m": 2e-5, "frequency_at_speed_hz": 18.0 / LAM})
    cal, val = _ctx(18.0, [LAM], 19, amp=0.5), _ctx(21.0, [LAM], 20, amp=0.5)
    ec = C.CAUSE.evidence_claim(fit, cal, val, Extension(), Extension(), 3.0)
    assert ec is not None and ec["passed"] and ec["basis"] == "line"
    assert "line at v/λ" in ec["test"] and "dB" in ec["test"]
    ec0 = C.CAUSE.evidence_claim(fit, _ctx(18.0, seed=21), _ctx(21.0, seed=22), Extension(), Extension(), 3.0)
    assert ec0 is not None and not ec0["passed"]


def test_the_doppler_images_count():
    """World 2 (h-corrugation-4, truth 41.27 mm, 32.0 / 39.1 m/s): +7.4 / +11.3 dB at v/λ, but
    +26.2 / +30.2 dB at v/λ/(1 ± v/c), the waves the wheel radiates ahead and behind. A line
    seen only at its Doppler images on both passages is the corrugation's."""
    p = SimpleNamespace(**TRACK)
    c = C.bending_phase_speed(p, 320.0)
    assert 1000.0 < c < 1150.0          # 1068 m/s at 320 Hz on world 2's track (984 at 400 Hz)
    assert C.bending_phase_speed(p, 250.0) is None      # in the support's stop band: no wave
    fs = C.doppler_lines(p, 320.0, 18.0)
    assert fs[1] > 320.0 > fs[2] and fs[1] / 320.0 - 1 == pytest.approx(18.0 / (c - 18.0), rel=1e-9)
    cal, val = _ctx(18.0, seed=23, amp=0.5, doppler_only=[LAM]), _ctx(21.0, seed=24, amp=0.5, doppler_only=[LAM])
    e = C.line_evidence(LAM, cal, val)
    assert all(q["prominence_line_db"] < C.LINE_MIN_PROMINENCE_DB for q in e["passages"])
    assert e["passed"] == C.LINE_DOPPLER
