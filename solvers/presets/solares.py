"""Preset ``solares-feve``: paper 000 (FEVE Santander–Liérganes line at Solares, Spain).

Values from the paper's appendix (table 5) and table 2 where it gives them; every other value
is an assumption stated in ``Scenario.sources``.

The equivalence rule of paper 000 (continuous layers whose vertical stiffness equals the
discrete element's) is kept: each layer above the half-space carries the paper's element
stiffness ``k_j`` [N/m per axle] and its thickness follows from
``h_j = E_oed,j · A / k_j`` with ``A = load_width × equivalence_length`` (see
:func:`solvers.passage.layer_thicknesses`). The paper does not give the layer moduli; we choose
the layer thickness a surveyor would measure (pad 20 mm, sleeper 140 mm, ballast 250 mm, ground 1
2 m) and set each modulus so that the rule returns that thickness. This keeps the sensor depths of
the paper (0.2 m in the ballast, 0.5 m in ground 1) inside the layers the paper names.
"""
from __future__ import annotations

import numpy as np

from solvers.config import (Ballast, Car, Contact, ContinuumLayer, PassageAnalysis, Rail,
                            RailPad, Scenario, Sensor, Sleeper, Track, Train)
from solvers.timeseries import RailProfile

KMH = 1 / 3.6

# Equivalence area per axle: load width (sleeper length, metre gauge) × sleeper spacing
LOAD_WIDTH = 2.0          # [m] wooden sleeper length on metre gauge (RENFE/FEVE: 1.9–2.0 m), assumed
SPACING = 0.6             # [m] typical sleeper spacing on FEVE jointed track, assumed
AREA = LOAD_WIDTH * SPACING

# paper 000 appendix (table 5): equivalent element stiffnesses per axle [N/m]
K_RAIL, K_PAD, K_SLEEPER, K_BALLAST, K_GROUND = 7.35e9, 6.56e8, 6.5e8, 2e8, 1e8


def _modulus_for(k: float, h: float, nu: float) -> float:
    """Young's modulus [Pa] such that a layer of thickness h [m] over AREA has stiffness k [N/m].

    Oedometric (constrained) stiffness k = E_oed·A/h, E_oed = E(1−ν)/((1+ν)(1−2ν)).
    """
    e_oed = k * h / AREA
    return e_oed * (1 + nu) * (1 - 2 * nu) / (1 - nu)


def _profile(seed: int = 3800) -> RailProfile:
    """60 m of jointed-rail profile at 0.05 m sampling, synthetic.

    Paper 000 fig. 4 (the measured profile) is not available as numbers, so this is an
    assumption: dipped joints every 12 m (assumed bar length), 1.0 mm deep and 0.6 m long each
    side (cosine dips; dips of 0.5–2 mm are the range discussed by Jenkins et al. 1974), plus
    random vertical irregularity of 0.5 mm RMS at wavelengths 0.3–30 m with a PSD falling as
    k⁻³ (the slope of measured track-geometry spectra, e.g. the FRA class spectra; assumed).
    """
    rng = np.random.default_rng(seed)
    x = np.arange(0.0, 60.0 + 1e-9, 0.05)
    z = np.zeros_like(x)
    for xj in (3.0, 15.0, 27.0, 39.0, 51.0):
        d = np.abs(x - xj)
        z -= np.where(d < 0.6, 1.0e-3 * 0.5 * (1 + np.cos(np.pi * d / 0.6)), 0.0)
    n = x.size
    k = np.fft.rfftfreq(n, 0.05)  # wavenumber [1/m]
    band = (k >= 1 / 30.0) & (k <= 1 / 0.3)
    amp = np.zeros_like(k)
    amp[band] = k[band] ** -1.5  # PSD ∝ k^-3, the slope of measured track geometry spectra
    phase = rng.uniform(0, 2 * np.pi, k.size)
    r = np.fft.irfft(amp * np.exp(1j * phase), n)
    z += 0.5e-3 * r / r.std()
    return RailProfile(position=x, elevation=z)


def solares_feve() -> Scenario:
    nu_pad, nu_sl, nu_b, nu_g1, nu_g2 = 0.45, 0.30, 0.30, 0.35, 0.35
    layers = [
        ContinuumLayer(name="rail pad", E=_modulus_for(K_PAD, 0.02, nu_pad), nu=nu_pad,
                       density=1200.0, element_stiffness=K_PAD, mu_star=4.5e5),
        ContinuumLayer(name="sleeper", E=_modulus_for(K_SLEEPER, 0.14, nu_sl), nu=nu_sl,
                       density=45.0 / (AREA * 0.14), element_stiffness=K_SLEEPER, mu_star=4.0e5),
        ContinuumLayer(name="ballast", E=_modulus_for(K_BALLAST, 0.25, nu_b), nu=nu_b,
                       density=1700.0, element_stiffness=K_BALLAST, mu_star=5.25e5),
        ContinuumLayer(name="ground 1", E=_modulus_for(K_GROUND, 2.0, nu_g1), nu=nu_g1,
                       density=1900.0, element_stiffness=K_GROUND, mu_star=5.25e5),
        ContinuumLayer(name="ground 2", E=3.0e8, nu=nu_g2, density=2000.0, mu_star=5.25e5),
    ]
    car = dict(length=16.5, bogie_distance=11.0, wheelbase=2.1, front_overhang=1.7,
               unsprung_mass=3445.0, sprung_mass=7305.0, primary_stiffness=47.48e6,
               primary_damping=26000.0)
    train = Train(name="CAF S/3800", cars=[Car(name=f"car {i+1}", **car) for i in range(3)])
    track = Track(
        gauge=1.0,
        rail=Rail(name="UIC 45 (45 kg/m)", area=5.73e-3, second_moment=1.61e-5, stiffness=K_RAIL),
        pad=RailPad(stiffness=K_PAD / 2, damping=4.0e4, thickness=0.01),
        sleeper=Sleeper(mass=45.0, spacing=SPACING, length=LOAD_WIDTH, width=0.22, height=0.14),
        ballast=Ballast(stiffness=K_BALLAST / 2, damping=5.0e4, thickness=0.25),
        layers=layers,
    )
    sensors = [Sensor(name="sleeper", location="sleeper", depth=0.0, fs=8192.0, bandwidth=2500.0),
               Sensor(name="ballast 0.2 m", location="ground", depth=0.2, fs=8192.0, bandwidth=2500.0),
               Sensor(name="ground 0.5 m", location="ground", depth=0.5, fs=8192.0, bandwidth=2500.0)]
    sources = {
        "train.cars.*.unsprung_mass": "paper 000 table 5: m1 = 3.445 t per axle",
        "train.cars.*.sprung_mass": "paper 000 table 5: m2 = 7.305 t per axle",
        "train.cars.*.primary_stiffness": "paper 000 table 5: k2 = 47.48 kN/mm",
        "train.cars.*.primary_damping": "paper 000 table 5: c2 = 26000 N·s/m",
        "train.cars.*.length/bogie_distance/wheelbase": "assumed: CAF S/3800 geometry not in the paper; typical metre-gauge EMU car 16.5 m, bogie centres 11.0 m, wheelbase 2.1 m",
        "train.cars": "paper 000: three cars, six bogies (12 axles)",
        "speed": "paper 000: mean speed 25 km/h reported by the drivers",
        "contact.*": "paper 000 table 5: R_W 0.425 m, R_WT 0.6 m, R_R ∞, R_RT 0.305 m; steel E 210 GPa, ν 0.3 (standard)",
        "track.gauge": "paper 000: metre gauge",
        "track.rail": "paper 000: UIC 45 rail (45 kg/m); area 57.3 cm², I 1610 cm⁴ (45 kg/m flat-bottom section, assumed close to EN 13674-4 45E1); k_rail 7.35e6 kN/m from table 5",
        "track.layers.*.element_stiffness": "paper 000 table 5: k_railpad 6.56e5, k_sleeper 6.5e5, k_ballast 2e5, k_ground 1e5 kN/m",
        "track.layers.*.E": "assumed: chosen so the equivalence rule returns thicknesses of 20 mm (pad), 140 mm (wooden sleeper), 250 mm (ballast), 2 m (ground 1); ground 2 E = 300 MPa (stiff soil, c_s ≈ 240 m/s), assumed",
        "track.layers.*.nu": "assumed: pad 0.45 (elastomer), wood 0.3, ballast 0.3, soils 0.35",
        "track.layers.*.density": "assumed: pad 1200, ballast 1700, ground 1900/2000 kg/m³; sleeper layer density = 45 kg sleeper smeared over its cell",
        "track.layers.0-2.mu_star": "paper 000 table 2 (calibrated): 450 000, 400 000, 525 000 Pa·s; λ* 'no influence' → 0",
        "track.layers.3-4.mu_star": "assumed equal to the ballast value (paper 000 calibrates layers 1–3 only)",
        "track.pad/sleeper/ballast (discrete)": "assumed for the time-domain model only: half the per-axle element stiffness per rail seat; wooden sleeper 45 kg",
        "rail_profile": "synthetic (paper 000 fig. 4 is not available as numbers): dipped joints every 12 m, 1.0 mm deep, plus 0.5 mm RMS irregularity (0.3–30 m, PSD ∝ k⁻³), seed 3800; with 18 m bars the 23rd joint harmonic at 25 km/h falls on the 8.8 Hz sprung-mass mode (0.6 % damping) and the force grows without bound",
        "sensors": "paper 000 table 1: 8192 Hz, 0–2500 Hz bandwidth; depths 0 (sleeper), 0.2 m (ballast), 0.5 m (ground) from figs 5–7",
        "analysis.n_harmonics": "paper 000: 'only a few harmonics ... mainly those due to rail joints'",
    }
    return Scenario(
        name="Solares (FEVE), paper 000",
        description="Ballasted metre-gauge track with wooden sleepers on two ground layers; CAF S/3800 "
                    "three-car EMU at 25 km/h; sensors on the sleeper, in the ballast (0.2 m) and ground (0.5 m).",
        track=track, train=train,
        contact=Contact(wheel_radius=0.425, wheel_transverse_radius=0.6, rail_radius=None,
                        rail_transverse_radius=0.305),
        speed=25 * KMH, rail_profile=_profile(), sensors=sensors,
        analysis=PassageAnalysis(n_harmonics=3, load_width=LOAD_WIDTH, equivalence_length=SPACING),
        sources=sources,
    )


PRESETS = {"solares-feve": solares_feve}
