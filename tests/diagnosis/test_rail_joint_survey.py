"""Jointed track in the trolley survey (issue 10, helper i13j).

Fast, no diagnosis run. A trolley survey (world 2's: the running surface low-passed at 1 m of
wavelength, 0.05 mm of noise, a gradient, every 0.25 m over ±60 m) of a rail with world 2's
random roughness shows dipped joints as dips every rail length: ``survey_series`` finds the
spacing and the joint nearest the sensor; roughness alone, and one deep dip alone, make no
series; the two passages' surveys must show the same series; the claim needs the fit to be
that series.
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from solvers.diagnosis.causes.base import Fit
from solvers.diagnosis.causes.rail_joint import (CAUSE, SURVEY_SERIES_SIGMA, passage_survey, survey_both,
                                                 survey_series)
from solvers.diagnosis.context import _smooth_profile
from solvers.diagnosis.model import Extension
from tests.diagnosis.world2 import chain
from tests.diagnosis.world2 import site as st

SENSOR = 0.0


def _survey(seed, joints=None, extra_dip=None, level_db=4.0, noise_seed=0):
    """(x, z) of a surveyed profile as the diagnosis smooths it (``_smooth_profile``), track
    coordinates with the sensor at 0. ``joints`` = (x0, L, depth, half-length)."""
    rng = np.random.default_rng([seed, 2])
    x = np.arange(-70.0, 70.0, 0.001)                 # 1 mm: the dips' kinks resolved enough
    z = st.random_elevation(rng, x, level_db)
    if joints:
        x0, L, D, h = joints
        for p in x0 + L * np.arange(-6, 7):
            near = np.abs(x - p) < h
            z[near] += st.joint_dip(x[near], p, D, h)
    if extra_dip:
        p, D, h = extra_dip
        near = np.abs(x - p) < h
        z[near] += st.joint_dip(x[near], p, D, h)
    site = SimpleNamespace(x=x, z_rail=z)
    # chain.survey's filter is designed at site.DX; scale the site to that sampling's shape
    c, mm, info = _trolley(site, noise_seed)
    prof = SimpleNamespace(position=c, elevation=mm * 1e-3)
    return _smooth_profile(prof)


def _trolley(site, seed):
    """chain.survey's trolley at this test's 1 mm sampling (its filter is set for st.DX)."""
    from scipy import signal
    rng = np.random.default_rng([seed, 13])
    sos = signal.butter(4, 1.0 / chain.SURVEY_LAMBDA_C, fs=1 / 0.001, output="sos")
    zf = signal.sosfiltfilt(sos, site.z_rail)
    grad = float(rng.uniform(-3e-3, 3e-3))
    xs = np.arange(-chain.SURVEY_HALF_SPAN, chain.SURVEY_HALF_SPAN + 1e-9, chain.SURVEY_DX)
    zs = np.interp(xs, site.x, zf) + grad * xs + chain.SURVEY_NOISE * rng.standard_normal(xs.size)
    return xs, np.round(zs * 1e3, 2), {}


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_survey_shows_the_series_and_its_spacing(seed):
    """1.2 mm dips of 0.4 m half-length every 17.3 m, the nearest 2.6 m from the sensor:
    found, the spacing within 5 cm, the joint within 10 cm (the survey's own 0.25 m spacing
    and 1 m cut-off: the lattice of 6–7 dips, not one dip, gives the precision)."""
    x, z = _survey(seed, joints=(2.6, 17.3, 1.2e-3, 0.4))
    s = survey_series(x, z, SENSOR)
    assert s["series"] and s["depth_sigma"] >= SURVEY_SERIES_SIGMA, s
    assert abs(s["spacing_m"] - 17.3) < 0.05, s
    assert abs(s["position_m"] - 2.6) < 0.1, s
    assert any(abs(p - (2.6 - 17.3)) < 0.15 for p in s["positions_m"]), s


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_roughness_alone_makes_no_series(seed):
    """World 2's random roughness at its highest level offset (8 dB): no lattice of dips."""
    x, z = _survey(seed, level_db=8.0)
    s = survey_series(x, z, SENSOR)
    assert s["survey"] and not s["series"], s


def test_one_deep_dip_is_not_jointed_track():
    """A single 2.5 mm dip (a wheel burn, one dipped weld): the lattice needs all its points,
    so one point at many σ does not make a series."""
    x, z = _survey(3, extra_dip=(1.7, 2.5e-3, 0.5))
    s = survey_series(x, z, SENSOR)
    assert not s["series"], s


def test_both_surveys_must_show_the_same_series():
    a = survey_series(*_survey(2, joints=(-4.0, 21.0, 1.5e-3, 0.45), noise_seed=1), SENSOR)
    b = survey_series(*_survey(2, joints=(-4.0, 21.0, 1.5e-3, 0.45), noise_seed=2), SENSOR)
    res = survey_both(a, b)
    assert res["passed"] and abs(res["spacing_m"] - 21.0) < 0.05, res
    none = survey_series(*_survey(2, noise_seed=2), SENSOR)
    assert not survey_both(a, none)["passed"]
    other = survey_series(*_survey(2, joints=(-4.0, 14.0, 1.5e-3, 0.45), noise_seed=2), SENSOR)
    assert not survey_both(a, other)["passed"]
    assert not survey_both(a, {"survey": False})["passed"]


def _ctx(x, z):
    pa = SimpleNamespace(sensor_x=SENSOR, profile_x=x, profile_z=z)
    return SimpleNamespace(recs=[SimpleNamespace(fw=SimpleNamespace(pa=pa))])


def _fit(X, L=None):
    P = {"position_m": X, "depth_m": 1e-3, "half_length_m": 0.4}
    if L:
        P["spacing_m"] = L
    return Fit("rail_joint", Extension(joints=((X, 1e-3, 0.4) if not L else (X, 1e-3, 0.4, L),)), P)


def test_the_survey_basis_claims_the_surveyed_series_only():
    """Both surveys show joints every 19 m, the nearest at +3.2 m: a fit of that series is
    claimed on the survey basis (also one rail length on); a single dip there, or a series at
    another place, is not."""
    cal = _ctx(*_survey(4, joints=(3.2, 19.0, 1.5e-3, 0.45), noise_seed=1))
    val = _ctx(*_survey(4, joints=(3.2, 19.0, 1.5e-3, 0.45), noise_seed=2))
    assert CAUSE.survey_claim(_fit(3.25, 19.02), cal, val)["passed"]
    assert CAUSE.survey_claim(_fit(3.2 - 19.0, 19.0), cal, val)["passed"]
    assert not CAUSE.survey_claim(_fit(3.2), cal, val)["passed"]
    assert not CAUSE.survey_claim(_fit(5.0, 19.0), cal, val)["passed"]
    bare = _ctx(*_survey(4, noise_seed=2))
    assert not CAUSE.survey_claim(_fit(3.2, 19.0), cal, bare)["passed"]


def test_the_effect_test_accepts_a_surveyed_series():
    """The survey series is effect evidence of its own (the joint far from the sensor gives no
    impulse); without it, and without impulses, the test fails."""
    cal = _ctx(*_survey(4, joints=(3.2, 19.0, 1.5e-3, 0.45), noise_seed=1))
    s = passage_survey(cal)
    ev = {"rail_joint": {"score": 0.0, "axles_with_impulse_there": 0, "n_axles": 8, "comb_axles": [],
                         "survey_series": s["series"], "survey_depth_sigma": s["depth_sigma"],
                         "survey_spacing_m": s["spacing_m"], "survey_position_m": s["position_m"]}}
    ok, why = CAUSE.significant(_fit(3.2, 19.0), None, ev)
    assert ok and "survey" in why, why
    ev["rail_joint"]["survey_series"] = False
    assert not CAUSE.significant(_fit(3.2, 19.0), None, ev)[0]
    assert math.isfinite(s["depth_sigma"])


@pytest.mark.parametrize("L,D", [(24.9, 2.5e-3), (12.9, 1.2e-3)])
def test_the_spacing_is_the_rail_length_not_a_multiple_or_a_half(L, D):
    """Deep dips every 24.9 m (x-rail_joint-1's draw): the half-spacing's lattice has half its
    points on the joints, and its median over all points passed: it must not be reported at
    12.45 m. Dips every 12.9 m: not at 25.8 m (the fewer points of the double spacing)."""
    x, z = _survey(5, joints=(-0.7, L, D, 0.45))
    s = survey_series(x, z, SENSOR)
    assert s["series"] and abs(s["spacing_m"] - L) < 0.05, s
    assert abs(s["position_m"] + 0.7) < 0.1, s
