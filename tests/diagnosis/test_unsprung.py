"""The unsprung-mass nuisance of the surrogate (Extension.unsprung_factor, solvers/diagnosis/nuisance.py).

Physics checked: the wheel–track (P2) resonance is the series resonance of the unsprung mass on
the contact spring and the track, where Re(α_W + α_R + 1/k_c) = 0 (α_W = −1/(ω² m1) for a wheel
well above its primary suspension). For a mass on a massless spring f_P2 ∝ m1^(−1/2); the track's
own moving mass only adds to m1, so a factor u on m1 moves f_P2 by a ratio between u^(−1/2) and 1.
Well above P2 the wheel's receptance is small against the track's, so the contact force per
roughness — and every response — hardly depends on m1 (this is what lets a ballast factor rest on
the track resonance once the mass is fitted; docs/diagnosis.md, "Unsprung mass").
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import truth_world as tw  # noqa: E402

from solvers.diagnosis import model as M  # noqa: E402
from solvers.diagnosis.nuisance import UNSPRUNG_BOUNDS  # noqa: E402


@pytest.fixture(scope="module", params=["euler", "timoshenko"])
def p(request):
    return M.params_from(tw.nominal_scenario(), request.param)


def _p2_and_force(p, u, f):
    om = 2 * np.pi * f
    alpha, _, _ = M.track_terms(p, om, M.Extension())
    s = M.wheel_receptance(p, om, u) + alpha + 1.0 / p.k_c
    re = np.real(s)
    i = int(np.flatnonzero(np.diff(np.sign(re)) != 0)[0])
    f_p2 = f[i] - re[i] * (f[i + 1] - f[i]) / (re[i + 1] - re[i])
    return f_p2, np.abs(1.0 / s)


@pytest.mark.parametrize("u", UNSPRUNG_BOUNDS)
def test_unsprung_mass_moves_p2_and_little_above_it(p, u):
    f = np.linspace(10.0, 1600.0, 30000)
    f1, K1 = _p2_and_force(p, 1.0, f)
    fu, Ku = _p2_and_force(p, u, f)
    r = fu / f1
    lo, hi = sorted((u ** -0.5, 1.0))
    assert lo < r < hi
    # the track's moving mass is small against the wheel's (world 1: 600 kg): most of the
    # mass-on-spring shift (measured 90-97 %)
    assert abs(r - 1) > 0.8 * abs(u ** -0.5 - 1)
    d = 20 * np.log10(Ku / K1)
    assert np.max(np.abs(d[f < 1.5 * f1])) > 3.0          # P2 region: several dB
    assert np.max(np.abs(d[f > 2.0 * f1])) < 0.5          # above it: little (measured 0.34-0.40 dB)


def test_the_forward_model_keeps_the_mass_apart_in_its_caches(p):
    """A run with another unsprung mass is another response (the geometry and base caches are
    keyed on it), the default is the scenario's car, and merging keeps the factor."""
    fw = M.Forward(p, M.Passage(fs=4096.0, n=3000, t0=0.0, speed=20.0, t_first=0.3))
    a0 = fw.run(M.Extension())
    a1 = fw.run(M.Extension(unsprung_factor=1.25))
    a0b = fw.run(M.Extension(unsprung_factor=1.0))
    assert np.array_equal(a0, a0b)
    assert np.max(np.abs(a1 - a0)) > 1e-3 * np.max(np.abs(a0))
    e = M.Extension(unsprung_factor=1.1).merged(M.Extension(ballast_factor=0.7))
    assert e.unsprung_factor == 1.1 and e.ballast_factor == 0.7
    assert M.Extension(unsprung_factor=1.1).merged(M.Extension(unsprung_factor=0.9)).unsprung_factor == 0.9
