"""The corrugation's line search at high speed (causes/corrugation.strongest_line, Corrugation.fit).

Near the top of the compared band a 1/6-octave band is ~100 Hz wide and the roughness response
fills it: the band levels cannot place a corrugation's line there, and their least-squares
optimum may lie far from it (world 2 seen case z-corrugation-2, 32.7 m/s: 144 mm against the
truth's 44.3 mm, whose line stood +28.8 dB out of the rail channel; docs/diagnosis_world2.md,
helper i13h). The fit therefore also scans the time record around the record's own strongest
line and keeps the scan with the lower time residual.

Synthetic records as in test_corrugation_lines.py: white noise plus sinusoids.
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from solvers.diagnosis.causes import corrugation as C
from solvers.diagnosis.model import Extension

FS = 4096.0
T = 2.5
S = 0.65
BANDS = (np.array([30.0]), np.array([960.0]))
TRACK = dict(s=S, EI=4.6851e6, m_r=56.0, k_p=90e6, k_b=85e6, m_s=149.0)
V = 32.67
LAM = 0.04432                 # 737 Hz at 32.67 m/s, not at a sleeper-passing harmonic


def _ctx(v=V, lines=(), fixed=(), amp=0.5, seed=0):
    rng = np.random.default_rng(seed)
    n = int(T * FS)
    t = np.arange(n) / FS
    y = rng.standard_normal(n)
    for lam in lines:
        y = y + amp * np.sin(2 * math.pi * (v / lam) * t + 0.3)
    for f in fixed:
        y = y + amp * np.sin(2 * math.pi * f * t + 1.1)
    mk = lambda loc, x: SimpleNamespace(fs=FS, meas_bp=x, bands=BANDS, cache={},  # noqa: E731
                                        fw=SimpleNamespace(pa=SimpleNamespace(location=loc), p=SimpleNamespace(**TRACK)))
    return SimpleNamespace(recs=[mk("sleeper", rng.standard_normal(n)), mk("rail", y)], i0=0, i1=n, speed=float(v))


def test_strongest_line_finds_the_line_near_the_band_top():
    lam, pr = C.strongest_line(_ctx(lines=[LAM]), 0.034, 0.3)
    assert lam == pytest.approx(LAM, rel=C.line_tolerance(V / LAM, T))
    assert pr > 20.0


def test_strongest_line_leaves_the_sleeper_passing_lines_out():
    """A line at n·v/s (here n = 10) is the sleepers', not a corrugation's: not picked."""
    f10 = 10 * V / S
    lam, pr = C.strongest_line(_ctx(fixed=[f10], amp=2.0), 0.034, 0.3)
    assert abs(V / lam - f10) > 2.0


def test_fit_scans_around_the_strongest_line(monkeypatch):
    """The band levels' optimum at 144 mm, the time residual's valley at the line (44.32 mm):
    the fit ends at the line (before: 144 mm ± 6 %, the band levels' valley only)."""
    lam_band = 0.144
    monkeypatch.setattr(C, "misfit", lambda ctx, ext, kind: 1.0 + (ext.corrugation[0][0] / lam_band - 1) ** 2 if ext.corrugation else 2.0)
    monkeypatch.setattr(C, "misfit_vectors", lambda ctx, ext, kind: np.array([ext.corrugation[0][0] / lam_band - 1, 1e-3]))
    width = 0.5 / ((V / LAM) * T)

    def lstsq(ctx, base, lam, a):
        # a flat residual with a shallow valley at the band-level optimum and a deeper one at the line
        r = 1.0 - 0.002 * math.exp(-0.5 * ((lam / lam_band - 1) / 0.01) ** 2) - 0.008 * math.exp(-0.5 * ((lam / LAM - 1) / width) ** 2)
        return r, a, 0.0
    monkeypatch.setattr(C, "_corr_lstsq", lstsq)
    monkeypatch.setattr(C, "energy_matched_amplitude", lambda ctx, base, make, a: a)
    fit = C.CAUSE.fit(_ctx(lines=[LAM]), Extension(), {"corrugation": {"peak_frequency_hz": [V / lam_band]}})
    assert fit.parameters["wavelength_m"] == pytest.approx(LAM, rel=2 * width)


def test_fit_keeps_the_band_level_scan_where_it_is_deeper(monkeypatch):
    """Where the time residual is lower around the band levels' optimum, that scan is kept."""
    lam_band = 0.144
    monkeypatch.setattr(C, "misfit", lambda ctx, ext, kind: 1.0 + (ext.corrugation[0][0] / lam_band - 1) ** 2 if ext.corrugation else 2.0)
    monkeypatch.setattr(C, "misfit_vectors", lambda ctx, ext, kind: np.array([ext.corrugation[0][0] / lam_band - 1, 1e-3]))
    monkeypatch.setattr(C, "_corr_lstsq", lambda ctx, base, lam, a: (1.0 - 0.01 * math.exp(-0.5 * ((lam / lam_band - 1) / 0.01) ** 2), a, 0.0))
    monkeypatch.setattr(C, "energy_matched_amplitude", lambda ctx, base, make, a: a)
    fit = C.CAUSE.fit(_ctx(lines=[LAM]), Extension(), {"corrugation": {"peak_frequency_hz": [V / lam_band]}})
    assert fit.parameters["wavelength_m"] == pytest.approx(lam_band, rel=0.01)


def _wide_ctx(v, lam, amp=0.5, seed=0, chain_hz=0.4 * FS):
    """A data set whose rail record carries a line at v/λ; ``meas`` is the whole record (the
    chain passes it up to ``chain_hz``), ``meas_bp`` the same low-passed at the band's top as the
    diagnosis' 4th-order band-pass does."""
    from scipy import signal
    c = _ctx(v, lines=[lam], amp=amp, seed=seed)
    rail = c.recs[1]
    rail.meas = rail.meas_bp.copy()
    sos = signal.butter(4, [30.0, 1000.0], "bandpass", fs=FS, output="sos")
    rail.meas_bp = signal.sosfiltfilt(sos, rail.meas)
    rail.chain_hz = chain_hz
    c.recs[0].chain_hz = chain_hz
    return c


def test_a_line_above_the_compared_band_is_measured_up_to_the_chain():
    """A validation line above the 960 Hz band top (as a-corrugation-2's, 968.6 Hz; here 33.7 mm,
    979 Hz, off the sleeper-passing harmonics): measured in the record the chain passes
    (0.4 fs = 1638 Hz); before, outside the band (no prominence)."""
    lam = 0.0337
    val = _wide_ctx(32.99, lam, seed=3)
    pl = C.passage_line(val, lam)
    assert pl["in_band"] and pl["above_compared_band"]
    assert pl["prominence_db"] > C.LINE_MIN_PROMINENCE_DB
    # no chain corner stated: as before, out of the band
    val.recs[1].chain_hz = None
    val.recs[1].cache.clear()
    assert C.passage_line(val, lam)["prominence_db"] is None


def test_line_top_leaves_the_chain_corner_a_third_of_an_octave():
    rec = SimpleNamespace(bands=BANDS, chain_hz=1638.4)
    assert C.line_top_hz(rec) == pytest.approx(1638.4 * 2 ** (-1 / 3) / 1.1)
    assert C.line_top_hz(SimpleNamespace(bands=BANDS, chain_hz=None)) == 960.0
    # a chain corner below the band's top never narrows the band
    assert C.line_top_hz(SimpleNamespace(bands=BANDS, chain_hz=900.0)) == 960.0


def test_near_the_band_top_the_effect_test_asks_for_the_line():
    """A passing frequency within a third of an octave of the band's top (here 874 Hz > 762 Hz):
    an effect where this data set's line stands out (before: refused at any prominence)."""
    lam = 0.0337
    fit = SimpleNamespace(parameters={"wavelength_m": lam, "frequency_at_speed_hz": 29.46 / lam})
    with_line = _wide_ctx(29.46, lam, seed=5)
    ok, why = C.CAUSE.significant(fit, None, None, BANDS, with_line)
    assert ok, why
    without = _wide_ctx(29.46, lam, amp=0.0, seed=6)
    ok, why = C.CAUSE.significant(fit, None, None, BANDS, without)
    assert not ok, why


def test_a_fit_on_the_doppler_image_is_claimed_at_its_source():
    """Both passages carry only the corrugation's radiated images (none at v/λ), the fit locked
    onto the calibration passage's image behind (λ·(1 + v/c)): the line evidence at the fitted
    wavelength fails on the other passage, at the source wavelength it passes (before: refused)."""
    from solvers.diagnosis.causes.base import Fit
    lam0 = 0.0563
    p = SimpleNamespace(**TRACK)

    def ctx(v, seed):
        rng = np.random.default_rng(seed)
        n = int(T * FS)
        t = np.arange(n) / FS
        y = rng.standard_normal(n)
        for fd in C.doppler_lines(p, v / lam0, v)[1:]:
            y = y + 0.5 * np.sin(2 * math.pi * fd * t + 0.7)
        mk = lambda loc, x: SimpleNamespace(fs=FS, meas_bp=x, bands=(np.array([20.0]), np.array([1500.0])), cache={},  # noqa: E731
                                            fw=SimpleNamespace(pa=SimpleNamespace(location=loc), p=p))
        return SimpleNamespace(recs=[mk("sleeper", rng.standard_normal(n)), mk("rail", y)], i0=0, i1=n, speed=float(v))
    cal, val = ctx(18.0, 11), ctx(30.0, 12)
    f_img = C.doppler_lines(p, 18.0 / lam0, 18.0)[2]          # the image behind, f0/(1 + v/c)
    lam_fit = 18.0 / f_img
    assert C.line_evidence(lam_fit, cal, val)["passed"] is False
    assert any(abs(l0 / lam0 - 1) < 1e-3 for l0 in C.image_sources(p, lam_fit, 18.0))
    fit = Fit("corrugation", Extension(corrugation=((lam_fit, 1e-5, 0.0),)),
              {"wavelength_m": lam_fit, "amplitude_m": 1e-5, "frequency_at_speed_hz": f_img})
    e = C.CAUSE.evidence_claim(fit, cal, val, Extension(), Extension())
    assert e["passed"], e["test"]
    assert abs(e["wavelength_m"] / lam0 - 1) < 1e-3 and e["image_of_fit_m"] == lam_fit
