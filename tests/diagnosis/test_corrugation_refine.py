"""The corrugation's wavelength scan on the time record (causes/corrugation._refine_corrugation)
must sample the residual's valleys finer than they are wide: a line's valley is ~1/(f_c·T) wide,
and a scan coarser than that picks among nearly equal valleys by where its grid falls.

The valleys below are world 2 TUNING case t-corrugation-1's validation passage (20.38 m/s,
T = 3.22 s; 2026-12-18, helper i10r, a 0.06 mm scan of ``_corr_lstsq``): the band-level fit ends
at 67.50 mm; the time residual (1.01625e6 off the lines) has valleys at 67.96 mm (drop 0.7990 %,
the truth's 68.03 mm), 65.44 mm (0.7918 %) and 65.14 mm (0.7448 %). The former 0.5 % scan
returned 65.44 mm (311.4 Hz, where the data have no line)."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from solvers.diagnosis.causes import corrugation as C

R0 = 1.01625e6
VALLEYS = ((0.06796, 0.007990), (0.06544, 0.007918), (0.06514, 0.007448))   # (λ [m], relative drop)


def _residual(lam, width):
    """Gaussian valleys, each `width` (relative, 1 σ) wide, on a flat residual."""
    return R0 * (1 - sum(d * math.exp(-0.5 * ((lam / l - 1) / width) ** 2) for l, d in VALLEYS))


def _ctx(v=20.38, fs=4096.0, T=3.2156):
    rec = SimpleNamespace(fs=fs)
    return SimpleNamespace(speed=v, i0=0, i1=int(round(T * fs)), recs=[rec])


@pytest.fixture
def synthetic(monkeypatch):
    width = {"w": 0.5 / (300.0 * 3.2156)}   # half the Rayleigh resolution at 300 Hz (0.05 %)
    monkeypatch.setattr(C, "_corr_lstsq", lambda ctx, base, lam, a: (_residual(lam, width["w"]), a, 0.0))
    monkeypatch.setattr(C, "energy_matched_amplitude", lambda ctx, base, make, a: a)
    return width


def test_refine_finds_the_deepest_narrow_valley(synthetic):
    lam, a, ph = C._refine_corrugation(_ctx(), None, 0.06750, 3e-6)
    assert lam == pytest.approx(0.06796, rel=2e-4)


def test_refine_offsets_resolve_the_record():
    """Steps of half 1/(f_c·T), never above the former 0.5 %, over ±6 % (half a 1/6-octave band)."""
    o = C.refine_offsets(300.0, 3.2)
    step = np.diff(o)
    assert np.allclose(step, 0.5 / (300.0 * 3.2))
    assert o[0] <= -C.CORRUGATION_REFINE_HALF and o[-1] >= C.CORRUGATION_REFINE_HALF
    assert o[0] > -C.CORRUGATION_REFINE_HALF - step[0]
    # a short record at a low frequency resolves less than 0.5 %: the step stays at 0.5 %
    assert np.allclose(np.diff(C.refine_offsets(50.0, 1.0)), C.CORRUGATION_SCAN_REL)
    assert np.allclose(np.diff(C.refine_offsets(0.0, 0.0)), C.CORRUGATION_SCAN_REL)
