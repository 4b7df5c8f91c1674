"""Synthetic "truth world" for the diagnosis tests: a richer simulation than the diagnosis model.

What the diagnosis gets is only what a user has: the measured records, the reported speed, the
first-axle time of a wheel detector, a surveyed rail profile and the nominal scenario. This
module makes those from a world that differs from the diagnosis' own surrogate in kind:

- time domain, explicit (symplectic Euler) integration, one rail;
- Euler–Bernoulli rail of finite length by mass-normalised modes sin(nπx/L) up to 2.5 kHz
  (the Ritz approach of paper 002, eqs 1–6), on *discrete* rail seats: pad spring + damper,
  sleeper half-mass, ballast spring + damper (sleeper-passing excitation and the pinned–pinned
  mode exist here and not in the surrogate);
- nonlinear Hertz contact F = C_H·δ^(3/2) with loss of contact (paper 002 eq 8 constant);
- each wheel a two-mass quarter car (unsprung on the primary suspension to a sprung mass);
- random rail roughness (k^-3.5 spectrum, wavelengths 0.04–6 m, seeded); the user's "surveyed"
  profile samples it every 10 mm (laser trolley) with survey noise; it was taken
  before the joint dipped and the corrugation grew, so those are invisible to the diagnosis (paper 003's survey problem);
- sensor: sleeper acceleration at 4096 Hz after an anti-alias decimation, white noise;
- hidden causes implemented physically: wheel flat (haversine flat on one wheel, contact loss),
  dipped joint, corrugation below the survey resolution, baseplate resonance (rail – pad –
  baseplate mass – pad – sleeper; same series stiffness, so static behaviour is unchanged) or
  an unmodelled vehicle mode (30 % of the unsprung mass on its own lightly damped spring, a
  wheelset bending mode, which acts as an absorber: a dip) or a fastening component that
  carries the accelerometer (2 kg on its own spring, ζ = 0.03: the tests use this one),
  recording-chain low-pass (causal digital Butterworth), ballast stiffness factor, damping
  factor, voided sleeper under the sensor (bilinear ballast contact after a gap), wrong
  reported speed; and one cause outside the catalogue (a loose component rattling at random
  times, not tied to axles).

Sign convention: displacements downward positive inside; the recorded acceleration is upward
positive, as the diagnosis model.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field

import numba
import numpy as np
from scipy import signal

from solvers.config import (Ballast, Car, Contact, Rail, RailPad, Scenario,
                            Sensor, Sleeper, Track, Train)
from solvers.contact.hertz import hertz_constant_paper002
from solvers.timeseries import RailProfile, TimeSeries

#: The names this module is imported under: ``truth_world`` (tests/diagnosis put their folder on
#: sys.path, as do benchmarks/ and examples/) and ``tests.diagnosis.truth_world`` (tests/e2e).
#: Whichever comes first is registered under both, so a process holds one module: the compiled
#: loop (_integrate) is compiled once per process, not once per name (2.3 CPU-s each), its
#: dataclasses are one class, and numba's cache can be used: a cached kernel rebuilds its
#: environment by the module name it was compiled under, which then exists in every process
#: that imports this file (without it, an e2e worker loading the kernel cached by a diagnosis
#: worker failed with ModuleNotFoundError 'truth_world', commit 39e8d35).
_NAMES = ("truth_world", "tests.diagnosis.truth_world")
for _name in _NAMES:
    sys.modules.setdefault(_name, sys.modules[__name__])

FS = 4096.0           # sensor sample rate [Hz]
SUB = 8               # integration steps per output sample (dt = 1/(8·4096) s = 30.5 µs)
F_MODES = 2500.0      # highest rail mode kept [Hz]
J = 30                # sleepers each side of the sensor sleeper
G = 9.80665


def nominal_scenario(speed: float = 20.0) -> Scenario:
    """The site as the user believes it to be (UIC 60 on concrete sleepers, a light car)."""
    track = Track(
        rail=Rail(name="UIC60", second_moment=3.055e-5, area=7.67e-3),
        pad=RailPad(stiffness=1.5e8, damping=3.0e4),
        sleeper=Sleeper(mass=280.0, spacing=0.6),
        ballast=Ballast(stiffness=6.0e7, damping=6.0e4),
    )
    car = Car(length=12.5, bogie_distance=8.0, wheelbase=1.8, front_overhang=1.35,
              unsprung_mass=1200.0, sprung_mass=6000.0, primary_stiffness=1.2e6,
              primary_damping=2.0e4)
    return Scenario(name="truth-world site", track=track, train=Train(cars=[car]),
                    contact=Contact(wheel_radius=0.45, model="paper002"), speed=speed,
                    sensors=[Sensor(name="sleeper0", location="sleeper", x=0.0, fs=FS)])


@dataclass
class Hidden:
    """What the truth world hides (all optional; defaults: the nominal site)."""

    ballast_factor: float = 1.0
    damping_factor: float = 1.0
    flat: tuple | None = None            # (axle, length [m], phase [m])
    joint: tuple | None = None           # (position [m], depth [m], half-length [m])
    corrugation: tuple | None = None     # (wavelength [m], amplitude [m])
    baseplate_hz: float | None = None    # baseplate resonance [Hz] (heavy: alters the whole track)
    vehicle_mode_hz: float | None = None # unmodelled wheelset bending mode [Hz] (an absorber: a dip)
    fastening_hz: float | None = None    # resonance of the fastening component carrying the sensor [Hz]
    sensor_fc: float | None = None       # recording chain low-pass corner [Hz]
    sensor_order: int = 2
    hanging_gap: float | None = None     # void under the sensor sleeper [m]
    speed_factor: float = 1.0            # true speed / reported speed
    rattle: bool = False                 # out of catalogue: loose component rattling
    roughness_rms: float = 0.5e-3        # [m] (wavelengths 0.03–6 m)
    noise_fraction: float = 0.03         # sensor noise RMS / signal RMS
    extra: dict = field(default_factory=dict)


def _baseplate_mass(k1, k2, m_s, k_b, f_target):
    """Baseplate mass [kg] that puts the baseplate–sleeper mode at f_target [Hz].

    Two masses (baseplate m on k1 under a rail taken as fixed, sleeper m_s on k_b) coupled by
    k2: the higher eigenfrequency of [[k1+k2, −k2], [−k2, k2+k_b]] with masses (m, m_s) is the
    resonance the sensor sees (the rail is stiff and heavy by comparison at these frequencies).
    """
    def f_high(m):
        K = np.array([[k1 + k2, -k2], [-k2, k2 + k_b]])
        Mi = np.diag([1 / math.sqrt(m), 1 / math.sqrt(m_s)])
        w2 = np.linalg.eigvalsh(Mi @ K @ Mi)
        return math.sqrt(w2[-1]) / (2 * math.pi)
    from scipy.optimize import brentq
    return brentq(lambda m: f_high(m) - f_target, 0.5, 5000.0)


def roughness(rng, x, rms, lmin=0.04, lmax=6.0):
    """Random profile r(x) [m]: a k^-3.5 PSD between lmin and lmax that rolls off as k^-5.5
    at wavelengths shorter than lmin (a real rail has roughness down to millimetres, ISO 3095;
    a spectrum cut off at lmin put a cliff of tens of dB into every passage's spectrum at
    v/lmin, which no smooth roughness spectrum — the diagnosis' estimate — can follow)."""
    n = x.size
    dx = x[1] - x[0]
    k = np.fft.rfftfreq(n, dx)
    A = np.zeros(k.size)
    ok = k >= 1 / lmax
    A[ok] = k[ok] ** -1.75 * np.where(k[ok] > 1 / lmin, (k[ok] * lmin) ** -1.0, 1.0)
    Z = A * (rng.standard_normal(k.size) + 1j * rng.standard_normal(k.size))
    r = np.fft.irfft(Z, n)
    return r * rms / np.std(r)


def simulate_passage(scn: Scenario, hidden: Hidden, reported_speed: float, seed: int):
    """Simulate one passage; return (records, first_axle_time, profile, truth-info).

    The rail roughness is a property of the site and the same for every passage (seed of the
    site in ``hidden.extra['site_seed']``, default 1234); noise and rattles use ``seed``.
    """
    rng_site = np.random.default_rng(hidden.extra.get("site_seed", 1234))
    rng = np.random.default_rng(seed)
    tr, car = scn.track, scn.train.cars[0]
    EI = tr.rail.E * tr.rail.second_moment
    m_r = tr.rail.mass_per_length
    s = tr.sleeper.spacing
    k_p, c_p = tr.pad.stiffness, tr.pad.damping * hidden.damping_factor
    m_s = tr.sleeper.mass / 2
    k_b = tr.ballast.stiffness * hidden.ballast_factor
    c_b = tr.ballast.damping * hidden.damping_factor
    m1, m2 = car.unsprung_mass / 2, car.sprung_mass / 2
    k2, c2 = car.primary_stiffness / 2, car.primary_damping / 2
    C_H = hertz_constant_paper002(scn.contact.wheel_radius)
    R = scn.contact.wheel_radius
    v = reported_speed * hidden.speed_factor
    axles = np.asarray(scn.train.axle_positions())
    nw = axles.size

    # track
    Xs = np.arange(-J, J + 1) * s
    Xa, Xb = Xs[0] - s / 2, Xs[-1] + s / 2
    L = Xb - Xa
    cEI = math.sqrt(EI / m_r)
    nmax = int(L / math.pi * math.sqrt(2 * math.pi * F_MODES / cEI))
    nn = np.arange(1, nmax + 1)
    om_n = (nn * math.pi / L) ** 2 * cEI
    zeta_r = 0.005
    norm = math.sqrt(2 / (m_r * L))
    Phi_s = norm * np.sin(np.outer(Xs - Xa, nn * math.pi / L))      # (ns, nm)
    ns = Xs.size
    j0 = J                                                          # sensor sleeper index

    # site roughness on a fine grid
    xg = np.arange(Xa - 5, Xb + 5, 0.005)
    rg = roughness(rng_site, xg, hidden.roughness_rms)
    if hidden.joint is not None:
        xj, dj, hj = hidden.joint
        rg -= dj * np.clip(1 - np.abs(xg - xj) / hj, 0, None)
    if hidden.corrugation is not None:
        lc, ac = hidden.corrugation
        ph = hidden.extra.get("corr_phase", 0.7)
        rg += ac * np.sin(2 * np.pi * xg / lc + ph)

    # timing: front axle starts so that the rear axle is 2 m inside the rail
    margin = 2.0
    X_front0 = Xa + margin + axles[-1]
    X_front_end = Xb - margin
    T = (X_front_end - X_front0) / v
    dt = 1 / (FS * SUB)
    nsteps = int(T / dt)
    t_first = (0.0 - X_front0) / v                                  # front axle at the sensor

    # baseplate (unmodelled resonance): split pad k1 = k2 = 2 k_p, mass from the frequency
    bp = hidden.baseplate_hz is not None
    if bp:
        kb1 = kb2 = 2 * k_p
        cb1 = cb2 = 0.5 * c_p          # lightly damped elastomer baseplate pads (ζ ≈ 0.05)
        m_bp = _baseplate_mass(kb1, kb2, m_s, k_b, hidden.baseplate_hz)
    # state
    qd = np.zeros(nmax); usd = np.zeros(ns); ubd = np.zeros(ns)
    kbal = np.full(ns, k_b); cbal = np.full(ns, c_b)
    # absorbing ends: ten times the pad damping over the last 3 m (an endless rail, no echoes)
    ends = np.abs(Xs) > (J * s - 3.0)
    c_p = np.where(ends, 10 * tr.pad.damping, c_p).astype(float)   # fixed absorber (stable for any factor)
    gap = np.zeros(ns)
    voidless = np.ones(ns, bool)
    if hidden.hanging_gap is not None:
        gap[j0] = hidden.hanging_gap
        voidless[j0] = False
    # flat
    flat_axle = None
    if hidden.flat is not None:
        flat_axle, fl_len, fl_phase = hidden.flat
        fl_depth = fl_len ** 2 / (16 * R)
        Cw = 2 * math.pi * R
    kn = nn * math.pi / L
    tt = np.arange(nsteps) * dt
    # precompute irregularity under each wheel
    Xw_all = X_front0 - axles[:, None] + v * tt[None, :]           # (nw, nsteps)
    r_all = np.interp(Xw_all, xg, rg)
    if flat_axle is not None:
        sw = np.mod(Xw_all[flat_axle] + 20.0 - fl_phase, Cw)
        inside = sw < fl_len
        r_all[flat_axle] -= np.where(inside, 0.5 * fl_depth * (1 - np.cos(2 * np.pi * sw / fl_len)), 0)
    # static equilibrium at t = 0 (no start-up transient): every wheel carries Q
    Q = (m1 + m2) * G
    k_eff = np.where(gap > 0, 0.0, k_p * kbal / (k_p + kbal))
    Phi_w0 = norm * np.sin(np.outer(Xw_all[:, 0] - Xa, kn))
    Kst = np.diag(om_n ** 2) + Phi_s.T @ (k_eff[:, None] * Phi_s)
    q = np.linalg.solve(Kst, Phi_w0.T @ np.full(nw, Q))
    wr_s0 = Phi_s @ q
    F0 = k_eff * wr_s0
    us = np.where(gap > 0, wr_s0, F0 / np.maximum(kbal, 1e-30))
    ub = wr_s0 - F0 / (2 * k_p)
    delta0 = (Q / C_H) ** (2.0 / 3.0)
    u1 = Phi_w0 @ q + delta0 - r_all[:, 0]
    u2 = u1 + m2 * G / k2
    dr = (r_all[:, 1] - r_all[:, 0]) / dt
    u1d = -dr.copy(); u2d = np.zeros(nw)
    # unmodelled vehicle mode: a share of the unsprung mass on its own spring (wheelset
    # bending), lightly damped; the total unsprung mass and static load are unchanged
    if hidden.vehicle_mode_hz is not None:
        m3 = 0.3 * m1
        k3 = m3 * (2 * math.pi * hidden.vehicle_mode_hz) ** 2
        c3 = 2 * 0.03 * math.sqrt(k3 * m3)
    else:
        m3, k3, c3 = 1e-6 * m1, 1.0, 0.0
    m1w = m1 - m3
    u3 = u1 + m3 * G / k3
    u3d = u1d.copy()
    # unmodelled component resonance: the accelerometer sits on a fastening component (2 kg
    # on its own spring to the sensor sleeper, ζ = 0.03): light, so no feedback on the track
    fm = hidden.fastening_hz is not None
    if fm:
        mf = 2.0
        kf = mf * (2 * math.pi * hidden.fastening_hz) ** 2
        cf = 2 * 0.03 * math.sqrt(kf * mf)
        uf, ufd = float(us[j0]), 0.0
    if not bp:
        kb1 = kb2 = cb1 = cb2 = m_bp = 1.0
    if not fm:
        mf = kf = cf = 1.0
        uf, ufd = 0.0, 0.0
    acc, disp = _integrate(Xw_all, r_all, Xa, norm, kn, Phi_s, 2 * zeta_r * om_n, om_n ** 2, dt, C_H,
                           q, qd, us, usd, ub, ubd, u1, u1d, u2, u2d, u3, u3d,
                           k_p, c_p, kbal, cbal, gap, voidless, m_s, k2, c2, k3, c3, m1w, m2, m3, G,
                           bp, kb1, kb2, cb1, cb2, m_bp, fm, mf, kf, cf, float(uf), float(ufd), j0)
    # recording chain: anti-alias decimation to FS, optional low-pass, noise
    a = signal.decimate(acc, SUB, ftype="fir", zero_phase=True)
    i0 = int(0.02 * FS)                                             # drop the filter edge
    a = a[i0:]
    t0 = i0 / FS
    if hidden.sensor_fc is not None:
        sos = signal.butter(hidden.sensor_order, hidden.sensor_fc, fs=FS, output="sos")
        a = signal.sosfilt(sos, a)
    if hidden.rattle:
        nt = a.size
        for _ in range(6):
            tc = rng.uniform(0.1, nt / FS - 0.1)
            f0 = rng.uniform(120, 300)
            tl = np.arange(nt) / FS - tc
            env = np.where(tl >= 0, np.exp(-tl / 0.02), 0.0)
            a = a + 4.0 * np.std(a) * env * np.sin(2 * np.pi * f0 * tl)
    a = a + hidden.noise_fraction * np.std(a) * rng.standard_normal(a.size)
    rec = TimeSeries(channel="sleeper0", quantity="acceleration", unit="m/s^2", fs=FS,
                     t0=t0, data=a)
    # surveyed profile: a trolley survey made before the joint dipped and the corrugation
    # grew: laser trolley, every 10 mm, survey noise 1 µm, ±15 m around the sensor
    rs = roughness_only(rng_site_seed=hidden.extra.get("site_seed", 1234), xg=xg,
                        rms=hidden.roughness_rms)
    xp = np.arange(-15.0, 15.0 + 1e-9, 0.01)
    zp = np.interp(xp, xg, rs) + 1e-6 * rng.standard_normal(xp.size)
    prof = RailProfile(position=xp, elevation=zp)
    return [rec], t_first, prof, {"true_speed": v, "t_first": t_first,
                                  "sleeper_displacement": disp[::SUB][i0:]}


@numba.njit(cache=True)  # cached (tests/diagnosis/__pycache__): the two names of this module are one module (_NAMES)
def _integrate(Xw_all, r_all, Xa, norm, kn, Phi_s, twozo, om2, dt, C_H,
               q, qd, us, usd, ub, ubd, u1, u1d, u2, u2d, u3, u3d,
               k_p, c_p, kbal, cbal, gap, voidless, m_s, k2, c2, k3, c3, m1w, m2, m3, G,
               bp, kb1, kb2, cb1, cb2, m_bp, fm, mf, kf, cf, uf, ufd, j0):
    """The time loop of :func:`simulate_passage` (symplectic Euler), compiled: the same
    equations step by step as the NumPy loop it replaced (which took ~50 s per passage, a
    third of each world-1 diagnosis test); sums run in a fixed order, so a result differs from
    that loop's only by rounding. Returns the recorded acceleration (upward positive) and the
    sensor sleeper's displacement at every step. The state arrays are advanced in place."""
    nw, nsteps = Xw_all.shape
    ns, nm = Phi_s.shape
    acc = np.zeros(nsteps)
    disp = np.zeros(nsteps)
    Phi_w = np.empty((nw, nm))
    wr_s = np.empty(ns); wrd_s = np.empty(ns); F_top = np.empty(ns); F_low = np.empty(ns)
    ubdd = np.empty(ns); usdd = np.empty(ns); Fc = np.empty(nw); qdd = np.empty(nm)
    for i in range(nsteps):
        for w in range(nw):
            x = Xw_all[w, i] - Xa
            for n in range(nm):
                Phi_w[w, n] = norm * math.sin(x * kn[n])
        for j in range(ns):
            a = 0.0
            b = 0.0
            for n in range(nm):
                a += Phi_s[j, n] * q[n]
                b += Phi_s[j, n] * qd[n]
            wr_s[j] = a
            wrd_s[j] = b
        for w in range(nw):
            a = 0.0
            for n in range(nm):
                a += Phi_w[w, n] * q[n]
            d = u1[w] - a + r_all[w, i]
            Fc[w] = C_H * max(d, 0.0) ** 1.5
        for j in range(ns):
            if bp:
                F_top[j] = kb1 * (wr_s[j] - ub[j]) + cb1 * (wrd_s[j] - ubd[j])   # on rail, up
                F_low[j] = kb2 * (ub[j] - us[j]) + cb2 * (ubd[j] - usd[j])
                ubdd[j] = (F_top[j] - F_low[j]) / m_bp
            else:
                F_top[j] = k_p * (wr_s[j] - us[j]) + c_p[j] * (wrd_s[j] - usd[j])
                F_low[j] = F_top[j]
            pen = us[j] - gap[j]
            # preloaded ballast stays in contact; a voided sleeper's ballast has no preload: it
            # pushes, never pulls (unilateral Kelvin–Voigt contact; the damper alone would
            # otherwise hold a rebounding sleeper down)
            if voidless[j] or pen > 0:
                Fb = kbal[j] * pen + cbal[j] * usd[j]
            else:
                Fb = 0.0
            if not voidless[j]:
                Fb = max(Fb, 0.0)
            usdd[j] = (F_low[j] - Fb) / m_s
        for n in range(nm):
            a = 0.0
            for w in range(nw):
                a += Phi_w[w, n] * Fc[w]
            b = 0.0
            for j in range(ns):
                b += Phi_s[j, n] * F_top[j]
            qdd[n] = a - b - twozo[n] * qd[n] - om2[n] * q[n]
        for n in range(nm):
            qd[n] += dt * qdd[n]
            q[n] += dt * qd[n]
        for j in range(ns):
            usd[j] += dt * usdd[j]
            us[j] += dt * usd[j]
            if bp:
                ubd[j] += dt * ubdd[j]
                ub[j] += dt * ubd[j]
        for w in range(nw):
            Fsusp = k2 * (u2[w] - u1[w]) + c2 * (u2d[w] - u1d[w])
            F3 = k3 * (u3[w] - u1[w]) + c3 * (u3d[w] - u1d[w])
            u1dd = (m1w * G + Fsusp + F3 - Fc[w]) / m1w
            u2dd = (m2 * G - Fsusp) / m2
            u3dd = (m3 * G - F3) / m3
            u1d[w] += dt * u1dd
            u1[w] += dt * u1d[w]
            u2d[w] += dt * u2dd
            u2[w] += dt * u2d[w]
            u3d[w] += dt * u3dd
            u3[w] += dt * u3d[w]
        if fm:
            Ff = kf * (uf - us[j0]) + cf * (ufd - usd[j0])
            ufdd = -Ff / mf
            ufd += dt * ufdd
            uf += dt * ufd
            acc[i] = -ufdd
        else:
            acc[i] = -usdd[j0]
        disp[i] = us[j0]
    return acc, disp


def roughness_only(rng_site_seed, xg, rms):
    """The site roughness alone (what a survey would see, without the hidden defects)."""
    return roughness(np.random.default_rng(rng_site_seed), xg, rms)


def make_passages(hidden: Hidden, speeds=(18.0, 24.0), seed: int = 0, detector=True):
    """Measured passages as a user would upload them (dicts for ``DiagnosisInput``)."""
    scn = nominal_scenario(speeds[0])
    out = []
    for i, vr in enumerate(speeds):
        recs, t_first, prof, info = simulate_passage(scn, hidden, vr, seed * 101 + i)
        out.append({"records": recs, "reported_speed": vr,
                    "first_axle_time": t_first if detector else None, "rail_profile": prof})
    return scn, out


def write_passage_files(directory, passages, name="passage{i}.csv", profile_name="profile.csv"):
    """Write truth-world passages as a user's files: one CSV per passage (time column and the
    record's channel, units in the header) and the surveyed rail profile of the first passage.

    ``name`` is formatted with ``i`` (the passage index) and ``speed`` (its reported speed).
    Returns (list of passage paths, profile path).
    """
    from pathlib import Path
    directory = Path(directory)
    files = []
    for i, p in enumerate(passages):
        rec = p["records"][0]
        t = rec.t0 + np.arange(rec.data.size) / rec.fs
        f = directory / name.format(i=i, speed=p["reported_speed"])
        f.write_text(f"time [s],{rec.channel} [m/s^2]\n"
                     + "\n".join(f"{a:.9g},{b:.9g}" for a, b in zip(t, rec.data)) + "\n")
        files.append(f)
    prof = passages[0]["rail_profile"]
    pf = directory / profile_name
    pf.write_text("position [m],elevation [m]\n"
                  + "\n".join(f"{x:.9g},{z:.9g}" for x, z in zip(prof.position, prof.elevation)) + "\n")
    return files, pf
