"""One passage of world 2: the finite FE track of ``solvers.track`` with the hidden effects.

Physics (what differs from the diagnosis surrogate and from world 1, docs/diagnosis_world2.md):

* ``solvers.track.timedomain.simulate``: Timoshenko FE rail (4 elements per 0.65 m span),
  discrete rail seats (pad, half sleeper, ballast), graded absorbing ends, nonlinear Hertz
  contact with loss of contact, its compiled explicit (leapfrog) kernel at Δt = 1/(m·fs) ≈ 2e-5 s
  (below 0.9 × the kernel's own stability limit, which ``simulate`` checks);
* per-sleeper support scatter (lognormal, CoV 20 % ballast, 10 % pad; assumed, of the order of
  the sleeper-to-sleeper scatter that track-stiffness measurements show), a site property;
* full cars: body bounce/pitch on two bogies on four wheelsets per car, two car types;
* the rail elevation of :mod:`.site` (random, contact-patch filtered) plus the track defects,
  as a dense ``rail_profile`` of the FE scenario;
* hidden track effects as FE inputs: ballast factor, damping factor, voided sleeper under the
  sensor (``defects.hanging_sleepers``: unilateral ballast after a gap), dipped joints every
  rail length, corrugation; wheel flat (``defects.wheel_flats``, rounded, on one wheel);
  speed error (the FE runs at the true speed, the user is told another);
* sensor-side effects at the model rate, on the sensor's own motion (light sensors: no
  feedback on the track): a resonant mount (base-excited SDOF, H = (2ζωs + ω²)/(s² + 2ζωs + ω²)),
  a loose magnet-mounted rail accelerometer (unilateral contact with preload: it lifts off when
  the rail accelerates downward faster than (magnet pull)/m + g, and chatters back).

Sign: the FE model is downward positive; every acceleration leaving this module is UPWARD
positive (what the user's files state unless the case says otherwise).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy import signal

from solvers.timeseries import RailProfile
from solvers.track import timedomain as td
from solvers.track.config import Defects, HangingSleeper, SupportChange, TimeDomainOptions, WheelFlat
from solvers.track.model import build_track

from . import site as st

G = 9.80665
DT_MAX = 2.0e-5          # [s] model step bound (the kernel's limit is ~3e-5 s on this track)
T_CROP = 0.2             # [s] start of the record after the simulation start (start-up settles)
X_SITE = (-140.0, 180.0)  # [m] extent of the site's rail description (covers every passage's track)


@dataclass
class Effects:
    """Hidden effects of one case (None/1.0: absent). Units SI."""

    ballast_factor: float = 1.0
    damping_factor: float = 1.0
    flat: dict | None = None            # axle, length_m, phase_m
    joints: dict | None = None          # spacing_m, offset_m (nearest joint to the sensor), depth_m, half_length_m
    corrugation: dict | None = None     # wavelength_m, amplitude_m
    hanging: dict | None = None         # gap_fraction (of the static deflection of the voided seat)
    mount: dict | None = None           # frequency_hz, damping_ratio (sleeper sensor)
    bandwidth: dict | None = None       # corner_frequency_hz, order (both channels)
    speed_factor: float = 1.0           # true speed / reported speed
    drift: dict | None = None           # channel, ratio (drift RMS / channel RMS)
    rattle: dict | None = None          # channel, rate_hz, ratio
    loose: dict | None = None           # threshold_fraction (lift-off acceleration / peak rail acceleration)

    def as_dict(self):
        return asdict(self)


@dataclass
class Site:
    """What a site is, the same for every passage of a case: rail elevation, support scatter."""

    seed: int
    level_offset_db: float
    effects: Effects
    x: np.ndarray = field(repr=False, default=None)
    z_contact: np.ndarray = field(repr=False, default=None)    # what the wheel sees (patch-filtered) [m, up]
    z_rail: np.ndarray = field(repr=False, default=None)       # the rail's running surface (what a trolley sees) [m, up]
    joint_positions: np.ndarray = field(default=None)
    ballast_scatter: dict = field(default_factory=dict)        # sleeper number -> factor
    pad_scatter: dict = field(default_factory=dict)


def make_site(seed: int, effects: Effects, level_offset_db: float | None = None) -> Site:
    rng = np.random.default_rng([seed, 2])
    lvl = float(rng.uniform(0.0, 8.0)) if level_offset_db is None else float(level_offset_db)
    x = np.arange(X_SITE[0], X_SITE[1], st.DX)
    z = st.random_elevation(rng, x, lvl)
    jp = np.zeros(0)
    if effects.joints:
        J = effects.joints
        jp = np.arange(J["offset_m"] - 40 * J["spacing_m"], X_SITE[1], J["spacing_m"])
        jp = jp[(jp > X_SITE[0] + 1) & (jp < X_SITE[1] - 1)]
        for p in jp:
            near = np.abs(x - p) < J["half_length_m"]
            z[near] += st.joint_dip(x[near], p, J["depth_m"], J["half_length_m"])
    if effects.corrugation:
        C = effects.corrugation
        z = z + C["amplitude_m"] * np.sin(2 * math.pi * x / C["wavelength_m"] + float(rng.uniform(0, 2 * math.pi)))
    ks = np.arange(-300, 301)
    bs = np.exp(0.2 * rng.standard_normal(ks.size) - 0.5 * 0.2 ** 2)
    ps = np.exp(0.1 * rng.standard_normal(ks.size) - 0.5 * 0.1 ** 2)
    return Site(seed=seed, level_offset_db=lvl, effects=effects, x=x, z_contact=st.contact_filter(z), z_rail=z,
                joint_positions=jp, ballast_scatter=dict(zip(ks.tolist(), bs)), pad_scatter=dict(zip(ks.tolist(), ps)))


def true_scenario(site: Site, speed: float, consist: str, fs: float, duration: float, run_in: float, dt: float):
    """The FE scenario of the truth (FE options included); returns (scenario, options, hanging gap [m] or None)."""
    e = site.effects
    nom = st.nominal_scenario(speed, fs)
    train, R = st.true_train(consist)
    tr = nom.track
    track = tr.model_copy(update=dict(
        ballast=tr.ballast.model_copy(update=dict(stiffness=tr.ballast.stiffness * e.ballast_factor,
                                                  damping=tr.ballast.damping * e.damping_factor)),
        pad=tr.pad.model_copy(update=dict(damping=tr.pad.damping * e.damping_factor))))
    opts = TimeDomainOptions(dt=dt, duration=duration, run_in=run_in, n_sleepers_recorded=1, f_max=2000.0,
                             margin_length=20.0, absorber_length=12.0, beam="timoshenko", integrator="explicit")
    prof = RailProfile.model_construct(position=site.x, elevation=site.z_contact)
    scn = nom.model_copy(update=dict(track=track, train=train, speed=speed, rail_profile=prof,
                                     contact=nom.contact.model_copy(update=dict(wheel_radius=R))))
    geo = td.geometry(scn, opts)
    d = tr.sleeper.spacing
    changes = [SupportChange(start=k * d - 0.05, end=k * d + 0.05, ballast_factor=float(site.ballast_scatter[k]),
                             pad_factor=float(site.pad_scatter[k]))
               for k in range(geo.k_first, geo.k_last + 1)]
    flats = []
    if e.flat:
        flats = [WheelFlat(axle=e.flat["axle"], length=e.flat["length_m"], shape="rounded", phase=e.flat["phase_m"])]
    gap = None
    hang = []
    if e.hanging:
        # the void is a site property: sized on the heaviest car type (M) whatever train passes
        gap = e.hanging["gap_fraction"] * voided_seat_deflection(scn.model_copy(update=dict(
            defects=Defects(support_changes=changes), train=st.true_train("MM")[0])), geo, opts)
        hang = [HangingSleeper(sleeper=0, gap=gap)]
    scn = scn.model_copy(update=dict(defects=Defects(support_changes=changes, wheel_flats=flats, hanging_sleepers=hang)))
    return scn, opts, gap


def voided_seat_deflection(scn, geo, opts) -> float:
    """Static deflection [m] of the sleeper under the sensor, voided (no ballast), under the train's heaviest wheel at x = 0."""
    from solvers.track.model import build_vehicles
    tm = build_track(scn.track, geo.k_first, geo.k_last, n_e=opts.n_elements_per_span, beam=opts.beam,
                     defects=scn.defects.model_copy(update=dict(hanging_sleepers=[HangingSleeper(sleeper=0, gap=1.0)])))
    P = float(build_vehicles(scn.train).static_load.max())
    idx, N = tm.rail_shape(np.array([0.0]))
    rhs = np.zeros(tm.n_dof)
    np.add.at(rhs, idx.ravel(), (N * P).ravel())
    u = td._static_track(tm, rhs)
    return float(u[tm.sleeper_dof[tm.sleeper_index(0)]])


def passage_timing(speed: float, consist: str):
    """Run-in [m] and simulated duration [s]: the record holds the whole train with ≥ 0.4 s either side."""
    train, _ = st.true_train(consist)
    A = float(train.axle_positions()[-1])
    run_in = max(8.0, 0.6 * speed + T_CROP * speed)
    return run_in, (2 * run_in + A) / speed


def model_step(fs: float) -> tuple[float, int]:
    """Δt = 1/(m·fs) with the smallest integer m that keeps Δt ≤ DT_MAX."""
    m = int(math.ceil(1.0 / (fs * DT_MAX)))
    return 1.0 / (m * fs), m


def simulate_passage(site: Site, speed: float, consist: str, fs: float, seed: int):
    """Simulate one passage at the TRUE speed; return model-rate upward accelerations and what is known.

    Returns dict: dt, m (model steps per output sample), acc {channel: array [m/s², up]},
    t_first (time the first axle passes x = 0, from the simulation start [s]), info.
    """
    e = site.effects
    dt, m = model_step(fs)
    run_in, T = passage_timing(speed, consist)
    scn, opts, gap = true_scenario(site, speed, consist, fs, T, run_in, dt)
    sim = td.simulate(scn, opts, extra_rail_x=(0.0,))
    a_sl = -sim.acceleration("sleeper0")
    a_ra = -sim.acceleration("rail@0.0")
    rng = np.random.default_rng([seed, 7])
    if e.mount:
        a_sl = mount_filter(a_sl, dt, e.mount["frequency_hz"], e.mount["damping_ratio"])
    loose_info = None
    if e.loose:
        a_ra, loose_info = loose_sensor(a_ra, dt, e.loose["threshold_fraction"])
    P = sim.static_load
    F = sim.force
    info = dict(dt=dt, n_dof=sim.info["n_dof"], dt_limit=sim.dt_limit, run_in_m=run_in, duration_s=T,
                true_speed=speed, consist=consist, wheel_radius=float(scn.contact.wheel_radius),
                max_force_ratio=float(np.max(F / P[None, :])), contact_loss_fraction=float(np.mean(F <= 0)),
                hanging_gap_m=gap, loose=loose_info,
                axle_positions=[float(a) for a in scn.train.axle_positions()])
    del rng
    return dict(dt=dt, m=m, acc={"sleeper_accel": a_sl, "rail_accel": a_ra}, t_first=run_in / speed,
                info=info, force=F, static_load=P)


def mount_filter(a, dt, f_hz, zeta):
    """Absolute acceleration of a light sensor on a resonant mount (base-excited SDOF) from the base's."""
    w = 2 * math.pi * f_hz
    b, a_ = signal.bilinear([2 * zeta * w, w * w], [1.0, 2 * zeta * w, w * w], fs=1 / dt)
    return signal.lfilter(b, a_, a)


def loose_sensor(a_base, dt, threshold_fraction, mass=0.06, f_seat=3000.0, zeta=0.05):
    """A magnet-mounted accelerometer whose magnet has lost grip: unilateral seat with preload.

    Relative coordinate y = z_sensor − z_base (up positive), seat spring k (f_seat on the sensor mass
    m, ζ = 0.05) acting only in compression, a constant magnet pull F_m down. Lift-off when the base
    accelerates downward by more than a_th = F_m/m + g; a_th = max(g, threshold_fraction × peak |a_base|).
    Integrated by symplectic Euler at the model step. Returns (sensor acceleration, info).
    """
    peak = float(np.max(np.abs(a_base)))
    a_th = max(G, threshold_fraction * peak)
    k = mass * (2 * math.pi * f_seat) ** 2
    c = 2 * zeta * math.sqrt(k * mass)
    Fm = mass * (a_th - G)
    out, lift = _loose_loop(np.ascontiguousarray(a_base, float), dt, mass, k, c, Fm)
    return out, dict(threshold_m_s2=a_th, peak_base_m_s2=peak, lift_fraction=float(lift))


def _loose_loop(a_b, dt, m, k, c, Fm):
    from numba import njit

    @njit(cache=False)
    def run(a_b, dt, m, k, c, Fm, g):
        n = a_b.size
        y = -(Fm + m * g) / k
        yd = 0.0
        out = np.empty(n)
        nl = 0
        for i in range(n):
            F = 0.0
            if y < 0.0:
                F = -k * y - c * yd
                if F < 0.0:
                    F = 0.0
            else:
                nl += 1
            ydd = (F - Fm) / m - g - a_b[i]
            yd += dt * ydd
            y += dt * yd
            out[i] = ydd + a_b[i]
        return out, nl / n

    return run(a_b, dt, m, k, c, Fm, G)


def smooth_site(effects: Effects | None = None) -> Site:
    """A site with a perfectly smooth rail and uniform support (for the world's own checks)."""
    effects = effects or Effects()
    x = np.arange(X_SITE[0], X_SITE[1], st.DX)
    ks = range(-300, 301)
    return Site(seed=0, level_offset_db=-np.inf, effects=effects, x=x, z_contact=np.zeros_like(x),
                z_rail=np.zeros_like(x), joint_positions=np.zeros(0),
                ballast_scatter={k: 1.0 for k in ks}, pad_scatter={k: 1.0 for k in ks})
