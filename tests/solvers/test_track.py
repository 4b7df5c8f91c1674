"""Tests of the time-domain vehicle–track model (solvers.track): physics identities, defect
signatures and refusals. Each physics test names its reference."""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
from scipy import signal

from solvers.config import Ballast, BallastMass, Car, Train
from solvers.presets.ldv import ldv_reference
from solvers.track.config import (Corrugation, Defects, HangingSleeper, RailJoint, SupportChange, TimeDomainOptions,
                                  WheelFlat)
from solvers.track.integrate import stability_limit
from solvers.track.model import build_track, build_vehicles
from solvers.track.timedomain import simulate
from solvers.transfer.receptance import receptance

G = 9.80665


def smooth(**kw):
    s = ldv_reference().model_copy(update=dict(roughness=None))
    return s.model_copy(update=kw) if kw else s


# --------------------------------------------------------------------------- basics
def test_stability_limit_single_dof():
    # ω = √(k/m) for one mass on one spring; Δt_crit = 2/ω (central differences)
    w, dtc = stability_limit(np.array([2.0]), sp.csr_matrix([[8.0]]))
    assert w == pytest.approx(2.0) and dtc == pytest.approx(1.0)


def test_static_start_has_no_transient():
    # Starting from the static solution, a slowly moving wheel on a smooth track keeps its static load
    # (quasi-static passage: P = (m_u + m_s)·g/2 per wheel; the sleeper-passing ripple at 2 m/s is tiny).
    s = smooth(speed=2.0)
    sim = simulate(s, TimeDomainOptions(duration=0.05))
    P = (s.train.cars[0].unsprung_mass + s.train.cars[0].sprung_mass) / 2 * G
    assert sim.static_load == pytest.approx(P)
    assert np.max(np.abs(sim.force / P - 1)) < 2e-3


def test_full_car_static_loads():
    # Car body on two bogies on four wheels: statically determinate, each wheel carries
    # (m_u + m_b/2 + m_c/4)/2·g per rail.
    car = Car(name="c", length=25, bogie_distance=17.5, wheelbase=2.5, front_overhang=2.5, unsprung_mass=1600,
              sprung_mass=10000, primary_stiffness=2.4e6, primary_damping=3e4, bogie_mass=3000, body_mass=32000,
              body_pitch_inertia=1.5e6, secondary_stiffness=1e6, secondary_damping=4e4)
    vm = build_vehicles(Train(cars=[car]))
    assert vm.full_car == [True]
    assert vm.static_load == pytest.approx(np.full(4, (1600 + 1500 + 8000) / 2 * G), rel=1e-9)
    sim = simulate(smooth(train=Train(cars=[car]), speed=5.0), TimeDomainOptions(duration=0.05))
    assert np.max(np.abs(sim.force / sim.static_load - 1)) < 5e-3


def test_ballast_mass_layer_static_series_stiffness():
    # Paper 004 ballast masses: statically, the ballast spring and the layer spring act in series.
    s = smooth()
    kb, k1 = s.track.ballast.stiffness, 1.2e8
    layered = s.track.model_copy(update=dict(ballast=Ballast(stiffness=kb, damping=0.0,
                                                             masses=[BallastMass(mass=200.0, stiffness=k1, damping=0.0)])))
    series = s.track.model_copy(update=dict(ballast=Ballast(stiffness=kb * k1 / (kb + k1), damping=0.0)))
    out = []
    for tr in (layered, series):
        tm = build_track(tr, -30, 30, absorber_length=12.0)
        out.append(receptance(tm, [0.5], [0.0], [("s", "sleeper", 0)])["s"][0, 0])
    assert abs(out[0]) == pytest.approx(abs(out[1]), rel=2e-3)


def test_linear_contact_close_to_hertz_for_small_roughness():
    # The linearised Hertz spring is the tangent of the nonlinear law at the static load.
    s = ldv_reference().model_copy(update=dict(roughness=ldv_reference().roughness.model_copy(update=dict(rms=1e-6))))
    f_h = simulate(s, TimeDomainOptions(duration=0.05)).force[:, 0]
    f_l = simulate(s, TimeDomainOptions(duration=0.05, contact="linear")).force[:, 0]
    dyn = np.std(f_h)
    assert dyn > 0
    assert np.sqrt(np.mean((f_h - f_l) ** 2)) < 0.05 * dyn


# --------------------------------------------------------------------------- defect signatures
def _peak_times(t, f, threshold):
    pk, _ = signal.find_peaks(f, height=threshold, distance=int(0.05 / (t[1] - t[0])))
    return t[pk]


def test_wheel_flat_impacts_repeat_every_revolution():
    # A wheel flat hits the rail once per revolution, i.e. every 2πR of travel (docs/references.md).
    # The flat's signature is the force minus that of the same train on round wheels.
    # 12 m/s keeps sleeper passing (18 Hz) off the wheel-on-track resonance (≈ 30 Hz) of the heavy
    # paper-002 wheel, so that the baseline is steady.
    opts = TimeDomainOptions(duration=0.8, dt=2e-5)
    s = smooth(speed=12.0, defects=Defects(wheel_flats=[WheelFlat(axle=0, length=0.04, phase=0.5)]))
    sim = simulate(s, opts)
    ref = simulate(smooth(speed=12.0), opts)
    P = sim.static_load[0]
    dF = sim.force - ref.force
    tp = _peak_times(sim.t, dF[:, 0], 0.05 * P)
    period = 2 * math.pi * s.contact.wheel_radius / s.speed
    assert len(tp) >= 3
    assert 0.5 / s.speed < tp[0] < (0.5 + 0.04) / s.speed + 0.02      # first impact: where the flat meets the rail
    assert np.diff(tp) == pytest.approx(np.full(len(tp) - 1, period), rel=0.01)
    # the other axles roll on round wheels: they only feel the impact through the rail
    # (and the wheel-on-track mode of the bogie, coupled through the rail)
    assert np.abs(dF[:, 1:]).max() < 0.75 * dF[:, 0].max()


def test_rail_joint_hits_every_axle_at_its_position():
    # A dipped joint is fixed in space: each axle meets it at t = (x_J − x_axle(0))/v.
    J = 3.0
    s = smooth(speed=40.0, defects=Defects(rail_joints=[RailJoint(position=J, kind="dip", depth=1e-3, length=0.3)]))
    opts = TimeDomainOptions(duration=0.75, dt=2e-5)
    sim = simulate(s, opts)
    x0 = -opts.run_in - s.train.axle_positions()
    t_hit = (J - x0) / s.speed
    for j in range(4):
        F = sim.force[:, j]
        tmax = sim.t[np.argmax(F)]
        assert F.max() > 1.1 * sim.static_load[j]
        # the peak follows the dip within about half a period of the wheel-on-track (P2) mode, ~30 Hz here
        assert t_hit[j] - 0.3 / s.speed < tmax < t_hit[j] + 0.3 / s.speed + 0.02


def test_rail_gap_drops_the_wheel():
    s = smooth(speed=10.0, defects=Defects(rail_joints=[RailJoint(position=2.0, kind="gap", depth=5e-3, length=0.01)]))
    sim = simulate(s, TimeDomainOptions(duration=0.8, dt=2e-5))
    assert sim.force[:, 0].max() > 1.05 * sim.static_load[0]


@pytest.mark.parametrize("wavelength,speed", [(0.05, 20.0), (0.08, 20.0), (0.05, 30.0)])
def test_corrugation_frequency_is_speed_over_wavelength(wavelength, speed):
    # Corrugation of wavelength λ excites the contact force at f = v/λ.
    s = smooth(speed=speed, defects=Defects(corrugation=[Corrugation(wavelength=wavelength, amplitude=2e-5)]))
    sim = simulate(s, TimeDomainOptions(duration=0.2, dt=2e-5))
    f, P = signal.welch(sim.force[:, 0] - sim.force[:, 0].mean(), 1 / sim.dt, nperseg=4096)
    band = f > 50
    assert f[band][np.argmax(P[band])] == pytest.approx(speed / wavelength, rel=0.03)


def test_voided_sleeper_localised_asymmetry():
    # A hanging sleeper moves down freely by its gap before the ballast engages: its deflection exceeds its
    # neighbours' (which then carry more), breaking the symmetry of the deflection basin.
    base = simulate(smooth(), TimeDomainOptions(duration=0.4, dt=2e-5), rec_sleepers=5)
    void = simulate(smooth(defects=Defects(hanging_sleepers=[HangingSleeper(sleeper=0, gap=4e-4)])),
                    TimeDomainOptions(duration=0.4, dt=2e-5), rec_sleepers=5)
    u = {k: void.series(f"sleeper{k}").max() for k in (-1, 0, 1)}
    u0 = {k: base.series(f"sleeper{k}").max() for k in (-1, 0, 1)}
    assert u[0] > 1.3 * max(u[-1], u[1])
    assert u0[0] < 1.05 * max(u0[-1], u0[1])
    assert u[-1] > 1.03 * u0[-1] and u[1] > 1.03 * u0[1]


def test_support_change_softens_the_track():
    soft = smooth(defects=Defects(support_changes=[SupportChange(start=-1.0, end=1.0, ballast_factor=0.5)]))
    a = simulate(smooth(), TimeDomainOptions(duration=0.4, dt=2e-5), rec_sleepers=1).series("sleeper0").max()
    b = simulate(soft, TimeDomainOptions(duration=0.4, dt=2e-5), rec_sleepers=1).series("sleeper0").max()
    assert b > 1.2 * a


# --------------------------------------------------------------------------- refusals
def test_refuses_dt_beyond_stability():
    with pytest.raises(ValueError, match="options.dt"):
        simulate(smooth(), TimeDomainOptions(dt=9e-5, f_max=1000.0, duration=0.01))


def test_refuses_track_too_short():
    with pytest.raises(ValueError, match="options.track_length"):
        simulate(smooth(), TimeDomainOptions(track_length=40.0, duration=0.5))


def test_refuses_unreachable_resolution():
    with pytest.raises(ValueError, match="options.f_max.*n_elements_per_span"):
        simulate(smooth(), TimeDomainOptions(n_elements_per_span=1, duration=0.01))
    with pytest.raises(ValueError, match="options.f_max.*options.dt"):
        simulate(smooth(), TimeDomainOptions(dt=1e-4, f_max=2000.0, duration=0.01))


@pytest.mark.parametrize("defects,field", [
    (Defects(rail_joints=[RailJoint(position=5e3)]), "defects.rail_joints"),
    (Defects(corrugation=[Corrugation(wavelength=0.05, amplitude=1e-5, start=1e4, end=1e4 + 5)]), "defects.corrugation"),
    (Defects(hanging_sleepers=[HangingSleeper(sleeper=5000, gap=1e-3)]), "defects.hanging_sleepers"),
    (Defects(support_changes=[SupportChange(start=1e4, end=1e4 + 1)]), "defects.support_changes"),
    (Defects(wheel_flats=[WheelFlat(axle=9, length=0.05)]), "defects.wheel_flats"),
])
def test_refuses_defect_outside_track(defects, field):
    with pytest.raises(ValueError, match=field):
        simulate(smooth(defects=defects), TimeDomainOptions(duration=0.01))


def test_refuses_margin_shorter_than_absorber():
    with pytest.raises(ValueError, match="options.margin_length"):
        simulate(smooth(), TimeDomainOptions(margin_length=10.0, absorber_length=12.0, duration=0.01))


def test_wheel_out_of_round_frequency():
    # An n-th order out-of-round wheel excites f = n·v/(2πR).
    from solvers.track.config import WheelOutOfRound
    s = smooth(speed=20.0, defects=Defects(wheel_out_of_round=[WheelOutOfRound(axle=0, order=12, amplitude=2e-5)]))
    sim = simulate(s, TimeDomainOptions(duration=0.3, dt=2e-5))
    ref = simulate(smooth(speed=20.0), TimeDomainOptions(duration=0.3, dt=2e-5))
    dF = sim.force[:, 0] - ref.force[:, 0]
    f, P = signal.welch(dF, 1 / sim.dt, nperseg=8192)
    assert f[np.argmax(P)] == pytest.approx(12 * 20.0 / (2 * math.pi * s.contact.wheel_radius), rel=0.03)


def test_measured_profile_equals_the_same_corrugation():
    # A sampled profile z = A·sin(2πx/λ) (any sampling, here 5 mm) gives the corrugation's forces.
    from solvers.timeseries import RailProfile
    lam, A = 0.08, 2e-5
    x = np.arange(-60.0, 60.0, 0.005)
    prof = RailProfile(position=x, elevation=A * np.sin(2 * math.pi * x / lam))
    opts = TimeDomainOptions(duration=0.1, dt=2e-5)
    a = simulate(smooth(speed=20.0, rail_profile=prof), opts).force[:, 0]
    b = simulate(smooth(speed=20.0, defects=Defects(corrugation=[Corrugation(wavelength=lam, amplitude=A, start=-60.0, end=60.0)])),
                 opts).force[:, 0]
    assert np.max(np.abs(a - b)) < 0.02 * np.ptp(b)


def test_simply_supported_moving_load_case_catches_a_wrong_mass_and_a_wrong_load_spread(monkeypatch):
    # the registered case (Frýba's closed form) passes at 2.8e-4; a 10 % mass error or loads put on the
    # wrong element (shape functions shifted by half an element) must fail it
    import solvers.validation.cases_track as ct
    from solvers.track.model import TrackModel
    assert ct.simply_supported_moving_load().error < 1e-3
    orig = ct.ss_beam_model
    monkeypatch.setattr(ct, "ss_beam_model", lambda *a, **k: (lambda tm: TrackModel(**{**tm.__dict__, "M": 1.1 * tm.M}))(orig(*a, **k)))
    assert ct.simply_supported_moving_load().error > 0.01
    monkeypatch.setattr(ct, "ss_beam_model", lambda *a, **k: (lambda tm: TrackModel(**{**tm.__dict__, "x0": tm.x0 + 0.5 * tm.h}))(orig(*a, **k)))
    assert ct.simply_supported_moving_load().error > 0.01
