"""The voided sleeper's claim evidence: the load contrast of the sleeper/rail transfer.

Synthetic records with a known transfer, no diagnosis run (fast). The sleeper channel is the
rail channel filtered by the seat's transfer: the supported one, K_p/(K_p + K_b − ω² m_s),
everywhere (a linear seat: the contrast must be ~0 dB), or the hanging one, K_p/(K_p − ω² m_s),
while no axle is near the sensor (a void: the contrast must be the two transfers' ratio in the
bands below the pad resonance, derived here independently of the implementation).
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from solvers.diagnosis.causes.base import Fit
from solvers.diagnosis.causes.hanging_sleeper import (CAUSE, HANGING_EXCESS_SHARE, LOADED_M, MIN_LOAD_CONTRAST_DB,
                                                      SOFTEST_SEAT_FACTOR, UNLOADED_M, contrast_evidence, load_contrast,
                                                      third_octave_bands)
from solvers.diagnosis.model import Extension

FS = 5000.0
K_P, C_P, K_B, C_B, M_S = 90e6, 16e3, 85e6, 27.5e3, 149.0     # world 2's nominal seat (per rail seat)
AXLES = np.array([0.0, 2.5, 15.0, 17.5, 21.0, 23.5, 36.0, 38.5])
V, T_FIRST, T0, N = 20.0, 1.0, 0.0, int(4.5 * FS)


def _transfer(w, supported, ballast=1.0):
    kp = K_P + 1j * w * C_P
    kb = ballast * K_B + 1j * w * C_B if supported else 0.0
    return kp / (kp + kb - w ** 2 * M_S)


def _filtered(x, supported, ballast=1.0):
    w = 2 * np.pi * np.fft.rfftfreq(x.size, 1 / FS)
    return np.fft.irfft(np.fft.rfft(x) * _transfer(w, supported, ballast), x.size)


def _passage(rail, sleeper, axles=AXLES):
    p = SimpleNamespace(axles=axles, k_p=K_P, c_p=C_P, k_b=K_B, c_b=C_B, m_s=M_S)
    rec = lambda loc, x: SimpleNamespace(fw=SimpleNamespace(p=p, pa=SimpleNamespace(t0=T0, n=N, location=loc)),  # noqa: E731
                                         meas=x, fs=FS)
    return p, [rec("sleeper", sleeper), rec("rail", rail)]


def _fit():
    return Fit("hanging_sleeper", Extension(hanging=(0, 5e-4, 1.0)), {"sleeper": 0, "gap_m": 5e-4})


def _rail_and_distance(seed):
    """White rail vibration, louder under the wheels (but never absent), and each sample's
    distance to the nearest axle [m]."""
    rng = np.random.default_rng(seed)
    t = T0 + np.arange(N) / FS
    dist = V * np.min(np.abs(t[:, None] - (T_FIRST + AXLES / V)[None, :]), axis=1)
    env = 1.0 + 4.0 * np.exp(-(dist / 1.5) ** 2)
    return env * rng.standard_normal(N), dist


def test_a_linear_seat_has_no_load_contrast():
    """The transfer of a supported seat does not depend on where the wheels are."""
    rail, _ = _rail_and_distance(1)
    p, recs = _passage(rail, _filtered(rail, True))
    lc = load_contrast([(recs, V, T_FIRST)], p)
    assert abs(lc["contrast_db"]) < 0.3, lc
    assert lc["contrast_db"] < MIN_LOAD_CONTRAST_DB
    # the transfer everywhere is the model's supported seat: no unloaded excess
    assert abs(lc["unloaded_excess_db"]) < 0.3, lc
    assert not CAUSE.significant(_fit(), None, {"hanging_sleeper": contrast_evidence(lc)})[0]


def test_a_voided_seat_shows_the_hanging_over_supported_transfer():
    """Gap open (no axle within the loaded distance): the hanging transfer; closed: the
    supported one. The contrast is the two transfers' band-power ratio (white rail)."""
    rail, dist = _rail_and_distance(2)
    closed = dist < 0.5 * (LOADED_M + UNLOADED_M)
    sleeper = np.where(closed, _filtered(rail, True), _filtered(rail, False))
    p, recs = _passage(rail, sleeper)
    lc = load_contrast([(recs, V, T_FIRST)], p)
    f_p = math.sqrt(K_P / M_S) / (2 * math.pi)
    assert lc["pad_resonance_hz"] == pytest.approx(f_p)
    expect = []
    for lo, hi in third_octave_bands(40.0, 0.8 * f_p):
        w = 2 * np.pi * np.linspace(lo, hi, 400)
        expect.append(10 * math.log10(np.mean(abs(_transfer(w, False)) ** 2) / np.mean(abs(_transfer(w, True)) ** 2)))
    assert len(expect) == 3                       # 50, 63 and 80 Hz below 0.8 × 124 Hz
    assert lc["contrast_db"] == pytest.approx(float(np.mean(expect)), abs=0.5), (lc, expect)
    assert lc["contrast_db"] > MIN_LOAD_CONTRAST_DB
    # unloaded, the sleeper hangs: its transfer stands the full hanging excess over the seat
    assert lc["hanging_excess_db"] == pytest.approx(float(np.mean(expect)), abs=0.01)
    assert lc["unloaded_excess_db"] == pytest.approx(lc["hanging_excess_db"], abs=0.5), lc
    ok, why = CAUSE.significant(_fit(), None, {"hanging_sleeper": contrast_evidence(lc)})
    assert ok, why


def test_a_uniformly_softer_seat_is_no_void():
    """A linear seat whose transfer is larger everywhere (a ballast at 0.3 of nominal under
    the sensor sleeper, softer than any world-2 draw with its scatter) has the unloaded excess
    but no load contrast, and its excess stays below a seat on the stiffness search's softest
    ballast (SOFTEST_SEAT_FACTOR): no claim."""
    rail, _ = _rail_and_distance(5)
    p, recs = _passage(rail, _filtered(rail, True, ballast=0.3))
    lc = load_contrast([(recs, V, T_FIRST)], p)
    assert lc["unloaded_excess_db"] >= HANGING_EXCESS_SHARE * lc["hanging_excess_db"]
    assert lc["unloaded_excess_db"] < lc["softest_seat_excess_db"]
    assert abs(lc["contrast_db"]) < 0.3
    ok, why = CAUSE.significant(_fit(), None, {"hanging_sleeper": contrast_evidence(lc)})
    assert not ok and "load contrast" in why and "a uniformly softer seat could explain it" in why


def test_a_sleeper_hanging_at_every_wheel_position_is_a_void():
    """A void whose gap does not close under the passing loads: the sleeper hangs from the rail
    at every wheel position (no load contrast, world 2's z-hanging_sleeper-0/-1), its unloaded
    transfer the full hanging excess, above what a linear seat on the softest ballast the
    stiffness search considers gives (derived here from the seat's transfer, independently of
    the implementation): claimed without the contrast."""
    rail, _ = _rail_and_distance(6)
    p, recs = _passage(rail, _filtered(rail, False))
    lc = load_contrast([(recs, V, T_FIRST)], p)
    assert abs(lc["contrast_db"]) < 0.3
    soft = []
    for lo, hi in third_octave_bands(40.0, 0.8 * math.sqrt(K_P / M_S) / (2 * math.pi)):
        w = 2 * np.pi * np.linspace(lo, hi, 400)
        soft.append(10 * math.log10(np.mean(abs(_transfer(w, True, SOFTEST_SEAT_FACTOR)) ** 2)
                                    / np.mean(abs(_transfer(w, True)) ** 2)))
    assert lc["softest_seat_excess_db"] == pytest.approx(float(np.mean(soft)), abs=0.05)
    assert 4.5 < lc["softest_seat_excess_db"] < lc["hanging_excess_db"] - 1.5      # 5.2 and 7.4 dB
    assert lc["unloaded_excess_db"] >= lc["softest_seat_excess_db"]
    ok, why = CAUSE.significant(_fit(), None, {"hanging_sleeper": contrast_evidence(lc)})
    assert ok and "the sleeper hangs" in why, why


def test_one_channel_gives_no_load_contrast_and_no_claim():
    rail, _ = _rail_and_distance(3)
    p, recs = _passage(rail, _filtered(rail, True))
    assert load_contrast([(recs[:1], V, T_FIRST)], p) is None
    ok, why = CAUSE.significant(_fit(), None, {"hanging_sleeper": {"load_contrast_db": None}})
    assert not ok and "sleeper and a rail channel" in why


@pytest.mark.parametrize("contrast, excess, claimed", [
    (MIN_LOAD_CONTRAST_DB + 0.5, 5.0, True), (MIN_LOAD_CONTRAST_DB - 0.4, 5.0, False),
    (MIN_LOAD_CONTRAST_DB + 0.5, 2.0, False), (-4.0, -3.0, False)])
def test_the_claim_test_reads_both_numbers(contrast, excess, claimed):
    ev = {"hanging_sleeper": {"load_contrast_db": contrast, "unloaded_excess_db": excess, "hanging_excess_db": 7.0}}
    ok, why = CAUSE.significant(_fit(), None, ev)
    assert ok is claimed and "load contrast" in why and "3.50 dB" in why


def test_bad_seat_parameters_are_refused():
    rail, _ = _rail_and_distance(4)
    p, recs = _passage(rail, rail)
    p.m_s = 0.0
    with pytest.raises(ValueError, match="sleeper mass"):
        load_contrast([(recs, V, T_FIRST)], p)


def test_the_closure_of_the_gap_gives_the_gap():
    """A synthetic void on the example scenario's track: the sleeper hangs (hanging transfer)
    while the voided seat's static deflection under the axles, Q Σ w_void(x_k), is below the
    gap, and is supported above it. closure_gap finds that deflection: the gap."""
    from pathlib import Path

    from solvers.config import Scenario
    from solvers.diagnosis.causes.hanging_sleeper import closure_gap
    from solvers.diagnosis.model import params_from, void_influence
    root = Path(__file__).resolve().parents[2]
    prm = params_from(Scenario.model_validate_json((root / "examples" / "diagnosis" / "nominal.json").read_text()))
    x, wv, _ = void_influence(prm)
    rng = np.random.default_rng(7)
    t = T0 + np.arange(N) / FS
    v = 8.0                                         # low speed: the band filters resolve the closure
    xs = v * (t[:, None] - (T_FIRST + AXLES / v)[None, :])
    uv = prm.Q * np.interp(xs, x, wv, left=0.0, right=0.0).sum(axis=1)
    gap = 0.5 * uv.max()
    rail = rng.standard_normal(N)
    w = 2 * np.pi * np.fft.rfftfreq(N, 1 / FS)
    kp, kb = prm.k_p + 1j * w * prm.c_p, prm.k_b + 1j * w * prm.c_b
    R = np.fft.rfft(rail)
    sup = np.fft.irfft(R * kp / (kp + kb - w ** 2 * prm.m_s), N)
    hang = np.fft.irfft(R * kp / (kp - w ** 2 * prm.m_s), N)
    pp = SimpleNamespace(axles=AXLES)
    rec = lambda loc, y: SimpleNamespace(fw=SimpleNamespace(p=pp, pa=SimpleNamespace(t0=T0, n=N, location=loc)),  # noqa: E731
                                         meas=y, fs=FS)
    est = closure_gap([([rec("sleeper", np.where(uv > gap, sup, hang)), rec("rail", rail)], v, T_FIRST)], prm)
    assert est is not None and est["gap_m"] == pytest.approx(gap, rel=0.2), (est, gap)
    # a linear seat has no closure
    assert closure_gap([([rec("sleeper", sup), rec("rail", rail)], v, T_FIRST)], prm) is None
