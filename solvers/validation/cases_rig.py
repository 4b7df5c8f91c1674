"""Verification cases of Newmark-β, the Baumgarte-stabilised constraint and the TRADYS rig (paper 004)."""
from __future__ import annotations

import functools
import math

import numpy as np
import scipy.sparse as sp

from solvers.constants import STANDARD_GRAVITY

from .registry import CaseOutcome, case

P004 = "paper 004 (TRADYS test facility and simulation)"
G = STANDARD_GRAVITY


def _sdof_rig(g0, r, rdot, dt, alpha, beta, m_t=100.0, k_t=1e6, c_t=0.0, m_w=900.0, v0=None):
    """Track mass m_t on spring k_t (damper c_t) and a wheel m_w under gravity, with y_w − u = r(t) (eq 5)."""
    from solvers.track.newmark import integrate_newmark
    M = np.array([m_t, m_w])
    K = sp.csr_matrix(np.array([[k_t, 0.0], [0.0, 0.0]]))
    C = sp.csr_matrix(np.array([[c_t, 0.0], [0.0, 0.0]]))
    F = np.array([0.0, m_w * G])
    us = m_w * G / k_t
    q0 = np.array([us, us + g0])
    out = integrate_newmark(M, K, C, F, q0, dt, r.size - 1, constraint=dict(
        dofs=[1, 0], weights=[1.0, -1.0], r=r, rdot=rdot, alpha=alpha, beta=beta, lam0=m_w * G),
        rec_idx=[0, 1], v0=v0)
    return out


@case("baumgarte-drift-sdof", title="Baumgarte-stabilised constraint: drift decays as exp(−β²t/(2α))",
      source=f"{P004}, §4 eq 7: 2α(ẏ_w − u̇ − ṙ) + β²(y_w − u − r) = 0, α = β = 1; closed form of that ODE for the "
             "violation g = y_w − u − r: g(t) = g₀·exp(−β²t/(2α)) (Baumgarte 1972)",
      metric="max over 10 s of |g(t) − g₀·exp(−β²t/(2α))|/g₀ for a 1 mm initial violation on a single-DOF track "
             "(100 kg on 1 MN/m, undamped) under a 900 kg wheel, r = 0, α = β = 1 1/s, Newmark Δt = 1e-3 s, started "
             "consistently (eq 7 at t = 0 gives ġ(0) = −β²g₀/(2α)); the case fails "
             "(error = inf) if |g| ever grows",
      tolerance_reason="1e-8: Newmark's trapezoidal rule integrates ġ = −cg (c = β²/(2α) = 0.5 1/s) as g_{n+1} = "
                       "g_n(1 − cΔt/2)/(1 + cΔt/2), which departs from the exponential by n(cΔt)³/12·exp(−cnΔt), at most "
                       "7.7e-9 (at t = 1/c); round-off adds < 1e-12. A wrong α/β scaling or a lost term gives errors of order 1")
def baumgarte_drift():
    dt, T, g0, alpha, beta = 1e-3, 10.0, 1e-3, 1.0, 1.0
    n = int(T / dt)
    # a consistent start: eq 7 holds at t = 0, so the wheel moves at ġ(0) = −β²g₀/(2α)
    out = _sdof_rig(g0, np.zeros(n + 1), np.zeros(n + 1), dt, alpha, beta,
                    v0=np.array([0.0, -beta ** 2 * g0 / (2 * alpha)]))
    g = out["rec"][:, 1] - out["rec"][:, 0]
    t = np.arange(n + 1) * dt
    ref = g0 * np.exp(-beta ** 2 * t / (2 * alpha))
    err = float(np.max(np.abs(g - ref)) / g0)
    grows = bool(np.any(np.abs(g[1:]) > np.abs(g[:-1]) * (1 + 1e-12)))
    return CaseOutcome(computed=float(g[-1] / g0), reference=float(ref[-1] / g0), error=math.inf if grows else err,
                       tolerance=1e-8, unit="-", error_kind="absolute",
                       details={"decay rate β²/(2α) [1/s]": beta ** 2 / (2 * alpha), "g(10 s)/g0": float(g[-1] / g0),
                                "monotonic decay": not grows})


@case("rig-sdof-force", title="Actuator force on a single-DOF track against the closed form",
      source="closed form of the constrained two-mass system (paper 004 eqs 1, 3, 5 with a one-DOF track): "
             "(m_t + m_w)ü + c_t u̇ + k_t u = −m_w r̈, P_dyn = −m_w(ü + r̈), so |P_dyn| = m_w ω² R·|(k_t − m_t ω² + iωc_t)/"
             "(k_t − (m_t + m_w)ω² + iωc_t)|",
      metric="relative error of the steady-state amplitude of the actuator force (least-squares sine fit over the last "
             "5 of 40 periods) for r = 1 mm·sin(2π·40 Hz·t), track 100 kg on 100 MN/m with ζ = 0.2, wheel 900 kg, "
             "α = β = 1 1/s, Newmark Δt = T/200",
      tolerance_reason="0.2 %: Newmark's period error (ωΔt)²/12 = 8e-5 at the forcing and the start transient "
                       "(decays as exp(−ζω_n t) with ζω_n = 33 1/s: 2e-9 after 0.9 s) are far below it; the constraint drift "
                       "(bounded by (ωΔt)²·R/12) perturbs the force by < 0.1 %")
def rig_sdof_force():
    m_t, k_t, m_w, R, f = 100.0, 1e8, 900.0, 1e-3, 40.0
    wn = math.sqrt(k_t / (m_t + m_w))
    c_t = 2 * 0.2 * wn * (m_t + m_w)
    w = 2 * math.pi * f
    dt = 1 / f / 200
    n = int(40 / f / dt)
    t = np.arange(n + 1) * dt
    r, rdot = R * np.sin(w * t), R * w * np.cos(w * t)
    out = _sdof_rig(0.0, r, rdot, dt, 1.0, 1.0, m_t=m_t, k_t=k_t, c_t=c_t, m_w=m_w,
                    v0=np.array([0.0, R * w]))
    P = out["lam"] - m_w * G
    sel = t >= t[-1] - 5 / f
    A = np.column_stack([np.sin(w * t[sel]), np.cos(w * t[sel]), np.ones(sel.sum())])
    co = np.linalg.lstsq(A, P[sel], rcond=None)[0]
    amp = float(np.hypot(co[0], co[1]))
    ref = m_w * w * w * R * abs((k_t - m_t * w * w + 1j * w * c_t) / (k_t - (m_t + m_w) * w * w + 1j * w * c_t))
    return CaseOutcome(computed=amp, reference=ref, error=amp / ref - 1, tolerance=2e-3, unit="N",
                       details={"natural frequency [Hz]": wn / (2 * math.pi)})


def _free_track():
    """Undamped track of 9 sleepers (ldv-reference values, no dashpots, no absorbers): M, K."""
    from solvers.config import Ballast, RailPad
    from solvers.presets.ldv import ldv_reference
    from solvers.track.model import build_track
    tr = ldv_reference().track
    tr = tr.model_copy(update=dict(pad=RailPad(stiffness=tr.pad.stiffness, damping=0.0),
                                   ballast=Ballast(stiffness=tr.ballast.stiffness, damping=0.0)))
    return build_track(tr, -4, 4, n_e=2, beam="euler")


@case("newmark-energy", title="Newmark (γ = ½, β = ¼) conserves the energy of an undamped system",
      source="Newmark (1959); Hughes (2000), The Finite Element Method, §9.1.3: the average-acceleration method "
             "conserves ½vᵀMv + ½qᵀKq exactly for an undamped linear system, at any step",
      metric="max over 20 000 steps of |E_n/E_0 − 1| for the undamped FE track of 9 sleepers (ldv-reference, Euler, "
             "2 elements per span, 79 DOFs) from a random start, at Δt = 4·(2/ω_max) (four times beyond the explicit limit)",
      tolerance_reason="1e-9: exact in exact arithmetic; the band-Cholesky solves lose about 1e-13 per step relative to "
                       "the state, accumulating like a random walk to ~1e-11 after 2e4 steps")
def newmark_energy():
    from solvers.track.integrate import stability_limit
    from solvers.track.newmark import integrate_newmark
    tm = _free_track()
    n = tm.n_dof
    w, dtc = stability_limit(tm.M, tm.K)
    dt = 4 * dtc
    rng = np.random.default_rng(0)
    q0 = 1e-4 * rng.standard_normal(n)
    out = integrate_newmark(tm.M, tm.K, sp.csr_matrix((n, n)), np.zeros(n), q0, dt, 20000,
                            rec_idx=np.arange(n), n_rail=2 * tm.n_nodes)
    q, v = out["rec"], out["rec_v"]
    E = 0.5 * np.einsum("ij,j,ij->i", v, tm.M, v) + 0.5 * np.einsum("ij,ij->i", q, (tm.K @ q.T).T)
    err = float(np.max(np.abs(E / E[0] - 1)))
    return CaseOutcome(computed=err, reference=0.0, error=err, tolerance=1e-9, unit="-", error_kind="absolute",
                       details={"dt [s]": dt, "omega_max*dt": w * dt, "n_dof": n})


@case("newmark-second-order", title="Newmark (γ = ½, β = ¼) is second order",
      source="Hughes (2000), §9.1: the average-acceleration method is second-order accurate; exact reference: the "
             "modal solution q(t) = Φ·cos(Ωt)·Φᵀ·M·q₀ of the undamped track",
      metric="observed order log2(e(Δt)/e(Δt/2)), e the max-norm error of q at t = 0.02 s against the modal solution, "
             "start in the lowest 10 modes of the undamped 9-sleeper track, Δt = 1e-4 and 5e-5 s",
      tolerance_reason="±0.1 about 2: at ω·Δt ≤ 0.25 for the modes excited the next term of the error is (ωΔt)⁴ "
                       "smaller by (ωΔt)² ≈ 0.06")
def newmark_second_order():
    import scipy.linalg as sla

    from solvers.track.newmark import integrate_newmark
    tm = _free_track()
    n = tm.n_dof
    lam, phi = sla.eigh(tm.K.toarray(), np.diag(tm.M))
    c = np.zeros(n)
    c[:10] = 1e-4 / np.arange(1, 11)
    q0 = phi @ c
    T = 0.02
    exact = phi @ (c * np.cos(np.sqrt(lam) * T))
    errs = []
    for dt in (1e-4, 5e-5):
        out = integrate_newmark(tm.M, tm.K, sp.csr_matrix((n, n)), np.zeros(n), q0, dt, int(round(T / dt)),
                                rec_idx=np.arange(n), n_rail=2 * tm.n_nodes)
        errs.append(float(np.max(np.abs(out["rec"][-1] - exact))))
    order = math.log2(errs[0] / errs[1])
    return CaseOutcome(computed=order, reference=2.0, error=order - 2.0, tolerance=0.1, unit="-", error_kind="absolute",
                       details={"errors [m]": errs, "max omega*dt": float(np.sqrt(lam[9]) * 1e-4)})


@functools.lru_cache(maxsize=1)
def _tradys_run():
    from solvers.presets.tradys import tradys
    from solvers.run import run
    return run(tradys())


def _closed_form_transfer(scenario, f):
    """H(f) = P/r = −Z/(1 + Z·α): the wheel's dynamic stiffness Z with the chain above, the rail point receptance α at x_w."""
    from solvers.rig.model import vehicle_chain
    from solvers.transfer.receptance import frequency_track, receptance
    a = scenario.analysis
    o = a.options
    tm = frequency_track(scenario.track, n_e=o.time_domain_elements, beam=o.beam, half_sleepers=int(a.half_length / scenario.track.sleeper.spacing),
                         absorber_length=o.absorber_length)
    alpha = receptance(tm, f, [a.position], [("r", "rail", a.position)], hysteretic=False)["r"][:, 0]  # the model the rig integrates
    ch = vehicle_chain(scenario.train.cars[0])
    H = np.empty(f.size, complex)
    for i, fi in enumerate(f):
        w = 2 * math.pi * fi
        D = ch.K.toarray() + 1j * w * ch.C.toarray() - w * w * np.diag(ch.M)
        Z = D[0, 0] - D[0, 1:] @ np.linalg.solve(D[1:, 1:], D[1:, 0]) if ch.M.size > 1 else D[0, 0]
        H[i] = -Z / (1 + Z * alpha[i])
    return H, alpha, ch


@case("rig-amplification-receptance", title="Rig force transfer (time domain) against the receptance coupling",
      source="independent frequency-domain solution of the same rig: P/r = −Z/(1 + Z·α), Z the dynamic stiffness of the "
             "wheel with bogie and car body above (eq 1), α the rail point receptance at x_w from the harmonic solve of the "
             "same track (solvers.transfer.receptance); receptance coupling as Grassie et al. (1982)",
      metric="RMS over 20–100 Hz of 20·log10(|H1|/|H_closed|), H1 = S_rP/S_rr of the tradys preset run (4 s, Welch 1 s Hann "
             "segments), dB",
      tolerance_reason="0.3 dB: the system is linear and noise-free (coherence ≈ 1), so H1 is exact up to the Hann window's "
                       "leakage on a 1 Hz grid (the transfer varies by < 1 dB per Hz here) and Newmark's period error "
                       "((ωΔt)²/12 = 3e-4 at 100 Hz); the absorbing ends act identically in both")
def rig_amplification_receptance():
    from solvers.presets.tradys import tradys
    res = _tradys_run()
    f = res.arrays["frequency"]
    H1 = res.arrays["rig.force_per_displacement.magnitude"]
    m = (f >= 20) & (f <= 100)
    Hc, _, _ = _closed_form_transfer(tradys(), f[m])
    dev = 20 * np.log10(H1[m] / np.abs(Hc))
    rms = float(np.sqrt(np.mean(dev ** 2)))
    return CaseOutcome(computed=rms, reference=0.0, error=rms, tolerance=0.3, unit="dB", error_kind="absolute",
                       details={"max_deviation [dB]": float(np.abs(dev).max()),
                                "min_coherence_20_100Hz": float(res.arrays["rig.force_per_displacement.coherence"][m].min())})


@case("rig-force-peak-50-60hz", title="Actuator-force amplification peaks in paper 004's 50–60 Hz band",
      source=f"{P004}, §6 and fig. 7(b): 'the excitation force by the actuator is amplified mainly from 50 Hz to 60 Hz', "
             "the unsprung mass on the track stiffness, a gently sloping convex (damped) transfer",
      metric="frequency of the peak of |H1|/(m_u·ω²) (actuator force per imposed displacement over the rigid-track inertia "
             "force of the unsprung mass) in 20–150 Hz for the tradys preset; absolute error from the band centre 55 Hz",
      tolerance_reason="±5 Hz: the paper gives a band, 50–60 Hz, not a value. With the preset's assumptions (pads 50 MN/m "
                       "from table 1, three ballast layers of 250 MN/m in series, 900 kg unsprung mass per rail) the static track "
                       "stiffness and the participating track mass put the peak where the details say; the ballast values are "
                       "assumed, so this checks that the assumed track is consistent with the paper's observation")
def rig_force_peak():
    from solvers.presets.tradys import tradys
    from solvers.transfer.receptance import peak_frequency
    res = _tradys_run()
    fp = res.metrics["amplification_peak_frequency [Hz]"]
    s = tradys()
    f = np.linspace(1.0, 150.0, 300)
    Hc, alpha, ch = _closed_form_transfer(s, f)
    mu = ch.M[0]
    A = np.abs(Hc) / (mu * (2 * math.pi * f) ** 2)
    fc = peak_frequency(f, A, 20, 150)
    Kt = 1 / abs(alpha[0])
    m_t = Kt / (2 * math.pi * fc) ** 2 - mu
    return CaseOutcome(computed=fp, reference=55.0, error=fp - 55.0, tolerance=5.0, unit="Hz", error_kind="absolute",
                       details={"closed-form peak [Hz]": fc, "static track stiffness K_t [N/m]": Kt,
                                "unsprung mass per rail [kg]": float(mu),
                                "sqrt(K_t/m_u)/2pi [Hz]": math.sqrt(Kt / mu) / (2 * math.pi),
                                "participating track mass K_t/(2pi f)^2 - m_u [kg]": m_t,
                                "peak amplification [-]": res.metrics["amplification_peak [-]"]})


@case("load-sensor-shortfall", title="Load-sensor channel falls short above 60 Hz",
      source=f"{P004}, §6: measured and simulated actuator force agree below 30 Hz, differ slightly at 30–50 Hz and "
             "significantly above 60 Hz because 'the response of load sensor comes short in higher frequency'; sensor "
             "model H(s) = ωn²/(s² + 2ζωn s + ωn²), fn = 60 Hz, ζ = 1/√2",
      metric="mean over 60–100 Hz of 10·log10(S_sensor/S_actuator) from the tradys run against the same mean of "
             "20·log10|H(f)|; the case fails (error = inf) unless the mean below 30 Hz is within 0.5 dB of 0",
      tolerance_reason="0.3 dB: the two PSDs are of the same record, the filter is linear, so their ratio is |H|² up to "
                       "Welch leakage across the sensor's slope (≈ 12 dB/octave over 1 Hz bins) and the bilinear warping "
                       "(< 0.01 dB at 100 Hz with fs = 10 kHz)")
def load_sensor_shortfall():
    from solvers.presets.tradys import tradys
    from solvers.rig.analysis import sensor_response
    res = _tradys_run()
    sh = res.metrics["load_sensor_shortfall_60_100Hz [dB]"]
    low = res.metrics["load_sensor_shortfall_0_30Hz [dB]"]
    f = res.arrays["frequency"]
    m = (f >= 60) & (f <= 100)
    ref = float(np.mean(20 * np.log10(np.abs(sensor_response(tradys().analysis.sensor, f[m])))))
    err = sh - ref if abs(low) <= 0.5 else math.inf
    return CaseOutcome(computed=sh, reference=ref, error=err, tolerance=0.3, unit="dB", error_kind="absolute",
                       details={"mean shortfall 1-30 Hz [dB]": low})


@case("rig-quasi-static", title="Rig and a slowly moving wheel give the same wheel load (quasi-static limit)",
      source=f"{P004}, §1–2: the actuator force 'is considered to equivalently correspond to the one due to a moving vehicle "
             "on a track irregularity'; here the rig (r = −e(x₀ + vt) imposed at x_w = 0) against the time-domain passage "
             "of the same quarter car over the same profile e(x) at v = 5 m/s (Hertz contact, tradys track)",
      metric="RMS over 1–4 s of the difference of the two wheel loads, both low-passed at 5 Hz (below the 8.6 Hz "
             "sleeper passing), relative to the RMS dynamic load of the moving wheel; profile of 2.5, 4 and 7 m waves "
             "(2, 1.5, 1 mm), Newmark Δt = 1e-3 s, Euler rail",
      tolerance_reason="1 %: what differs is the Hertz spring in series with the moving wheel (its deflection change "
                       "ΔP/k_H ≈ 4 µm against mm of input: 0.1 %), the track compliance at the fixed x_w against the moving "
                       "wheel's average over a span (a few % of the rail's share of r, itself ΔP/K_t ≈ 1 % of r), and the "
                       "sleeper-passing ripple left after the 8th-order 5 Hz low-pass (< 0.05 %)")
def rig_quasi_static():
    from scipy import signal

    from solvers.config import Car, Train
    from solvers.presets.tradys import tradys
    from solvers.rig.config import RigAnalysis
    from solvers.rig.model import simulate_rig
    from solvers.timeseries import RailProfile
    from solvers.track.config import TimeDomainOptions
    from solvers.track.timedomain import simulate
    v, T, run_in = 5.0, 4.0, 5.0
    x = np.arange(-70.0, 20.0, 0.01)
    ramp = np.clip((x + 4.0) / 2.0, 0, 1)
    e = ramp * sum(A * np.sin(2 * math.pi * (x + 4.0) / lam) for A, lam in ((2e-3, 2.5), (1.5e-3, 4.0), (1e-3, 7.0)))
    car = Car(name="quarter cars 15 m apart", length=64.0, bogie_distance=40.0, wheelbase=15.0, front_overhang=2.0,
              unsprung_mass=1800.0, sprung_mass=9600.0, primary_stiffness=2.4e6, primary_damping=30e3)
    base = tradys().model_copy(update=dict(train=Train(cars=[car]), speed=v))
    opts = TimeDomainOptions(dt=1e-3, f_max=50.0, integrator="newmark", beam="euler", run_in=run_in, duration=T)
    mov = simulate(base.model_copy(update=dict(rail_profile=RailProfile(position=x, elevation=e))), opts)
    keep = x >= -run_in
    rig = RigAnalysis(input="profile", profile=RailProfile(position=x[keep], elevation=e[keep]), duration=T, taper=0.0,
                      half_length=30.0, options=opts)
    rs = simulate_rig(base.model_copy(update=dict(analysis=rig)), rig)
    # the moving run removes the profile's mean, the rig its sampled part's mean: a constant offset of e only
    sos = signal.butter(8, 5.0, fs=1 / opts.dt, output="sos")
    pm = signal.sosfiltfilt(sos, mov.force[:, 0])
    pr = signal.sosfiltfilt(sos, rs.force)
    sel = mov.t >= 1.0
    dyn = float(np.std(pm[sel]))
    err = float(np.sqrt(np.mean((pr[sel] - pm[sel]) ** 2)) / dyn)
    return CaseOutcome(computed=err, reference=0.0, error=err, tolerance=0.01, unit="-", error_kind="absolute",
                       details={"rms dynamic load moving [N]": dyn, "static load [N]": float(mov.static_load[0]),
                                "rig static load [N]": rs.static_load})
