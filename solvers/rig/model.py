"""The TRADYS fixed-point exciter (paper 004 §3–4): model and simulation.

Per rail (the model of ``solvers.track``: one rail, half of every axle value):

* vehicle, eq 1: the dynamics testing bogie's axle is replaced by actuators and a dead weight
  equal to the unsprung mass; per rail a chain wheel (m_u/2) — primary (k₁/2, c₁/2) — bogie share
  (m_b/4) — secondary (k₂/4, c₂/4) — car-body share (m_c/8), the share of one axle in the
  bounce of the car (body on two bogies, bogie on two axles); a car without bogie/body values
  gives the two-mass quarter car (m_u/2, m_s/2). Gravity loads the chain.
* track, eq 3: the FE rail on discrete pads, sleepers and lumped ballast masses
  (``solvers.track.model.build_track``) of ±``half_length`` around x_w with absorbing ends.
* constraint, eq 5: g(q) = y_w − u(x_w) = r(t) (z down: r > 0 moves the wheel down relative to
  the rail, so a rail elevation e gives r = −e), with u(x_w) = N(x_w)·u_rail (eq 4). The
  actuator force λ (compressive, i.e. the wheel load) acts as −gᵀλ: up on the wheel, down on the
  rail.
* numerics, eqs 6–7: the index is reduced by Baumgarte's combination 2α·(ġ − ṙ) + β²·(g − r) = 0,
  imposed at every step of the Newmark-β scheme together with the equations of motion
  (``solvers.track.newmark``), so λ solves one linear equation per step; a drift g − r decays as
  exp(−β²t/(2α)) (α, β in 1/s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy import signal

from solvers.config import G_STANDARD, Car, Scenario
from solvers.rig.config import RigAnalysis
from solvers.track import roughness as rg
from solvers.track.integrate import stability_limit
from solvers.track.model import TrackModel, build_track, equivalent_viscous
from solvers.track.newmark import integrate_newmark
from solvers.track.timedomain import _static_track, check_finite_run, check_newmark, check_resolution


@dataclass
class Chain:
    """The rig vehicle of one rail: masses [kg], stiffness and damping (sparse), gravity loads [N]."""

    M: np.ndarray
    K: sp.csr_matrix
    C: sp.csr_matrix
    F: np.ndarray
    names: list
    full_car: bool

    @property
    def static_load(self) -> float:
        """Static wheel load per rail: the weight of the whole chain [N]."""
        return float(self.F.sum())


def vehicle_chain(car: Car, g: float = G_STANDARD) -> Chain:
    """Wheel–bogie–car-body chain of one rail for the axle replaced by the actuators (paper 004 eq 1)."""
    if car.bogie_mass is not None and car.body_mass is not None and car.secondary_stiffness is not None:
        m = np.array([car.unsprung_mass / 2, car.bogie_mass / 4, car.body_mass / 8])
        k = [car.primary_stiffness / 2, car.secondary_stiffness / 4]
        c = [car.primary_damping / 2, (car.secondary_damping or 0.0) / 4]
        names, full = ["wheel", "bogie", "body"], True
    else:
        m = np.array([car.unsprung_mass / 2, car.sprung_mass / 2])
        k, c = [car.primary_stiffness / 2], [car.primary_damping / 2]
        names, full = ["wheel", "sprung"], False
    n = m.size
    Kd = np.zeros((n, n))
    Cd = np.zeros((n, n))
    for i, (ki, ci) in enumerate(zip(k, c)):
        for A, v in ((Kd, ki), (Cd, ci)):
            A[i, i] += v
            A[i + 1, i + 1] += v
            A[i, i + 1] -= v
            A[i + 1, i] -= v
    return Chain(M=m, K=sp.csr_matrix(Kd), C=sp.csr_matrix(Cd), F=m * g, names=names, full_car=full)


def _band(r, dt, v, a: RigAnalysis):
    """Zero-phase 4th-order Butterworth band-pass between v/λ_max and v/λ_min [Hz]."""
    fs = 1 / dt
    lo, hi = v / a.wavelength_max, min(v / a.wavelength_min, 0.45 * fs)
    if hi <= lo:
        raise ValueError(f"analysis.wavelength_min/max: the band {lo:.3g}–{hi:.3g} Hz at {v} m/s is empty at options.dt = {dt} s")
    sos = signal.butter(4, [lo, hi], btype="bandpass", fs=fs, output="sos")
    return signal.sosfiltfilt(sos, r)


def imposed_displacement(scenario: Scenario, a: RigAnalysis, t: np.ndarray):
    """r(t) [m] and ṙ(t) [m/s] on the model times t, faded in over ``a.taper``; and a description."""
    v = scenario.speed
    dt = float(t[1] - t[0])
    T = float(t[-1])
    if a.input == "synthetic":
        x, e = rg.random_roughness(a.spectrum, -1.0, v * T + 1.0)
        r = -np.interp(v * t, x, e)
        how = f"synthetic irregularity ({a.spectrum.kind}, RMS {a.spectrum.rms:g} m, {a.spectrum.wavelength_min:g}–{a.spectrum.wavelength_max:g} m) at {v:g} m/s"
    elif a.input == "profile":
        if a.profile is None:
            raise ValueError("analysis.profile_id: the upload was not resolved (submit through the service, or give analysis.profile)")
        xp, zp = np.asarray(a.profile.position), np.asarray(a.profile.elevation)
        need = v * T
        if xp[-1] - xp[0] < need:
            raise ValueError(f"analysis.profile covers {xp[-1] - xp[0]:.1f} m; {a.duration} s at {v} m/s need {need:.1f} m "
                             "(shorten analysis.duration or lower the scenario speed)")
        r = _band(-np.interp(xp[0] + v * t, xp, zp - zp.mean()), dt, v, a)
        how = f"irregularity profile ({xp.size} points over {xp[-1] - xp[0]:.1f} m) read at {v:g} m/s, band {a.wavelength_min:g}–{a.wavelength_max:g} m"
    else:
        if a.record is None:
            raise ValueError("analysis.measurement_id: the upload was not resolved (submit through the service, or give analysis.record)")
        rec = a.record
        if rec.duration < T:
            raise ValueError(f"analysis.record lasts {rec.duration:.3f} s, shorter than analysis.duration = {a.duration} s")
        tr = np.arange(rec.n_samples) / rec.fs
        r = _band(np.interp(t, tr, np.asarray(rec.data) - np.mean(rec.data)), dt, v, a)
        how = f"recorded relative displacement '{rec.channel}' ({rec.fs:g} Hz), band {a.wavelength_min:g}–{a.wavelength_max:g} m at {v:g} m/s"
    if a.taper > 0:
        w = np.clip(t / a.taper, 0, 1)
        r = r * (0.5 - 0.5 * np.cos(math.pi * w))
    return r, np.gradient(r, dt), how


@dataclass
class RigSimulation:
    t: np.ndarray
    r: np.ndarray                 # imposed relative displacement [m]
    achieved: np.ndarray          # y_w − u(x_w) achieved [m]
    force: np.ndarray             # actuator force = wheel load [N]
    rail: dict                    # u, v, a at x_w [m, m/s, m/s²]
    sleeper: dict                 # u, v, a of the sleeper nearest x_w
    wheel: dict
    static_load: float
    unsprung_per_rail: float
    track: TrackModel
    chain: Chain
    input: str
    info: dict = field(default_factory=dict)


def simulate_rig(scenario: Scenario, a: RigAnalysis | None = None, *, progress=None) -> RigSimulation:
    """Simulate the rig: static state under the car's weight, then r(t) imposed at x_w (Newmark-β)."""
    a = a or scenario.analysis
    opts = a.options
    track = scenario.track
    check_resolution(track, opts)
    d = track.sleeper.spacing
    xw = a.position
    if a.half_length < opts.absorber_length + 2 * d:
        raise ValueError(f"analysis.half_length ({a.half_length} m) must exceed options.absorber_length "
                         f"({opts.absorber_length} m) by two sleeper spacings ({2 * d:.3f} m)")
    k_first = int(math.floor((xw - a.half_length) / d))
    k_last = int(math.ceil((xw + a.half_length) / d))
    tm = build_track(track, k_first, k_last, n_e=opts.time_domain_elements, beam=opts.beam,
                     absorber_length=opts.absorber_length, defects=scenario.defects)
    tm = equivalent_viscous(tm, opts.loss_factor_frequency)
    ch = vehicle_chain(scenario.train.cars[0])
    nt, nv = tm.n_dof, ch.M.size
    n = nt + nv
    M = np.concatenate([tm.M, ch.M])
    K = sp.block_diag([tm.K, ch.K], format="csr")
    C = sp.block_diag([tm.C, ch.C], format="csr")
    F = np.concatenate([np.zeros(nt), ch.F])
    if opts.newmark_beta < (2 * opts.newmark_gamma + 1) ** 2 / 16:
        wmax, _ = stability_limit(M, K)
    else:
        wmax = 0.0
    check_newmark(opts, wmax, tm, field_prefix="analysis.options")
    wdof = nt
    P0 = ch.static_load
    # static state: the track under P0 at x_w, the wheel on the rail (g = 0), the chain on its springs
    idx, Nw = tm.rail_shape(np.array([xw]))
    idx, Nw = idx[0], Nw[0]
    rhs = np.zeros(nt)
    np.add.at(rhs, idx, Nw * P0)
    ut = _static_track(tm, rhs)
    u0 = np.zeros(n)
    u0[:nt] = ut
    u0[wdof] = float(ut[idx] @ Nw)
    if nv > 1:
        Kv = ch.K.tocsr()
        other = np.arange(1, nv)
        u0[nt + other] = np.linalg.solve(Kv[other][:, other].toarray(), ch.F[other] - Kv[other][:, [0]].toarray()[:, 0] * u0[wdof])
    nsteps = int(round(a.duration / opts.dt))
    t = np.arange(nsteps + 1) * opts.dt
    r, rdot, how = imposed_displacement(scenario, a, t)
    ks = int(round(xw / d))
    s_dof = int(tm.sleeper_dof[tm.sleeper_index(ks)])
    rec_idx = np.concatenate([idx, [s_dof, wdof]]).astype(np.int64)
    out = integrate_newmark(M, K, C, F, u0, opts.dt, nsteps, gamma=opts.newmark_gamma, beta=opts.newmark_beta,
                            hanging=tm.hanging or None, rec_idx=rec_idx, progress=progress, n_rail=2 * tm.n_nodes,
                            constraint=dict(dofs=np.concatenate([[wdof], idx]), weights=np.concatenate([[1.0], -Nw]),
                                            r=r, rdot=rdot, alpha=a.alpha, beta=a.beta, lam0=P0))
    check_finite_run(out["lam"][:, None], out["rec"], opts.dt, "analysis.options.dt")
    R, Rv, Ra = out["rec"], out["rec_v"], out["rec_a"]
    rail = {k: X[:, :4] @ Nw - (u0[idx] @ Nw if k == "u" else 0.0) for k, X in (("u", R), ("v", Rv), ("a", Ra))}
    sleeper = {k: X[:, 4] - (u0[s_dof] if k == "u" else 0.0) for k, X in (("u", R), ("v", Rv), ("a", Ra))}
    wheel = {k: X[:, 5] - (u0[wdof] if k == "u" else 0.0) for k, X in (("u", R), ("v", Rv), ("a", Ra))}
    achieved = wheel["u"] - rail["u"]
    return RigSimulation(t=t, r=r, achieved=achieved, force=out["lam"], rail=rail, sleeper=sleeper, wheel=wheel,
                         static_load=P0, unsprung_per_rail=float(ch.M[0]), track=tm, chain=ch, input=how,
                         info=dict(n_dof=int(n), band_cholesky_half_bandwidth=out["bandwidth"], sleeper=ks,
                                   x_w=xw, chain=ch.names, full_car=ch.full_car,
                                   track_length=float(tm.x_end - tm.x0)))
