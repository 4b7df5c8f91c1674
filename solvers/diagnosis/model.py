"""Fast forward model of the diagnosis: a moving-receptance surrogate of the passage.

The diagnosis fits candidate model extensions by least squares, which needs hundreds of
forward runs per cause; the time-domain discrete-sleeper model (``solvers.track``) and the
layered analytical model (``solvers.passage``) are too slow for that. This module is the
frequency-domain surrogate used inside the fits. One rail, vertical only, SI units.

Physics (all derived here; see docs/diagnosis.md)
--------------------------------------------------
Track: a rail (EI, m_r; Timoshenko: shear stiffness κGA and rotary inertia ρI of the
scenario's rail) on a continuous viscoelastic support equal to the discrete rail seat smeared
over the sleeper spacing ``s``: pad K_p = k_p + iωc_p in series with the sleeper half-mass m_s on
the ballast K_b = k_b + iωc_b,

    K_sup(ω) = K_p (K_b − ω² m_s) / (K_p + K_b − ω² m_s),   κ(ω) = K_sup/s − m_r ω²,

and the infinite beam's response to a harmonic point force F at distance x, w = F α_R(ω) N(x, ω).
Euler–Bernoulli rail (principal fourth root λ = (κ/4EI)^(1/4); the limit κ → k real gives the
Winkler beam, docs/references.md [Hetényi 1946]):

    w(x, ω) = F/(8 EI λ³) · e^{−λ|x|} (cos λ|x| + sin λ|x|) = F α_R(ω) N(x, ω).

Timoshenko rail (:func:`params_from` with beam='timoshenko', the diagnosis option
``rail_beam``; :func:`timoshenko_waves` has the derivation):
two decay constants γ₁, γ₂ from a quadratic in γ², N = c₁e^{−γ₁|x|} + c₂e^{−γ₂|x|}. The shear of
a 56 kg/m rail makes the track 3.5–5.7 % softer than the Euler beam at low frequency, which
moved the wheel–track (P2) resonance of world 2's nominal track by 2–3 % — what a ballast factor
of ~0.9 absorbed in the Euler surrogate — and 2–4 dB above 800 Hz (issue 10).

The sleeper below the loaded seat moves u_s = ρ(ω) w, ρ = K_p / (K_p + K_b − ω² m_s).

Contact: linearised Hertz k_c = 1.5 C_H^(2/3) Q^(1/3) with the constant of paper 002 eq 8
(``solvers.contact.hertz``). Wheel: unsprung m1 and sprung m2 on the primary suspension
K2 = k2 + iωc2, receptance α_W = 1/D_W, D_W = −ω² m1 + K2(−ω² m2)/(K2 − ω² m2) (one wheel: half
of the per-axle values of ``Car``). With δ = u_w − u_r + r (downward-positive displacements,
r the irregularity elevation, up-positive) the dynamic contact force of each wheel is

    F(ω) = R(ω) / (α_W(ω) + α_R(ω) + 1/k_c)                (moving-irregularity model)

where R(ω) is the spectrum of the irregularity under that wheel, r(x_k(t)).

Sensor: upward acceleration a = ω² u_down of the sleeper (or rail) at the sensor. The force of
wheel k acts at the moving distance x_k(t) from the sensor; the spatial factor is applied
band-wise: a(t) = Σ_b Re{N(x_k(t), ω_b) · z_b(t)}, z_b the analytic signal of
IFFT[B_b(ω) ω² ρ α_R F_k], with B_b a smooth partition of unity over half-octave bands centred
at ω_b (quasi-stationary approximation: the load moves slowly compared with the track waves).
N is complex: its phase is the travel time of the track waves from the load to the sensor
(2–4 ms at 1.5–2 m and 100 Hz). The magnitude |N| alone, used before, put the response of an
approaching or receding axle 2–3 ms early, and the nominal record's RMSD against the truth
world was 0.53 instead of 0.23. The static load Q adds the
quasi-static term −d²/dt² [Q ρ(0) α_R(0) N(x_k(t), 0)].

Model extensions (the candidate causes of the catalogue) enter as an :class:`Extension`.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from typing import Optional

import numpy as np
from scipy import linalg, signal
from scipy import fft as sp_fft
from scipy.fft import next_fast_len

from solvers.config import Scenario
from solvers.contact.hertz import hertz_constant_paper002, linearised_stiffness
from solvers.track.model import beam_element


#: One-sided PSD of the white roughness of :meth:`Forward.white_spectrum` [m²/(cycle/m)]: any
#: value (the response is linear in it); the diagnosis scales it to the fitted roughness.
S_WHITE = 1e-12


@dataclass(frozen=True)
class Params:
    """Surrogate parameters for one rail, SI (taken from a Scenario by :func:`params_from`)."""

    EI: float          # rail bending stiffness [N·m²]
    m_r: float         # rail mass per length [kg/m]
    k_p: float         # pad stiffness per rail seat [N/m]
    c_p: float         # pad damping per rail seat [N·s/m]
    m_s: float         # half sleeper mass per rail seat [kg]
    s: float           # sleeper spacing [m]
    k_b: float         # ballast stiffness per rail seat [N/m]
    c_b: float         # ballast damping per rail seat [N·s/m]
    m1: float          # unsprung mass per wheel [kg]
    m2: float          # sprung mass per wheel [kg]
    k2: float          # primary stiffness per wheel [N/m]
    c2: float          # primary damping per wheel [N·s/m]
    Q: float           # static wheel load [N]
    R: float           # wheel radius [m]
    k_c: float         # linearised contact stiffness [N/m]
    axles: tuple       # axle positions behind the first axle [m]
    kGA: float = math.inf   # rail shear stiffness κ·G·A [N] (inf: Euler–Bernoulli rail)
    rhoI: float = 0.0       # rail rotary inertia ρ·I per length [kg·m]


def params_from(s: Scenario, beam: str = "euler") -> Params:
    """Surrogate parameters from a scenario (one rail: per-axle vehicle values halved).

    ``beam``: 'euler' (Euler–Bernoulli rail, ``kGA`` infinite) or 'timoshenko' (the rail's
    κGA = shear_coefficient·G·A and ρI = density·I; DiagnosisOptions.rail_beam). Euler stays the
    default: the truth world of the tests (tests/diagnosis/truth_world.py) is an Euler rail, and
    its joint depth came out 3.4 % low with the Timoshenko surrogate (1.383 vs 1.432 mm, outside
    its 1-σ of 0.01 mm); world 2 (Timoshenko FE) is matched better by 'timoshenko'.
    """
    if beam not in ("euler", "timoshenko"):
        raise ValueError(f"rail beam theory {beam!r}: give 'euler' or 'timoshenko'")
    tr, car = s.track, s.train.cars[0]
    Q = car.static_axle_load / 2.0
    R = s.contact.wheel_radius
    k_c = float(linearised_stiffness(hertz_constant_paper002(R), Q))
    r = tr.rail
    return Params(EI=r.E * r.second_moment, m_r=r.mass_per_length,
                  k_p=tr.pad.stiffness, c_p=tr.pad.damping, m_s=tr.sleeper.mass / 2.0,
                  s=tr.sleeper.spacing, k_b=tr.ballast.stiffness, c_b=tr.ballast.damping,
                  m1=car.unsprung_mass / 2, m2=car.sprung_mass / 2,
                  k2=car.primary_stiffness / 2, c2=car.primary_damping / 2, Q=Q, R=R, k_c=k_c,
                  axles=tuple(float(a) for a in s.train.axle_positions()),
                  kGA=r.shear_coefficient * r.G * r.area if beam == "timoshenko" else math.inf,
                  rhoI=r.density * r.second_moment if beam == "timoshenko" else 0.0)


@dataclass(frozen=True)
class Extension:
    """Candidate model extensions; defaults reproduce the nominal model.

    speed : true train speed [m/s] (None: the reported speed) — ``speed_error``.
    t_first : time the first axle passes the sensor [s] (None: the passage's own) — alignment.
    ballast_factor : multiplier on the ballast stiffness [-] — ``foundation_stiffness``.
    damping_factor : multiplier on pad and ballast damping [-] — ``layer_damping``.
    unsprung_factor : multiplier on the wheel's unsprung mass [-] — a nuisance of every passage
        (the consist's cars are not the scenario's nominal car; it sets the wheel–track P2
        resonance, which a ballast factor would otherwise follow; docs/diagnosis.md).
    sensor_fc, sensor_order : Butterworth low-pass of the recording chain [Hz], [-] — ``sensor_bandwidth``.
    resonance : (f_r [Hz], ζ [-], g [-][, location]): transfer × (1 + g ω²/(ω_r² − ω² + 2iζω_rω))
        — ``unmodelled_resonance``; g = 1 is a light sensor on a resonant mount (base-excited SDOF:
        (ω_r² + 2iζω_rω)/(ω_r² − ω² + 2iζω_rω)). With a fourth element, the ``Passage.location``
        ('sleeper' or 'rail') of the only channel it acts on (a sensor mount is on one channel);
        without it, every channel (a track-side resonance).
    flats : ((axle, length [m], phase [m]), ...) — ``wheel_flat``; depth ℓ²/(16R), haversine shape.
    joints : ((position [m], depth [m], half-length [m][, spacing [m]]), ...) — ``rail_joint``;
        triangular dip; with a spacing L > 0, a series (jointed track): the same dip at
        position + jL for every integer j whose dip lies under the wheels (:func:`joint_positions`).
    corrugation : ((wavelength [m], amplitude [m], phase [rad]), ...) — ``corrugation``.
    hanging : (sleeper offset [-] (0 only), gap [m], unused [-]) — ``hanging_sleeper``.
    """

    speed: Optional[float] = None
    t_first: Optional[float] = None
    ballast_factor: float = 1.0
    damping_factor: float = 1.0
    unsprung_factor: float = 1.0
    sensor_fc: Optional[float] = None
    sensor_order: int = 2
    resonance: Optional[tuple] = None
    flats: tuple = ()
    joints: tuple = ()
    corrugation: tuple = ()
    hanging: Optional[tuple] = None

    def __post_init__(self):
        r = self.resonance
        if r is not None and (len(r) not in (3, 4) or (len(r) == 4 and r[3] not in RESONANCE_LOCATIONS)):
            raise ValueError(f"Extension.resonance = {r!r}: (f_r [Hz], zeta [-], g [-]) or with a fourth "
                             f"element, the channel location, one of {RESONANCE_LOCATIONS}")

    def merged(self, other: "Extension") -> "Extension":
        """Combine two extensions (``other`` wins on scalar fields it changes)."""
        d = {}
        base = Extension()
        for f in ("speed", "t_first", "ballast_factor", "damping_factor", "unsprung_factor", "sensor_fc",
                  "sensor_order", "resonance", "hanging"):
            v = getattr(other, f)
            d[f] = v if v != getattr(base, f) else getattr(self, f)
        for f in ("flats", "joints", "corrugation"):
            d[f] = tuple(getattr(self, f)) + tuple(getattr(other, f))
        return Extension(**d)


@dataclass(frozen=True)
class Passage:
    """What the forward model needs about one measured record."""

    fs: float                       # sample rate [Hz]
    n: int                          # number of samples [-]
    t0: float                       # time of the first sample [s]
    speed: float                    # reported speed [m/s]
    t_first: float                  # time the first axle passes the sensor [s]
    sensor_x: float = 0.0           # sensor position along the track [m]
    location: str = "sleeper"       # 'sleeper' or 'rail'
    profile_x: Optional[np.ndarray] = field(default=None, compare=False)  # [m], track coordinate
    profile_z: Optional[np.ndarray] = field(default=None, compare=False)  # elevation [m]



#: Centres of the bands of the spatial factor [Hz]: half-octave, 12.5 Hz – 1.6 kHz. With the
#: phase of N kept, half-octave bands matched the truth world's nominal record to RMSD 0.23
#: (octave bands 0.27, third-octave 0.23 at 4× the cost; |N| in octave bands: 0.53).
BAND_CENTRES_HZ = tuple(float(12.5 * 2 ** (k / 2)) for k in range(15))


def _bands(f: np.ndarray) -> np.ndarray:
    """Partition of unity over log f: raised-cosine weights, shape (n_bands, n_f)."""
    c = np.log2(np.asarray(BAND_CENTRES_HZ))
    lf = np.log2(np.maximum(f, 1e-3))
    W = np.zeros((c.size, f.size))
    for i in range(c.size):
        if i == 0:
            W[i] = np.where(lf <= c[0], 1.0, 0.0)
        if i == c.size - 1:
            W[i] += np.where(lf >= c[-1], 1.0, 0.0)
        for j, side in ((i - 1, -1), (i + 1, 1)):
            if 0 <= j < c.size:
                lo, hi = sorted((c[i], c[j]))
                inside = (lf > lo) & (lf < hi)
                u = (lf - c[i]) / (c[j] - c[i])
                W[i] += np.where(inside, 0.5 * (1 + np.cos(np.pi * u)), 0.0)
        W[i][lf == c[i]] = 1.0
    return W / W.sum(axis=0, keepdims=True)


def _support(p: Params, w, ext: Extension):
    """(κ(ω) = K_sup/s − m_r ω² [N/m²], K_p, D = K_p + K_b − ω² m_s) of the smeared support."""
    Kp = p.k_p + 1j * w * p.c_p * ext.damping_factor
    Kb = p.k_b * ext.ballast_factor + 1j * w * p.c_b * ext.damping_factor
    D = Kp + Kb - w ** 2 * p.m_s
    Ksup = Kp * (Kb - w ** 2 * p.m_s) / D
    return Ksup / p.s - p.m_r * w ** 2 + 0j, Kp, D


def timoshenko_waves(p: Params, omega, ext: Extension):
    """Decay constants γ₁, γ₂ [1/m] (Re γ > 0) and amplitudes c₁, c₂ [-] of the Timoshenko rail on
    the smeared support under a harmonic point force: w(x) = F α (c₁ e^{−γ₁|x|} + c₂ e^{−γ₂|x|}).

    Derivation (downward w, cross-section rotation θ, G_s = κGA, harmonic e^{iωt}, κ̃ = κ(ω) of
    :func:`_support`, rail mass in κ̃):  G_s(w'' − θ') − κ̃ w = −F δ(x),  EI θ'' + G_s(w' − θ) +
    ρI ω² θ = 0. With w, θ ∝ e^{−γx} (x > 0): G_s γ Θ = (κ̃ − G_s γ²) W and

        G_s EI γ⁴ + (G_s ρI ω² − κ̃ EI) γ² + κ̃ (G_s − ρI ω²) = 0,

    a quadratic in γ² (G_s → ∞, ρI → 0: EI γ⁴ + κ̃ = 0, γ = λ(1 ± i), the Euler beam). Symmetry
    gives θ(0) = 0: b₁A₁ + b₂A₂ = 0 with b_j = κ̃/(G_s γ_j) − γ_j = Θ_j/W_j; the shear-force jump
    G_s(w'(0⁺) − θ(0⁺)) = −F/2 gives γ₁A₁ + γ₂A₂ = F/(2G_s). Hence c₁ = b₂/(b₂ − b₁),
    c₂ = −b₁/(b₂ − b₁) and (the G_s terms cancel exactly)

        α = (A₁ + A₂)/F = (γ₁γ₂ + κ̃/G_s) / (2 κ̃ (γ₁ + γ₂)),

    whose Euler limit γ₁γ₂/(2κ̃(γ₁ + γ₂)) = 1/(8EIλ³) is the receptance below. Static closed form
    (Winkler foundation k, ρI irrelevant): tests/diagnosis/test_model.py. Shear makes the world-2
    rail (56 kg/m, κ = 0.4) 3.5 % softer at ω → 0 and moves the wheel–track (P2) resonance from
    48.75 to 48.1 Hz, as the Timoshenko FE track of ``solvers.track`` has it (docs/diagnosis.md).
    """
    w = np.asarray(omega, float)
    kap, _, _ = _support(p, w, ext)
    G, EI, rI = p.kGA, p.EI, p.rhoI * w ** 2
    a, b, c = G * EI, G * rI - kap * EI, kap * (G - rI)
    disc = np.sqrt(b * b - 4 * a * c + 0j)
    # the two roots without cancellation: u₁ from the larger-magnitude branch, u₂ = c/(a u₁)
    q = -0.5 * (b + np.where(np.real(np.conj(b) * disc) >= 0, disc, -disc))
    u1 = q / a
    u2 = c / q
    g1, g2 = np.sqrt(u1), np.sqrt(u2)
    g1 = np.where(np.real(g1) < 0, -g1, g1)
    g2 = np.where(np.real(g2) < 0, -g2, g2)
    b1, b2 = kap / (G * g1) - g1, kap / (G * g2) - g2
    c1, c2 = b2 / (b2 - b1), -b1 / (b2 - b1)
    alpha = (g1 * g2 + kap / G) / (2 * kap * (g1 + g2))
    return alpha, g1, g2, c1, c2


def track_terms(p: Params, omega: np.ndarray, ext: Extension):
    """α_R(ω) [m/N], λ(ω) [1/m], ρ(ω) [-] of the smeared-support rail.

    λ is the Euler beam's (κ/4EI)^(1/4), also for a Timoshenko rail (``p.kGA`` finite), where it
    only sizes the band windows and the table of the spatial factor; α_R is then the Timoshenko
    rail's (:func:`timoshenko_waves`) and its spatial factor :func:`rail_shape`.
    """
    w = np.asarray(omega, float)
    kappa, Kp, D = _support(p, w, ext)
    lam = np.power(kappa / (4 * p.EI) + 0j, 0.25)
    if math.isfinite(p.kGA):
        alpha = timoshenko_waves(p, w, ext)[0]
    else:
        alpha = 1.0 / (8 * p.EI * lam ** 3)
    rho = Kp / D
    return alpha, lam, rho


def rail_shape(p: Params, omega, ext: Extension, x):
    """N(x, ω) = w(x)/w(0) [-] of the rail under a point force at 0 (broadcast ω against x):
    :func:`shape` for an Euler rail, c₁e^{−γ₁|x|} + c₂e^{−γ₂|x|} for a Timoshenko one."""
    w = np.asarray(omega, float)
    if not math.isfinite(p.kGA):
        return shape(track_terms(p, w, ext)[1], x)
    _, g1, g2, c1, c2 = timoshenko_waves(p, w, ext)
    ax = np.abs(x)
    return c1 * np.exp(-g1 * ax) + c2 * np.exp(-g2 * ax)


def wave_scales(p: Params, omega, ext: Extension):
    """(λ_m [1/m], δ [1/m]): the wavenumber scale that sizes the band windows (:func:`_band_plan`:
    v|λ_m|/2π is the bandwidth of a band's spatial factor) and the slowest decay rate of the
    spatial factor (where its table stops). Euler rail: λ and Re λ, as before; Timoshenko rail:
    max|γ_j|/√2 (= |λ| in the Euler limit, where |γ| = √2|λ|) and min Re γ_j — its waves are
    up to ~25 % shorter at 1.6 kHz than the Euler beam's, and the narrower margins folded 2e-3
    of a flat's response back into its band (tests/diagnosis/test_model.py::test_banded_…)."""
    w = np.asarray(omega, float)
    _, lam, _ = track_terms(p, w, ext)
    if not math.isfinite(p.kGA):
        return lam, np.real(lam)
    _, g1, g2, _, _ = timoshenko_waves(p, w, ext)
    return np.maximum(np.abs(g1), np.abs(g2)) / math.sqrt(2.0), np.minimum(np.real(g1), np.real(g2))


def shape(lam, x):
    """N(x, ω) = e^{−λ|x|}(cos λ|x| + sin λ|x|) [-] (broadcast)."""
    ax = np.abs(x)
    return np.exp(-lam * ax) * (np.cos(lam * ax) + np.sin(lam * ax))


def wheel_receptance(p: Params, omega, unsprung_factor: float = 1.0):
    """α_W(ω) = 1/D_W [m/N] of one wheel on its primary suspension (unsprung mass
    ``unsprung_factor`` × m1); inf at ω = 0."""
    w = np.asarray(omega, float)
    K2 = p.k2 + 1j * w * p.c2
    with np.errstate(divide="ignore", invalid="ignore"):
        D = -w ** 2 * p.m1 * unsprung_factor + K2 * (-w ** 2 * p.m2) / (K2 - w ** 2 * p.m2)
        return 1.0 / D


def flat_profile(s_wheel, length, R):
    """Wheel-flat elevation deficit (≤ 0) against distance along the tread [m].

    Haversine flat of length ℓ and depth d = ℓ²/(16R) (docs/references.md [Lyon 1972]), centred at s = ℓ/2.
    """
    d = length ** 2 / (16.0 * R)
    inside = (s_wheel >= 0) & (s_wheel < length)
    return np.where(inside, -0.5 * d * (1 - np.cos(2 * np.pi * s_wheel / length)), 0.0)


def _frozen(*arrays):
    for a in arrays:
        a.setflags(write=False)
    return arrays


@functools.lru_cache(maxsize=64)
def support_irregularity(p: Params, ballast_factor: float = 1.0, n_pts: int = 24):
    """Equivalent irregularity of the discrete supports (sleeper-passing excitation) [m].

    The static deflection under a wheel load Q varies with the load's position ξ within a
    sleeper bay (deeper at mid-span): the wheel rides on that varying path, which acts as an
    irregularity r_p(ξ) = −(w_Q(ξ) − mean w_Q) of wavelength s (the classic equivalent-geometry
    treatment of parametric excitation). w_Q from a static finite-element Euler–Bernoulli beam
    (cubic Hermite elements, 8 per bay, 41 bays) on point springs k_p k_b/(k_p + k_b) at the
    sleepers. Returns (ξ [m] over one bay from a sleeper, r_p [m]).
    """
    ne_bay, nb = 8, 41
    le = p.s / ne_bay
    nodes = (nb // 2) * ne_bay + np.arange(ne_bay + 1)
    _, W = _fe_static(p, ballast_factor, False, nodes)
    wq = p.Q * W[nodes, np.arange(nodes.size)]
    xi = np.arange(ne_bay + 1) * le
    xf = np.linspace(0, p.s, n_pts + 1)
    wf = np.interp(xf, xi, wq)
    # cached (a static FE solve; every new speed or first-axle time of a fit asked for it
    # again): read-only arrays
    return _frozen(xf, -(wf - np.mean(wf[:-1])))


def _fe_static(p: Params, ballast_factor: float, void: bool, loads_at):
    """Static FE rail on point springs (cubic Hermite, 8 elements per bay, 41 bays).

    Returns the nodal deflections [m] for unit loads at the node indices ``loads_at`` (columns),
    node 0 at the left end; the middle sleeper's spring is removed when ``void``.
    """
    ne_bay, nb = 8, 41
    le = p.s / ne_bay
    ne = ne_bay * nb
    nn = ne + 1
    # the track model's element (E = EI, I = 1; with shear G = κGA, A = κ = 1): Timoshenko when
    # the rail has a finite shear stiffness, as in the dynamic terms (exact for a static beam)
    if math.isfinite(p.kGA):
        ke = beam_element(p.EI, 1.0, p.kGA, 1.0, 1.0, 0.0, le, beam="timoshenko")[0]
    else:
        ke = beam_element(p.EI, 1.0, 1.0, 1.0, 1.0, 0.0, le, beam="euler")[0]
    N = 2 * nn
    ab = np.zeros((4, N))
    for e in range(ne):
        i = 2 * e
        for r in range(4):
            for c in range(r, 4):
                ab[3 + r - c, i + c] += ke[r, c]
    kb = p.k_b * ballast_factor
    k_eff = p.k_p * kb / (p.k_p + kb)
    springs = np.arange(nb + 1)
    if void:
        springs = springs[springs != nb // 2]
    ab[3, 2 * ne_bay * springs] += k_eff
    F = np.zeros((N, len(loads_at)))
    F[2 * np.asarray(loads_at), np.arange(len(loads_at))] = 1.0
    W = linalg.solveh_banded(ab, F)
    x = (np.arange(nn) - (nb // 2) * ne_bay) * le
    return x, W[0::2]


@functools.lru_cache(maxsize=16)
def void_influence(p: Params, ballast_factor: float = 1.0):
    """Influence lines of the rail deflection at the middle rail seat [m/N] against load position.

    (x [m], w_void(x), w_nominal(x)): by Maxwell's reciprocity the deflection at the seat due
    to a unit load at x equals the deflection at x due to a unit load at the seat, so one solve
    each, with the seat's support removed (void) and present (nominal).
    """
    nb, ne_bay = 41, 8
    mid = (nb // 2) * ne_bay
    x, Wv = _fe_static(p, ballast_factor, True, [mid])
    _, Wn = _fe_static(p, ballast_factor, False, [mid])
    return _frozen(x, Wv[:, 0].copy(), Wn[:, 0].copy())


def joint_positions(joint, X) -> np.ndarray:
    """Positions [m] of the dips of one ``Extension.joints`` entry that lie under the track
    positions X [m]: (position, depth, half-length) is one dip; (position, depth, half-length,
    spacing L > 0) a series, position + jL for every integer j with the dip touching
    [min X, max X] (the reach of the record: nothing beyond it is felt)."""
    x0, half = float(joint[0]), float(joint[2])
    L = float(joint[3]) if len(joint) > 3 and joint[3] else 0.0
    if L <= 0.0:
        return np.array([x0])
    X = np.asarray(X, float)
    if X.size == 0:
        return np.zeros(0)
    lo, hi = float(np.min(X)) - half, float(np.max(X)) + half
    j = np.arange(math.ceil((lo - x0) / L), math.floor((hi - x0) / L) + 1)
    return x0 + j * L


def irregularity(p: Params, pa: Passage, ext: Extension, X: np.ndarray, k: int, support=None) -> np.ndarray:
    """Irregularity elevation r [m] under wheel k at track positions X [m].

    ``support``: the (ξ, r_p) table of :func:`support_irregularity`, added when given.
    """
    r = np.zeros_like(X)
    if support is not None:
        xi, rp = support
        r += np.interp(np.mod(X, p.s), xi, rp)
    if pa.profile_x is not None:
        r += np.interp(X, pa.profile_x, pa.profile_z, left=0.0, right=0.0)
    for jt in ext.joints:
        depth, half = jt[1], jt[2]
        for xj in joint_positions(jt, X):
            r -= depth * np.clip(1 - np.abs(X - xj) / half, 0.0, None)
    for (lam_c, amp, ph) in ext.corrugation:
        r += amp * np.sin(2 * np.pi * X / lam_c + ph)
    C = 2 * np.pi * p.R
    for (axle, length, phase) in ext.flats:
        if int(axle) == k:
            # travel of this wheel: X increases with time; the flat meets the rail at
            # travel = phase + n C, travel counted from X = -20 m (a fixed origin)
            sw = np.mod(X + 20.0 - phase, C)
            r += flat_profile(sw, length, p.R)
    return r


#: Entries of each of :class:`Forward`'s geometry caches (least-recently-used; a geometry of a
#: 30 k-sample record holds ~2 MB), and of its cache of base responses and white-roughness spectra.
GEOMETRY_CACHE = 32
BASE_CACHE = 64


_BANDS_ON: dict = {}


def _lru_get(cache: dict, key):
    """cache[key] (None if absent), marked as the most recently used (dicts keep their order)."""
    v = cache.pop(key, None)
    if v is not None:
        cache[key] = v
    return v


def _lru_put(cache: dict, key, value, size: int):
    """cache[key] = value, the least recently used entries dropped beyond ``size``."""
    cache[key] = value
    while len(cache) > size:
        del cache[next(iter(cache))]


class Forward:
    """Forward model of one passage with caches for the repeated runs of a fit.

    The model is linear in the irregularity, so a defect's response is computed alone and
    added to the cached response of the base model; recording-chain factors are applied last.
    """

    def __init__(self, p: Params, pa: Passage):
        self.p, self.pa = p, pa
        self._geo: dict = {}
        self._geo_track: dict = {}
        self._geo_kin: dict = {}
        self._base: dict = {}
        self._rail_cache: dict = {}
        self._static_cache: dict = {}
        n = pa.n
        self.pad = int(2 ** math.ceil(math.log2(n + int(0.5 * pa.fs))))
        self.f = np.fft.rfftfreq(self.pad, 1 / pa.fs)
        self.B = self._bands_on(self.pad, self.f)
        taper = np.ones(self.pad)
        nt = max(int(0.05 * pa.fs), 2)
        taper[n:] = 0.0
        taper[n - nt:n] = 0.5 * (1 + np.cos(np.pi * np.arange(nt) / nt))
        taper[:nt] *= 0.5 * (1 - np.cos(np.pi * np.arange(nt) / nt))
        self.taper = taper
        self.t = pa.t0 + np.arange(self.pad) / pa.fs

    def _geometry(self, ext: Extension):
        """Everything that depends on speed, first-axle time and the track factors (cached).

        The rail's irregularity is the same under every wheel, shifted in time by the axle's
        delay τ_k = d_k/v, and so is each wheel's spatial factor: x_k(t) = x_0(t − τ_k). The
        response to a rail-fixed irregularity is therefore that of the first wheel alone, y_0,
        convolved with the axle comb, a(t) = Σ_k y_0(t − τ_k) (applied as Σ_k e^{−iωτ_k} on an
        extended record that starts max τ_k + 0.25 s earlier, so that the last wheel's
        irregularity is not cut by the taper at the record's start). One wheel's band signals
        instead of one per wheel: the cost of a run drops by about the number of axles over two.
        Wheel-borne defects (flats) keep the per-wheel path.

        Three caches, each keyed by what its part depends on (least-recently-used, bounded:
        a factor scan of a fit visits more than the 8 geometries a clear-at-8 cache held, and
        then rebuilt them all): the kinematics (speed, first-axle time: grids, wheel positions,
        taper, axle comb), the track (+ ballast and damping factors: spatial-factor table, band
        plan, quasi-static term) and the contact–track filter (+ unsprung factor). The parts
        are computed by the same operations as before, so the same numbers; an unsprung-mass
        scan now rebuilds only the filter.
        """
        v = ext.speed if ext.speed is not None else self.pa.speed
        t_first = ext.t_first if ext.t_first is not None else self.pa.t_first
        key = (v, t_first, ext.ballast_factor, ext.damping_factor, ext.unsprung_factor)
        g = _lru_get(self._geo, key)
        if g is not None:
            return g
        tkey = key[:4]
        tr = _lru_get(self._geo_track, tkey)
        if tr is None:
            tr = self._track_geometry(v, t_first, ext)
            _lru_put(self._geo_track, tkey, tr, GEOMETRY_CACHE)
        g = dict(tr)
        g["H"] = self._filter(tr["f_e"], ext, tr)
        g["ext"] = ext
        g["W"] = tr["W"]                  # wheels' spatial factors: shared (no filter in them)
        _lru_put(self._geo, key, g, GEOMETRY_CACHE)
        return g

    def _kinematics(self, v: float, t_first: float):
        """The parts of the geometry that depend on speed and first-axle time only (cached)."""
        key = (v, t_first)
        k = _lru_get(self._geo_kin, key)
        if k is not None:
            return k
        p, pa = self.p, self.pa
        fs, n = pa.fs, pa.n
        taus = np.asarray(p.axles, float) / v
        m0 = int(math.ceil(float(np.max(taus)) * fs)) + int(0.25 * fs)
        n_e = m0 + n
        pad_e = next_fast_len(m0 + self.pad)
        while pad_e % 2:
            pad_e = next_fast_len(pad_e + 1)
        f_e = np.fft.rfftfreq(pad_e, 1 / fs)
        xs = [v * (self.t - (t_first + d / v)) for d in p.axles]
        t_e = pa.t0 - m0 / fs + np.arange(pad_e) / fs
        x0e = v * (t_e - t_first)
        # N depends on |x| only: tabulate it once and interpolate it linearly, at the travel
        # per sample v/fs or 10 mm, whichever is larger: the shortest track wave of the bands
        # (1.6 kHz, |λ| ≈ 6 /m) then has a linear-interpolation error below (λ h)²/8 ≈ 5e-4
        dx = max(v / fs, 0.01)
        xmax = max(float(np.max(np.abs(x0e))), max(float(np.max(np.abs(x))) for x in xs)) + 2 * dx
        taper = np.zeros(pad_e)
        taper[:n_e] = 1.0
        nt = max(int(0.05 * fs), 2)
        taper[n_e - nt:n_e] = 0.5 * (1 + np.cos(np.pi * np.arange(nt) / nt))
        taper[:nt] *= 0.5 * (1 - np.cos(np.pi * np.arange(nt) / nt))
        k = {"x": xs, "dx": dx, "xmax": xmax, "t_first": t_first, "m0": m0, "n_e": n_e, "pad_e": pad_e, "f_e": f_e,
             "x0e": x0e, "taper_e": taper, "B_e": self._bands_on(pad_e, f_e), "v": v,
             "comb": np.exp(-2j * np.pi * f_e[:, None] * taus[None, :]).sum(axis=1)}
        _lru_put(self._geo_kin, key, k, GEOMETRY_CACHE)
        return k

    def _static_shapes(self, kin, t_first, ext: Extension, lam0):
        """Per wheel, Re N(x_k(t), 0): the static deflection shape at every sample (cached by
        speed, first-axle time and ballast factor: at ω = 0 the support is k_p, k_b without
        damping, so the damping factor does not enter; computed elementwise, so the samples a
        geometry keeps, |x| < x_cut, are the numbers it computed on them alone before)."""
        key = (kin["v"], t_first, ext.ballast_factor)
        out = _lru_get(self._static_cache, key)
        if out is not None:
            return out
        p = self.p
        l0 = complex(lam0[0])
        l0 = l0.real if abs(l0.imag) < 1e-12 * abs(l0) else l0   # real at ω = 0: real arithmetic
        out = [np.real(rail_shape(p, np.zeros(1), ext, x) if math.isfinite(p.kGA) else shape(l0, x))
               for x in kin["x"]]
        _lru_put(self._static_cache, key, out, 8)
        return out

    def _track_geometry(self, v: float, t_first: float, ext: Extension):
        """The geometry without the contact–track filter: kinematics and the track factors'
        spatial-factor table, band plan and quasi-static term."""
        p, pa = self.p, self.pa
        fs = pa.fs
        kin = self._kinematics(v, t_first)
        xs, dx, xmax, x0e, pad_e = kin["x"], kin["dx"], kin["xmax"], kin["x0e"], kin["pad_e"]
        fb = np.asarray(BAND_CENTRES_HZ)
        lam_b, dec_b = wave_scales(p, 2 * np.pi * fb, ext)
        alpha0, lam0, rho0 = track_terms(p, np.array([0.0]), ext)
        dec0 = float(wave_scales(p, np.array([0.0]), ext)[1][0])
        stat = float(np.real(alpha0[0] * (rho0[0] if pa.location == "sleeper" else 1.0)))
        # beyond |x| = ln(1e7)/min Re λ every band's |N| < 1e-7 (N ~ e^{−Re λ |x|}): the table
        # stops there and N is zero beyond (a passage's far wheels cost nothing)
        x_cut = math.log(1e7) / max(min(float(np.min(dec_b)), dec0), 1e-6)
        xt = np.arange(0.0, min(xmax, x_cut) + 2 * dx, dx)
        T = rail_shape(p, 2 * np.pi * fb[:, None], ext, xt[None, :]).astype(np.complex64)
        u_qs = np.zeros(self.pad)
        for S, near in zip(self._static_shapes(kin, t_first, ext, lam0), (np.abs(x) < x_cut for x in xs)):
            u_qs[near] += p.Q * stat * S[near]
        g = dict(kin)
        g.update({"T": T, "W": {}, "u_qs": u_qs, "support": support_irregularity(p, ext.ballast_factor),
                  "lam_b": lam_b})
        g["C"] = BAND_MARGIN_C if not math.isfinite(p.kGA) else BAND_MARGIN_C_SHEAR
        g["C_wheel"] = BAND_MARGIN_C if not math.isfinite(p.kGA) else BAND_MARGIN_C_SHEAR_WHEEL
        g["plan_e"] = _band_plan(g["B_e"], pad_e, fs, v, lam_b, g["C"])
        g["W0"] = _plan_W(g["plan_e"], T, dx, x0e[0], v / fs, pad_e)
        return g

    def _bands_on(self, pad, f):
        """Band weights on the FFT grid ``f`` of ``pad`` points at this passage's rate (cached
        by length and rate, for every Forward: the channels of a passage share their grids,
        and a speed scan's grids were rebuilt, 18 ms each, after every 8)."""
        key = (pad, float(self.pa.fs))
        B = _lru_get(_BANDS_ON, key)
        if B is None:
            B = _bands(f)
            B.setflags(write=False)
            _lru_put(_BANDS_ON, key, B, 16)
        return B

    @staticmethod
    def _table(T, dx, x):
        """N(x, ω_b) at the positions x, interpolated in the table T of |x| [shape (n_b, x.size)]."""
        u = np.abs(x) / dx
        grid = np.arange(T.shape[1], dtype=float)
        W = np.empty((T.shape[0], x.size), np.complex64)
        for b in range(T.shape[0]):   # np.interp per band: no gathers of (bands × samples)
            W[b].real = np.interp(u, grid, T[b].real, right=0.0)
            W[b].imag = np.interp(u, grid, T[b].imag, right=0.0)
        return W

    def _wheel_W(self, g, k: int):
        """Spatial factor of wheel k on the record's padded grid (full rate, cached)."""
        if k not in g["W"]:
            g["W"][k] = self._table(g["T"], g["dx"], g["x"][k])
        return g["W"][k]

    def _wheel_W_banded(self, g, k: int):
        """Spatial factor of wheel k at the band signals' own rates (per-wheel path, cached)."""
        key = ("banded", k)
        if key not in g["W"]:
            x = g["x"][k]
            g["W"][key] = _plan_W(self._wheel_plan(g), g["T"], g["dx"], x[0], g["v"] / self.pa.fs, self.pad)
        return g["W"][key]

    def _wheel_plan(self, g):
        """Band plan of the per-wheel path (record grid; cached with the wheels' spatial
        factors, which the geometries of one track share)."""
        if "plan" not in g["W"]:
            g["W"]["plan"] = _band_plan(self.B, self.pad, self.pa.fs, g["v"], g["lam_b"], g["C_wheel"])
        return g["W"]["plan"]

    def _rail_spectrum(self, g, r0):
        """Spectrum on the extended grid of the response to a rail-fixed irregularity r0 [m]
        under the first wheel (extended record, mean removed, tapered)."""
        return self._rail_rfft(g, r0) * g["H"]

    @staticmethod
    def _rail_rfft(g, r0):
        """rfft of the extended, mean-removed, tapered irregularity r0 (:meth:`_rail_spectrum`
        before the contact–track filter: it depends on the kinematics only)."""
        n_e = g["n_e"]
        r = np.zeros(g["pad_e"])
        r[:n_e] = r0[:n_e] - np.mean(r0[:n_e])
        return np.fft.rfft(r * g["taper_e"])

    def _comb_response(self, g, G_e):
        """Padded record-grid response Σ_k y_0(t − τ_k) of the first wheel's response spectrum
        G_e (extended grid) spread by the spatial factor and the axle comb."""
        pad_e, m0 = g["pad_e"], g["m0"]
        Y0 = _spatial_banded(G_e, g["W0"], g["plan_e"], pad_e)
        y = np.fft.irfft(Y0 * g["comb"], pad_e)
        return y[m0:m0 + self.pad]

    def _response(self, g, ext: Extension, profile: bool):
        """Dynamic response [m/s²] (pre-chain, padded) to the irregularities."""
        p, pa, n = self.p, self.pa, self.pa.n
        a = np.zeros(self.pad)
        rail_ext = replace(ext, flats=())
        if profile and not ext.joints and not ext.corrugation:
            # the base model's irregularity (profile and sleeper passing) depends on the
            # kinematics and the ballast factor only: its spectrum before the filter is cached
            # (a damping or unsprung-mass scan asked for the same one at every trial)
            key = (g["v"], g["t_first"], ext.ballast_factor)
            R = _lru_get(self._rail_cache, key)
            if R is None:
                X0 = pa.sensor_x + g["x0e"]
                r0 = irregularity(p, pa, rail_ext, X0, 0, support=g["support"])
                R = self._rail_rfft(g, r0) if np.any(r0[:g["n_e"]]) else False
                _lru_put(self._rail_cache, key, R, GEOMETRY_CACHE)
            if R is not False:
                a += self._comb_response(g, R * g["H"])
        else:
            X0 = pa.sensor_x + g["x0e"]
            r0 = irregularity(p, pa if profile else replace(pa, profile_x=None), rail_ext, X0, 0,
                              support=g["support"] if profile else None)
            if np.any(r0[:g["n_e"]]):
                a += self._comb_response(g, self._rail_spectrum(g, r0))
        if ext.flats:
            bare = replace(pa, profile_x=None)
            only = Extension(flats=ext.flats)
            for k in sorted({int(f[0]) for f in ext.flats}):
                if not 0 <= k < len(g["x"]):
                    continue
                r = irregularity(p, bare, only, pa.sensor_x + g["x"][k], k)
                if not np.any(r):
                    continue
                r = (r - np.mean(r[:n])) * self.taper
                G = np.fft.rfft(r) * self._record_H(g)
                a += np.fft.irfft(_spatial_banded(G, self._wheel_W_banded(g, k), self._wheel_plan(g), self.pad), self.pad)
        return a

    def _record_H(self, g):
        """The contact–track filter on the record's padded grid (per-wheel path)."""
        if "H_rec" not in g:
            g["H_rec"] = self._filter(self.f, g["ext"])
        return g["H_rec"]

    def _filter(self, f, ext: Extension, track=None):
        """Contact–track filter H(f) = K_c ω² α_R (ρ at a sleeper): sensor acceleration per
        irregularity [1/s²], K_c = 1/(α_W + α_R + 1/k_c). ``track``: a dict that holds (or
        is given) the track's (α_R, ρ) on these frequencies for ``ext``'s track factors (the
        same for every unsprung mass)."""
        p = self.p
        om = 2 * np.pi * f
        if track is not None and "alpha_rho" in track:
            alpha, rho = track["alpha_rho"]
        else:
            alpha, _, rho = track_terms(p, om, ext)
            if track is not None:
                track["alpha_rho"] = (alpha, rho)
        aW = wheel_receptance(p, om, ext.unsprung_factor)
        with np.errstate(invalid="ignore", divide="ignore"):
            Kc = 1.0 / (aW + alpha + 1.0 / p.k_c)
        Kc[0] = 0.0
        return Kc * om ** 2 * alpha * (rho if self.pa.location == "sleeper" else 1.0)

    @staticmethod
    def _spatial(G, W, B, pad):
        """Σ_b Re{W_b(t) z_b(t)}: z_b the analytic signal of band b of the spectrum G, W_b(t) =
        N(x_k(t), ω_b) the complex spatial factor at the band centre (padded time signal).

        Every band at the full rate: the reference of :func:`_spatial_banded`, which the
        forward model uses (tests/diagnosis/test_model.py compares the two)."""
        nb, nf = B.shape
        # single precision (relative error ~1e-7, far below the model's) halves the cost of
        # the band signals, which dominate a diagnosis
        Z = np.zeros((nb, pad), np.complex64)
        Z[:, :nf] = G[None, :] * B
        Z[:, 1:nf - 1] *= 2.0
        z = sp_fft.ifft(Z, axis=1, overwrite_x=True)
        return np.einsum("bt,bt->t", W, z).real.astype(float)

    def base(self, ext: Extension):
        """Pre-chain response with the profile, no defects (cached)."""
        g = self._geometry(ext)
        key = (ext.speed, ext.t_first, ext.ballast_factor, ext.damping_factor, ext.unsprung_factor)
        out = _lru_get(self._base, key)
        if out is None:
            plain = Extension(speed=ext.speed, t_first=ext.t_first, ballast_factor=ext.ballast_factor,
                              damping_factor=ext.damping_factor, unsprung_factor=ext.unsprung_factor)
            out = self._response(g, plain, True)
            _lru_put(self._base, key, out, BASE_CACHE)
        return out

    def run(self, ext: Extension = Extension()) -> np.ndarray:
        """Upward acceleration [m/s²] at the sensor, ``pa.n`` samples from ``pa.t0``."""
        g = self._geometry(ext)
        a_dyn = self.base(ext)
        if ext.flats or ext.joints or ext.corrugation:
            only = Extension(speed=ext.speed, t_first=ext.t_first, ballast_factor=ext.ballast_factor,
                             damping_factor=ext.damping_factor, unsprung_factor=ext.unsprung_factor, flats=ext.flats,
                             joints=ext.joints, corrugation=ext.corrugation)
            a_dyn = a_dyn + self._response(g, only, False)
        fs = self.pa.fs
        if ext.hanging is not None:
            if "void" not in g:
                g["void"] = void_influence(self.p, ext.ballast_factor)
            a = _hanging(self.p, ext, g, a_dyn, fs, self.pa.location)
        else:
            a = a_dyn - np.gradient(np.gradient(g["u_qs"], 1 / fs), 1 / fs)
        return _chain(a, fs, ext, self.pa.location)[:self.pa.n]


    # ------------------------------------------------------------------ random roughness
    def white_roughness(self, ext: Extension, seed: int):
        """One realisation of the band-limited white rail roughness under the first wheel on
        the extended record: (X [m] track positions, r [m] elevation), one-sided PSD
        ``S_WHITE`` [m²/(cycle/m)] up to the wavenumber of the record's Nyquist frequency."""
        g = self._geometry(ext)
        v = ext.speed if ext.speed is not None else self.pa.speed
        # the realisation depends on the seed and the positions (speed, first-axle time), not
        # on the track factors: cached apart from the geometry (a stiffness or damping scan
        # drew the same rail again at every trial factor)
        t_first = ext.t_first if ext.t_first is not None else self.pa.t_first
        key = (seed, v, t_first)
        cache = self.__dict__.setdefault("_rough", {})
        out = _lru_get(cache, key)
        if out is None:
            out = _frozen(*self._white_roughness(g, v, seed))
            _lru_put(cache, key, out, 16)
        return out

    def _white_roughness(self, g, v, seed):
        X = self.pa.sensor_x + g["x0e"][:g["n_e"]]
        # grid of a quarter of the travel per sample: linear interpolation then attenuates the
        # top of the band (f = fs/2) by < 0.1 dB
        dx = v / self.pa.fs / 4.0
        x0 = float(np.min(X)) - 2 * dx
        xg = x0 + dx * np.arange(int((float(np.max(X)) - x0) / dx) + 3)
        rng = np.random.default_rng(seed)
        # synthesised in the wavenumber domain: flat one-sided PSD S_WHITE up to fs/2v, none
        # above (a white sequence on the fine grid would fold its shorter wavelengths into
        # the band when sampled at the wheels: 4× the PSD). numpy's unnormalised FFT of N
        # points on spacing Δ: one-sided PSD G(κ_k) = 2 E|Z_k|² Δ / N.
        N = xg.size
        kap = np.fft.rfftfreq(N, dx)
        Z = (rng.standard_normal(kap.size) + 1j * rng.standard_normal(kap.size)) / math.sqrt(2)
        Z *= math.sqrt(S_WHITE * N / (2 * dx))
        Z[(kap > self.pa.fs / (2 * v)) | (kap == 0)] = 0.0
        return X, np.interp(X, xg, np.fft.irfft(Z, N))

    def white_spectrum(self, ext: Extension, seed: int) -> np.ndarray:
        """Response spectrum (extended grid of :meth:`_geometry`) of the first wheel to one
        realisation of a *white* rail roughness (one-sided PSD ``S_WHITE`` per cycle/m); every
        wheel sees the same rail, shifted by its delay (the axle comb of :meth:`_comb_response`).

        A stationary roughness of wavenumber spectrum S(κ) gives at the wheel a temporal
        spectrum S(f/v)/v, so a shaped realisation is G(f)·√(S(f/v)/S_WHITE) — linear, like the
        whole model.
        """
        g = self._geometry(ext)
        key = ("white", seed, ext.speed, ext.t_first, ext.ballast_factor, ext.damping_factor, ext.unsprung_factor)
        out = _lru_get(self._base, key)
        if out is not None:
            return out
        # the white realisation's spectrum before the filter depends on the seed and the
        # kinematics only (cached beside the realisation): a factor scan multiplies it by
        # each trial's filter, as _rail_spectrum does
        rkey = (seed, g["v"], g["t_first"])
        cache = self.__dict__.setdefault("_rough_rfft", {})
        R = _lru_get(cache, rkey)
        if R is None:
            X, r = self.white_roughness(ext, seed)
            R = self._rail_rfft(g, r)
            _lru_put(cache, rkey, R, 16)
        out = R * g["H"]
        _lru_put(self._base, key, out, BASE_CACHE)
        return out

    def random_run(self, ext: Extension, seed: int, shape=None) -> np.ndarray:
        """Upward acceleration [m/s²] (``pa.n`` samples, recording chain applied) due to one
        realisation of random roughness: white (``S_WHITE``) or shaped by ``shape(f)`` =
        √(S(f/v)/S_WHITE) on this Forward's frequency grid ``self.f``. Linear part only
        (the voided sleeper's contact nonlinearity is not applied to it)."""
        g = self._geometry(ext)
        G = self.white_spectrum(ext, seed)
        if shape is not None:
            G = G * np.interp(g["f_e"], self.f, np.asarray(shape, float))
        a = self._comb_response(g, G)
        return _chain(a, self.pa.fs, ext, self.pa.location)[:self.pa.n]

#: Margin of a band's window beyond the band's own bins, as a multiple of the bandwidth
#: v|λ_b|/(2π) [Hz] of its spatial factor W_b(t) = N(v t, ω_b): N is the beam's Green's
#: function, whose spectrum in the wavenumber κ falls as 1/(κ⁴ + 4λ⁴), so beyond C·|λ| it is
#: below ~(√2/C)⁴ of its peak (C = 6: 3e-3). Measured against the full-rate band signals:
#: tests/diagnosis/test_model.py::test_banded_spatial_factor_matches_the_full_rate_one.
BAND_MARGIN_C = 6.0
#: The same for a Timoshenko rail (finite ``Params.kGA``): its spatial factor has a slope jump at
#: the load (the shear force's jump, N'(0⁺) = −1/(2κGA·α)), whose spectrum falls as 1/κ² only,
#: so what lies beyond the margin falls as 1/C, not 1/C⁴. C = 12 keeps the banded signals within
#: the Euler rail's tolerances of the test above (rail path ≤ 3.7e-3 at 5–60 m/s, against 6.5e-3
#: with C = 6) at no measurable cost (the band windows are set by the bands' own widths there).
#: The per-wheel path (a flat's impulses, one wheel) needs C = 36 for its 1e-3 (2.2e-3 at C = 12,
#: 60 m/s); it costs that path 1.2–2.3× more per run at 5–40 m/s.
BAND_MARGIN_C_SHEAR = 12.0
BAND_MARGIN_C_SHEAR_WHEEL = 36.0


def _band_plan(B, pad, fs, v, lam_b, C=BAND_MARGIN_C):
    """Windows of the band signals at their own rates, for :func:`_spatial_banded`.

    Band b occupies the bins [k_lo, k_hi] of the padded grid (pad points, period T = pad/fs,
    bin spacing 1/T); its product with the spatial factor W_b(t) spreads by W_b's bandwidth
    f_W = v|λ_b|/2π on each side. The window is M_b ≥ k_hi − k_lo + 1 + 2·BAND_MARGIN_C·f_W·T
    bins starting at bin k_a (possibly negative: a low band's product reaches below 0 Hz);
    the band signal is evaluated at M_b times t_j = j T/M_b of the same period. Returns a list
    of (b, k_a, M_b, k, m, weights, places) with k the band's bins (a slice), m their places
    in the window, the band weights (× 2 for the analytic signal) and where the window's bins
    go in the half spectrum; k_a = 0, M_b = pad where the window would not be smaller than the
    grid (that band at the full rate).
    """
    nb, nf = B.shape
    T = pad / fs
    plan = []
    for b in range(nb):
        k = np.flatnonzero(B[b] > 0)
        if k.size == 0:
            continue
        k_lo, k_hi = int(k[0]), int(k[-1])
        mg = int(math.ceil(C * v * abs(complex(lam_b[b])) / (2 * np.pi) * T)) + 2
        M = next_fast_len(k_hi - k_lo + 1 + 2 * mg)
        # band weight, doubled for the analytic signal (not at 0 Hz and Nyquist)
        wt = B[b, k] * np.where((k > 0) & (k < nf - 1), 2.0, 1.0)
        if M >= pad:
            M, k_a = pad, 0
        else:
            k_a = k_lo - (M - (k_hi - k_lo + 1)) // 2
        # where the window's bins land in the half spectrum: bin kk ≤ pad/2 as itself, a
        # negative-frequency bin pad − kk' as the conjugate of kk' (the real part's Hermitian half)
        if M < pad and -k_a <= nf - 2 and k_a + M <= pad - 1:
            # the window's bins j = k_a … k_a + M − 1 fall into three runs of the half
            # spectrum: j < 0 (conjugate, at −j), 0 ≤ j ≤ pad/2 (itself; 0 Hz and Nyquist
            # also conjugate), j > pad/2 (conjugate, at pad − j): slices, no gathers
            places = ("slices", max(k_a, 0), min(k_a + M, nf))
        else:
            kk = (k_a + np.arange(M)) % pad
            pos = np.flatnonzero(kk < nf)
            neg = (pad - kk) % pad
            nq = np.flatnonzero(neg < nf)
            places = ("index", pos, kk[pos], nq, neg[nq])
        plan.append((b, k_a, M, slice(k_lo, k_hi + 1), slice(k_lo - k_a, k_hi - k_a + 1), wt, places))
    return plan


def _plan_W(plan, T, dx, x_first, dx_sample, pad):
    """Spatial factor of each band of ``plan`` at its window's times: N(x(t_j), ω_b) from the
    table T (as :meth:`Forward._table`), x linear in the sample index: x_first + n·dx_sample
    with n = j·pad/M_b."""
    grid = np.arange(T.shape[1], dtype=float)
    out = []
    for (b, k_a, M, *_) in plan:
        u = np.abs(x_first + (np.arange(M) * (pad / M)) * dx_sample) / dx
        w = np.empty(M, np.complex64)
        w.real = np.interp(u, grid, T[b].real, right=0.0)
        w.imag = np.interp(u, grid, T[b].imag, right=0.0)
        out.append(w)
    return out


def _pocketfft_c2c():
    """scipy.fft's own pocketfft c2c transform (what ``scipy.fft.fft``/``ifft`` call after
    checking their arguments), or None where this scipy has it elsewhere."""
    try:
        from scipy.fft._pocketfft import pypocketfft
        return pypocketfft.c2c
    except (ImportError, AttributeError):      # pragma: no cover - another scipy layout
        return None


_C2C = _pocketfft_c2c()


def _ifft_inplace(Z):
    """``scipy.fft.ifft(Z, overwrite_x=True)`` of a 1-D complex array (Z overwritten).

    The band signals of :func:`_spatial_banded` are ~15 transforms of 400–7000 points per
    run, ~300 000 a diagnosis, and scipy.fft's dispatch and argument checks cost as much as
    the transforms: this calls the same pocketfft routine with the arguments scipy.fft gives
    it (axis 0, inverse, norm 'backward' → 1/n, in place, one worker) — the same numbers
    (tests/diagnosis/test_model.py checks it against scipy.fft)."""
    if _C2C is None:
        return sp_fft.ifft(Z, overwrite_x=True)
    return _C2C(Z, (0,), False, 2, Z, 1)


def _fft_inplace(z):
    """``scipy.fft.fft(z, overwrite_x=True)`` of a 1-D complex array (see :func:`_ifft_inplace`)."""
    if _C2C is None:
        return sp_fft.fft(z, overwrite_x=True)
    return _C2C(z, (0,), True, 0, z, 1)


def _spatial_banded(G, W, plan, pad):
    """Half spectrum (rfft layout, pad/2 + 1 bins) of Σ_b Re{W_b(t) z_b(t)} — the quantity
    of :meth:`Forward._spatial` — with every band signal at its own rate.

    z_b(t) = (1/pad) Σ_k Z_k e^{2πikt/T} (Z = 2 G B_b, the analytic signal) occupies only the
    band's bins, so on the window [k_a, k_a + M) it is z_b(t_j) = e^{2πi k_a t_j/T} (M/pad)
    ifft_M(Z[k_a:k_a+M])_j at t_j = jT/M; the product with W_b(t_j) is transformed back by
    fft_M, and the scalings cancel: bins k_a + m of the full two-sided spectrum of W_b z_b
    are fft_M(W_b · ifft_M(Z_window))_m, exact for the part of the product inside the window
    (the rest, beyond BAND_MARGIN_C spatial bandwidths, folds back into it). The real part
    of the sum is the Hermitian part of the two-sided spectrum. Cost: Σ_b M_b instead of
    n_bands × pad points (4–6× fewer with half-octave bands).
    """
    nf = pad // 2 + 1
    Y = np.zeros(nf, complex)
    G = np.asarray(G)
    for (b, k_a, M, k, m, wt, places), w in zip(plan, W):
        Z = np.zeros(M, np.complex64)
        Z[m] = G[k] * wt
        z = _ifft_inplace(Z)
        z *= w
        s = _fft_inplace(z)
        s *= 0.5
        if places[0] == "index":
            _, ip, kp, iq, kq = places
            Y[kp] += s[ip]
            Y[kq] += np.conj(s[iq])
            continue
        _, j0, j1 = places
        Y[j0:j1] += s[j0 - k_a:j1 - k_a]
        if k_a < 0:                                   # j = k_a … −1 → Y[−j]
            Y[1:1 - k_a] += np.conj(s[-k_a - 1::-1])
        if j0 == 0:                                   # 0 Hz: its own conjugate
            Y[0] += np.conj(s[-k_a])
        if j1 == nf:                                  # Nyquist: its own conjugate
            Y[nf - 1] += np.conj(s[nf - 1 - k_a])
        if k_a + M > nf:                              # j = nf … k_a + M − 1 → Y[pad − j]
            Y[pad - k_a - M + 1:nf - 1] += np.conj(s[M - 1:nf - k_a - 1:-1])
    return Y



def simulate(p: Params, pa: Passage, ext: Extension = Extension()) -> np.ndarray:
    """Upward acceleration [m/s²] at the sensor for one passage (samples at pa.t0 + i/fs).

    Quasi-stationary moving-receptance model, see the module docstring.
    """
    return Forward(p, pa).run(ext)


def _hanging_terms(p: Params, omega, ext: Extension):
    """Frequency-domain terms of the voided (hanging) sleeper under the sensor.

    Downward displacements, harmonic e^{iωt}. The seat's dynamic support in the smeared model
    is D(ω) = K_p (K_b − ω² m_s)/(K_p + K_b − ω² m_s); removing it from the rail gives the
    rail's point receptance at the voided seat, α_v = α_R / (1 − D α_R) (static check:
    α_v(0)/α_R(0) = 1.633 against 1.629 of the FE influence lines of :func:`void_influence`).
    The hanging sleeper is a mass on its pad attached to that seat: the pad in series with the
    rail is K' = K_p / (1 + α_v K_p), so with u_v the voided seat's displacement from the wheel
    loads and F_b the (upward) ballast contact force on the sleeper,

        u_s = [K' u_v − F_b] / (K' − ω² m_s),      u_r = (u_v + α_v K_p u_s) / (1 + α_v K_p).

    With F_b = K_b u_s (no gap) this is the nominal supported sleeper u_s = K' u_v/(K' + K_b −
    ω² m_s): the nominal response gives u_v. The sleeper's reaction on the rail (an absorber
    tuned to √(k_p/m_s)) is what a free mass on a *fixed* rail motion would miss: without it
    the free sleeper's pad resonance came out ~12 dB too strong.
    Returns (K', α_v, ρ_nominal = u_s/u_r of the supported seat).
    """
    w = np.asarray(omega, float)
    Kp = p.k_p + 1j * w * p.c_p * ext.damping_factor
    Kb = p.k_b * ext.ballast_factor + 1j * w * p.c_b * ext.damping_factor
    alpha, _, rho = track_terms(p, w, ext)
    D = Kp * (Kb - w ** 2 * p.m_s) / (Kp + Kb - w ** 2 * p.m_s)
    a_v = alpha / (1 - D * alpha)
    Kq = Kp / (1 + a_v * Kp)
    return Kq, a_v, Kp, rho


def _hanging(p: Params, ext: Extension, g: dict, a_dyn, fs, location: str):
    """Upward acceleration [m/s²] at a voided sleeper under the sensor (or the rail above it).

    Excitation: the voided seat's displacement u_v(t) = Σ_k Q·w_void(x_k(t)) (static FE
    influence line, :func:`void_influence`) plus the dynamic part of the nominal response
    mapped to the voided rail, U_v = U_nom (1 + D α_v)/ρ (sleeper sensor; U_nom = A/ω²).
    The ballast under the voided sleeper is a unilateral Kelvin–Voigt contact after the gap g,
    F_b = max(0, k_b (u_s − g) + c_b u̇_s) for u_s > g (it pushes, never pulls), solved sample by
    sample against the sleeper's receptance H(ω) = 1/(K' − ω² m_s) of :func:`_hanging_terms`
    (discrete convolution with its impulse response, the current sample implicit).
    """
    _, gap, _ = ext.hanging
    n = a_dyn.size
    f = np.fft.rfftfreq(n, 1 / fs)
    w = 2 * np.pi * f
    Kq, a_v, Kp, rho = _hanging_terms(p, w, ext)
    Kb = p.k_b * ext.ballast_factor + 1j * w * p.c_b * ext.damping_factor
    D = Kp * (Kb - w ** 2 * p.m_s) / (Kp + Kb - w ** 2 * p.m_s)
    x, wv, _ = g["void"]
    u_v = np.zeros(n)
    for xk in g["x"]:
        u_v += p.Q * np.interp(xk, x, wv, left=0.0, right=0.0)
    A = np.fft.rfft(a_dyn)
    # nominal dynamic response -> voided seat: U_v = U_nom (1 + D α_v)/ρ; the acceleration is
    # mapped without integrating it; the displacement that decides the contact is integrated
    # (U = A/ω²) above 10 Hz only: below, the band-wise spatial factor's slow modulation of the
    # acceleration is no displacement (the dynamic wheel force there is ~ m_1 ω² r, a few µm of
    # sleeper travel against gaps of tenths of mm)
    to_v = (1 + D * a_v) / (rho if location == "sleeper" else 1.0)
    Hs = 1.0 / (Kq - w ** 2 * p.m_s)
    with np.errstate(divide="ignore", invalid="ignore"):
        hp = (f / 10.0) ** 4 / (1 + (f / 10.0) ** 4)
        Uv_dyn = np.where(w > 0, A * to_v * hp / w ** 2, 0.0)
    # the quasi-static seat motion is differentiated in time (no periodic wrap of a record that
    # starts with an axle near the sensor); only the sleeper's dynamic amplification of it,
    # K'H − 1 (∝ ω² at low frequency), goes through the FFT
    Uv_qs = np.fft.rfft(u_v)
    v_v = np.gradient(u_v, 1 / fs)
    a_qs = -np.gradient(v_v, 1 / fs)                 # upward acceleration of the seat
    amp = Kq * Hs - 1.0
    ush = u_v + np.fft.irfft(amp * Uv_qs + Kq * Hs * Uv_dyn, n)
    vsh = v_v + np.fft.irfft(1j * w * (amp * Uv_qs + Kq * Hs * Uv_dyn), n)
    L = min(n, int(0.25 * fs))
    kern = np.fft.irfft(Hs, n)[:L]
    kernv = np.fft.irfft(1j * w * Hs, n)[:L]
    F = _contact_loop(ush, vsh, kern, kernv, gap, p.k_b * ext.ballast_factor, p.c_b * ext.damping_factor)
    Fw = np.fft.rfft(F)
    # upward acceleration = ω² × downward displacement
    As = Kq * Hs * A * to_v + amp * np.fft.rfft(a_qs) - w ** 2 * Hs * Fw
    if location == "sleeper":
        return a_qs + np.fft.irfft(As, n)
    Av = A * to_v
    return a_qs + np.fft.irfft((Av + a_v * Kp * As) / (1 + a_v * Kp), n)


def _contact_loop(ush, vsh, kern, kernv, gap, kb, cb):
    """Ballast contact force [N] on the voided sleeper, sample by sample.

    u[n] = ush[n] − Σ_{m≥0} kern[m] F[n−m] and u̇[n] = vsh[n] − Σ kernv[m] F[n−m] (kern, kernv:
    the sleeper's displacement and velocity impulse responses × Δt, the same receptance as the
    frequency-domain solution, so that the linear limit F = K_b(ω) U is reproduced exactly);
    F[n] = max(0, kb (u[n] − gap) + cb u̇[n]) while u[n] > gap, else 0; the current sample is
    solved implicitly. (A backward-difference velocity put a half-sample lag on the ballast
    damping, which at 200 Hz exceeds the ballast stiffness: 7 % error in the linear limit.)
    """
    ush, vsh = np.ascontiguousarray(ush, float), np.ascontiguousarray(vsh, float)
    kern, kernv = np.ascontiguousarray(kern, float), np.ascontiguousarray(kernv, float)
    idx = np.flatnonzero(ush > gap - 0.5 * abs(gap))
    start = int(idx[0]) if idx.size else ush.size
    return _compiled_contact_kernel()(ush, vsh, kern, kernv, float(gap), float(kb), float(cb), start)


def _compiled_contact_kernel():
    """:func:`_contact_kernel` compiled by numba on first use (:mod:`solvers.diagnosis._kernels`:
    a diagnosis pays the compiler's start-up once, other users of this module never)."""
    from solvers.diagnosis._kernels import compiled
    return compiled(_contact_kernel)


def _contact_kernel(ush, vsh, kern, kernv, gap, kb, cb, start):
    """The sample loop of :func:`_contact_loop` (run compiled): the same operations in the
    same order as the NumPy loop it replaced (bit-identical), which took 40–250 ms a call in
    Python — and a model holding a voided sleeper calls it on every run of every later fit."""
    n, L = ush.size, kern.size
    k0, kv0 = kern[0], kernv[0]
    c = np.zeros(n + L)
    cv = np.zeros(n + L)
    F = np.zeros(n)
    den = 1.0 + kb * k0 + cb * kv0
    for i in range(start, n):
        a = ush[i] - c[i]
        if a <= gap:
            continue
        Fi = (kb * (a - gap) + cb * (vsh[i] - cv[i])) / den
        if Fi > 0.0:
            F[i] = Fi
            for j in range(1, L):
                c[i + j] += Fi * kern[j]
                cv[i + j] += Fi * kernv[j]
    return F


#: Channel locations a resonance can be put on (``Extension.resonance[3]``; ``Passage.location``).
RESONANCE_LOCATIONS = ("sleeper", "rail")


def resonance_acts_on(ext: Extension, location: str | None) -> bool:
    """Whether ``ext.resonance`` acts on a channel at ``location`` ('sleeper'/'rail'; None: a
    caller that does not know its channel, which gets every resonance)."""
    if ext.resonance is None:
        return False
    at = ext.resonance[3] if len(ext.resonance) > 3 else None
    return at is None or location is None or at == location


def chain_response(f, ext: Extension, location: str | None = None) -> np.ndarray:
    """Complex factor of the recording chain and the unmodelled resonance of ``ext`` at f [Hz]
    on a channel at ``location`` (a resonance with a location acts on that channel only)."""
    H = np.ones(np.size(f), complex)
    if resonance_acts_on(ext, location):
        fr, zeta, g = ext.resonance[:3]
        w, wr = 2 * np.pi * f, 2 * np.pi * fr
        H *= 1 + g * w ** 2 / (wr ** 2 - w ** 2 + 2j * zeta * wr * w)
    if ext.sensor_fc is not None:
        b, aa = signal.butter(int(ext.sensor_order), 2 * np.pi * ext.sensor_fc, analog=True)
        _, h = signal.freqs(b, aa, 2 * np.pi * f)
        H *= h
    return H


def _chain(a, fs, ext: Extension, location: str | None = None):
    """Recording-chain and unmodelled-resonance factors applied in the frequency domain."""
    if ext.sensor_fc is None and not resonance_acts_on(ext, location):
        return a
    n = a.size
    f = np.fft.rfftfreq(n, 1 / fs)
    return np.fft.irfft(np.fft.rfft(a) * chain_response(f, ext, location), n)


def with_speed(pa: Passage, speed: float) -> Passage:
    return replace(pa, speed=speed)
