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


# --------------------------------------------------------------------------- where the mass is fitted
# (issue 10, i10n): only for the causes whose claim rests on P2. i10d fitted it on every data set
# before any cause; world 1's vehicle is the nominal one, where the fitted mass is noise (−9 … −13 %
# on the nominal wheel, measured below), and the rail-joint depth moved from −1.3 % to +5.0 % of
# the truth (reverted in 9dd2b0c).

from solvers.diagnosis import api, core, nuisance  # noqa: E402
from solvers.diagnosis.causes import REGISTRY  # noqa: E402
from solvers.diagnosis.context import make_contexts, sosfiltfilt, split_data  # noqa: E402
from solvers.config import with_changes  # noqa: E402

P2_CAUSES = {"foundation_stiffness", "layer_damping"}


def test_only_the_p2_causes_fit_the_mass():
    """The stiffness and damping factors move P2 as the mass does; every other cause is fitted
    and scored over the model it is given, the mass untouched (no data read: ctx unused)."""
    assert {n for n, c in REGISTRY.items() if c.fits_unsprung} == P2_CAUSES
    base = M.Extension(ballast_factor=1.3)
    for n, c in REGISTRY.items():
        if n not in P2_CAUSES:
            assert c.nuisance_base(None, base) is base, n


def _world1_input(hidden, u_true=1.0, seed=0, speeds=(18.0, 24.0)):
    """A world-1 input whose passing car has ``u_true`` × the nominal unsprung mass; the
    diagnosis is given the nominal scenario (the user's car)."""
    scn = tw.nominal_scenario(speeds[0])
    car = with_changes(scn, {"train.cars.0.unsprung_mass": scn.train.cars[0].unsprung_mass * u_true})
    out = []
    for i, vr in enumerate(speeds):
        recs, t_first, prof, _ = tw.simulate_passage(car, hidden, vr, seed * 101 + i)
        out.append({"records": recs, "reported_speed": vr, "first_axle_time": t_first, "rail_profile": prof})
    return api._input(scn, out, {"max_causes": 1})


@pytest.mark.slow  # two world-1 joint fits and a stiffness fit (~1-2 min quiet)
def test_the_mass_does_not_reach_a_joint_fit(monkeypatch):
    """The rail joint of test_diagnosis (world 1, its drawn depth) diagnosed with the joint
    candidate alone: with the mass fit forced to its upper bound the joint's parameters and
    misfits are identical to those of the unforced run, and its model carries the nominal car;
    the stiffness candidate under the same force carries the forced mass (the force bites)."""
    import test_diagnosis as td
    hidden = td.draw("rail_joint", np.random.default_rng([td.PARAM_SEED, td.CAUSES.index("rail_joint")]))
    inp = _world1_input(hidden)

    def one(cause):
        opt = inp.options.model_copy(update={"causes": [cause]})
        return core.diagnose_input(inp.model_copy(update={"options": opt}))["rounds"][0][0]

    free = one("rail_joint")
    monkeypatch.setattr(nuisance, "fit_unsprung", lambda ctx, ext, kind="spectrum": UNSPRUNG_BOUNDS[1])
    forced = one("rail_joint")
    assert forced["parameters"] == free["parameters"]
    for k in ("calibration_time_after", "validation_time_after", "validation_impact_after", "gain_pct"):
        assert forced[k] == free[k], k
    assert forced["model_calibration"]["unsprung_factor"] == forced["model_validation"]["unsprung_factor"] == 1.0
    stiff = one("foundation_stiffness")
    # the base of its gain carries the forced mass (the joint refit in FactorCause.fit uses the
    # causes module's own reference, unforced: the row's mass is the joint fit's)
    assert stiff["calibration_spectrum_before"] != free["calibration_spectrum_before"]


@pytest.mark.parametrize("u_true", [0.9, 1.12])
def test_the_mass_is_recovered_on_surrogate_data(u_true):
    """World 1's passages with their records replaced by the surrogate's own noise-free
    response with a lighter or heavier wheel (every other property nominal): the mass fit
    returns the wheel's mass on both data sets within 1 % (measured 0.1–0.4 %: the bounded
    search's resolution and the roughness fit's slack). This checks the fit and the model's
    mass parametrisation, not the surrogate's form error (next test)."""
    inp = _world1_input(tw.Hidden())
    _, per = make_contexts(inp)
    cal, val, _ = split_data(per)
    e = M.Extension(unsprung_factor=u_true)
    for ctx in (cal, val):
        for r in ctx.recs:
            r.meas_bp = sosfiltfilt(r.sos, r.fw.run(e))
            r.cache.clear()
    for ctx in (cal, val):
        assert nuisance.fit_unsprung(ctx, M.Extension()) == pytest.approx(u_true, rel=0.01), ctx.label


@pytest.mark.slow  # two world-1 simulations (~1 min quiet)
def test_a_heavier_wheel_fits_a_heavier_mass_in_world1():
    """World 1 (the truth world: modal rail on discrete seats, Hertz contact, noise), the same
    site and seeds, the passing wheels nominal or 15 % heavier: the fitted mass is larger for
    the heavier wheel on both data sets. Only the order is asserted: on the nominal wheel the
    fit lands at 0.91 (calibration) and 0.87 (validation), the heavier at 1.08 and 0.94 — a
    model-form bias of the surrogate's track of −9 … −13 %, which is why the mass is fitted
    only where P2 is the claim (docs/diagnosis.md, "Unsprung mass")."""
    fits = {}
    for u in (1.0, 1.15):
        _, per = make_contexts(_world1_input(tw.Hidden(), u))
        cal, val, _ = split_data(per)
        fits[u] = [nuisance.fit_unsprung(c, M.Extension()) for c in (cal, val)]
    assert all(h > n for h, n in zip(fits[1.15], fits[1.0])), fits
