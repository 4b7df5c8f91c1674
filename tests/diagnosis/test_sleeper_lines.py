"""The instruments behind docs/diagnosis_world2.md's "Corrugation against the sleeper-passing
lines": a wavelength's nearest sleeper-passing harmonic s/n and its offset
(benchmarks/claim_repeat.harmonic_offset), and the line prominence of benchmarks/sleeper_lines.py
(a sinusoid in noise is a line, noise alone is not)."""
from __future__ import annotations

import numpy as np
import pytest

from benchmarks.claim_repeat import _pitch, harmonic_offset
from benchmarks.sleeper_lines import _line, _spec
from solvers.diagnosis.causes.corrugation import CORRUGATION_SCAN_REL


def test_harmonic_offset_of_t_none_0():
    """t-none-0's calibration fit (92.18 mm at 5.69 m/s, 8.96 s) against s = 0.65 m: the 7th
    harmonic (92.86 mm), 0.73 % below it; the fit resolves 1/(f_c T) = 0.18 %, floored at the
    fine scan's 0.5 %; harmonics are 1/7 apart there, so ±0.5 % covers 7 % of wavelengths."""
    n, off, res, chance = harmonic_offset(0.09218, 0.65, 5.69, 8.9576)
    assert n == 7
    assert off == pytest.approx(0.09218 / (0.65 / 7) - 1) and -0.0074 < off < -0.0072
    assert res == CORRUGATION_SCAN_REL
    assert chance == pytest.approx(2 * 0.005 * 7)
    # a short record at a low passing frequency: the Rayleigh limit, not the scan, sets it
    n, _, res, _ = harmonic_offset(0.325, 0.65, 5.0, 2.0)
    assert n == 2 and res == pytest.approx(1 / ((5.0 / 0.325) * 2.0))


@pytest.mark.parametrize("lam, pitch", [(0.030, "short"), (0.0799, "short"), (0.092, "neither"), (0.1684, "long"),
                                        (0.31, "neither")])
def test_pitch_ranges(lam, pitch):
    assert _pitch(lam) == pitch


def test_line_prominence_sinusoid_against_noise():
    fs, T = 4096.0, 4.0
    t = np.arange(int(fs * T)) / fs
    rng = np.random.default_rng(3)
    noise = rng.standard_normal(t.size)
    f0 = 7 * 10.0 / 0.65
    f, P = _spec(noise + 0.5 * np.sin(2 * np.pi * f0 * t), fs)
    lev, bg = _line(f, P, f0)
    assert 10 * np.log10(lev / bg) > 20.0
    f, P = _spec(noise, fs)
    lev, bg = _line(f, P, f0)
    assert 10 * np.log10(lev / bg) < 10.0
