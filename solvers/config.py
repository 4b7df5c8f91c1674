"""The scenario contract: one pydantic model shared by solvers, API, CLI and browser.

Every field states its unit in brackets in its description, so the OpenAPI document,
``/api/v1/schema`` and the browser forms show it. Values are SI throughout.
Validation rejects impossible values with a message naming the field.

Nomenclature follows ``docs/nomenclature.md``.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
import typing
from typing import Annotated, Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from solvers.constants import RAIL_STEEL_DENSITY, RAIL_STEEL_YOUNG_MODULUS, STANDARD_GRAVITY
from solvers.timeseries import RailProfile, TimeSeries
from solvers.track.config import Defects, TimeDomainOptions

G_STANDARD = STANDARD_GRAVITY  # standard gravity [m/s²], solvers.constants

Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class _Model(BaseModel):
    # allow_inf_nan=False: NaN/Infinity are refused in every float field (named in the error)
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False)


# --------------------------------------------------------------------------- track
class Rail(_Model):
    """Rail section (one rail). Defaults: UIC 45 (EN 13674-4 ``45E1`` close values)."""

    name: str = Field("UIC45", description="Rail section name [-]")
    E: Pos = Field(RAIL_STEEL_YOUNG_MODULUS, description="Young's modulus of rail steel [Pa]")
    nu: float = Field(0.3, ge=0, lt=0.5, description="Poisson's ratio of rail steel [-]")
    density: Pos = Field(RAIL_STEEL_DENSITY, description="Density of rail steel [kg/m³]")
    area: Pos = Field(5.73e-3, description="Cross-section area of one rail [m²] (UIC 45: 57.3 cm²)")
    second_moment: Pos = Field(1.61e-5, description="Second moment of area about the horizontal axis, one rail [m⁴] (UIC 45: 1610 cm⁴)")
    shear_coefficient: float = Field(0.4, gt=0, le=1, description="Timoshenko shear coefficient κ of the rail section [-] (0.4 typical for rails, Knothe & Grassie 1993)")
    stiffness: Optional[Pos] = Field(None, description="Equivalent vertical stiffness of the rail per axle used in the series spring of paper 000 eq 6 [N/m]")
    loss_factor: NonNeg = Field(0.0, le=1.0, description="Hysteretic loss factor η_r of the rail steel [-]: E and G become E(1+iη_r), G(1+iη_r) in the frequency-domain analyses (receptance); the time-domain analyses do not use it (a warning says so). e.g. 0.02 in the rolland reference case (mantelmax/rolland, UIC60 rail data)")

    @property
    def mass_per_length(self) -> float:
        """Mass per unit length of one rail [kg/m]."""
        return self.density * self.area

    @property
    def G(self) -> float:
        """Shear modulus [Pa]."""
        return self.E / (2 * (1 + self.nu))


class RailPad(_Model):
    stiffness: Pos = Field(..., description="Vertical stiffness of one rail pad (one rail seat) [N/m]")
    damping: NonNeg = Field(..., description="Viscous damping of one rail pad [N·s/m]; force c_p·du/dt, used by every analysis")
    loss_factor: NonNeg = Field(0.0, le=5.0, description="Hysteretic loss factor η_p of one rail pad [-]: complex stiffness k_p(1+iη_p), frequency-independent damping, added to the viscous part in the frequency-domain analyses (receptance); the time-domain analyses do not use it (a warning says so). e.g. 0.25 in the rolland reference case (mantelmax/rolland tests/test_analytical_methods.py)")
    thickness: Pos = Field(0.01, description="Physical pad thickness [m]")


class Sleeper(_Model):
    mass: Pos = Field(..., description="Mass of one whole sleeper [kg]")
    spacing: Pos = Field(..., description="Centre-to-centre sleeper spacing [m]")
    length: Pos = Field(2.0, description="Sleeper length across the track [m]")
    width: Pos = Field(0.24, description="Sleeper width along the track (laser-visible top) [m]")
    height: Pos = Field(0.14, description="Sleeper height [m]")


class BallastMass(_Model):
    """One lumped ballast/subgrade mass layer below each rail seat (paper 004)."""

    mass: Pos = Field(..., description="Participating ballast mass per rail seat [kg]")
    stiffness: Pos = Field(..., description="Stiffness below this mass per rail seat [N/m]")
    damping: NonNeg = Field(..., description="Damping below this mass per rail seat [N·s/m]")
    loss_factor: NonNeg = Field(0.0, le=5.0, description="Hysteretic loss factor of the stiffness below this mass [-]: complex stiffness k(1+iη) in the frequency-domain analyses only")


class Ballast(_Model):
    stiffness: Pos = Field(..., description="Ballast vertical stiffness per rail seat (half sleeper) in the discrete model [N/m]")
    damping: NonNeg = Field(..., description="Ballast viscous damping per rail seat [N·s/m]; used by every analysis")
    loss_factor: NonNeg = Field(0.0, le=5.0, description="Hysteretic loss factor η_b of the ballast [-]: complex stiffness k_b(1+iη_b) in the frequency-domain analyses (receptance); the time-domain analyses do not use it (a warning says so). e.g. 1.0 in the rolland reference case (mantelmax/rolland tests/test_analytical_methods.py)")
    thickness: Pos = Field(0.3, description="Ballast layer thickness [m]")
    masses: list[BallastMass] = Field(default_factory=list, description="Optional lumped ballast/subgrade masses below each rail seat, top to bottom (paper 004) [-]")


class ContinuumLayer(_Model):
    """One layer of the plane-strain model of paper 000 (Kelvin–Voigt viscoelastic)."""

    name: str = Field(..., description="Layer name [-]")
    E: Pos = Field(..., description="Young's modulus [Pa]")
    nu: float = Field(..., ge=0, lt=0.5, description="Poisson's ratio [-], in [0, 0.5)")
    density: Pos = Field(..., description="Mass density [kg/m³]")
    thickness: Optional[Pos] = Field(None, description="Layer thickness [m]; None for the bottom half-space, or derived from element_stiffness")
    element_stiffness: Optional[Pos] = Field(None, description="Vertical stiffness per axle of the discrete element this layer represents [N/m]; when set, the thickness follows from the paper's equivalence rule")
    mu_star: NonNeg = Field(0.0, description="Damping coefficient μ* of the operator μ + μ*∂/∂t [Pa·s]")
    lam_star: NonNeg = Field(0.0, description="Damping coefficient λ* of the operator λ + λ*∂/∂t [Pa·s]")
    loss_factor: NonNeg = Field(0.0, le=2.0, description="Hysteretic loss factor η of this layer [-]: λ(1+iη), μ(1+iη) beside the Kelvin–Voigt λ*, μ*, in the passage's k–ω solution (frequency-independent loss per cycle; the calibration fits μ*, λ* only)")

    @property
    def lam(self) -> float:
        """First Lamé parameter λ [Pa]."""
        return self.E * self.nu / ((1 + self.nu) * (1 - 2 * self.nu))

    @property
    def mu(self) -> float:
        """Shear modulus μ [Pa]."""
        return self.E / (2 * (1 + self.nu))


class Track(_Model):
    gauge: Pos = Field(1.435, description="Track gauge [m]")
    rail: Rail = Field(default_factory=Rail, description="Rail section [-]")
    # "x-unused-by": the analyses that never read the field (the form folds it for them);
    # from the code: solvers/passage.py (passage, and calibration through run_passage) reads
    # track.layers, track.rail and track.sleeper.spacing only; solvers/track (time_domain,
    # receptance, hammer, laser_scan) never reads track.layers. tests/solvers/test_unused_fields.py
    pad: RailPad = Field(..., description="Rail pads [-]", json_schema_extra={"x-unused-by": ["passage", "calibration"]})
    sleeper: Sleeper = Field(..., description="Sleepers [-]")
    ballast: Ballast = Field(..., description="Ballast (discrete model) [-]", json_schema_extra={"x-unused-by": ["passage", "calibration"]})
    layers: list[ContinuumLayer] = Field(default_factory=list, description="Continuous layers of the analytical model from the top (rail pad) down; the last is a half-space [-]",
                                         json_schema_extra={"x-unused-by": ["time_domain", "receptance", "hammer", "laser_scan"]})

    @model_validator(mode="after")
    def _check_layers(self):
        if self.layers:
            for i, L in enumerate(self.layers[:-1]):
                if L.thickness is None and L.element_stiffness is None:
                    raise ValueError(f"track.layers[{i}] ({L.name}): give thickness [m] or element_stiffness [N/m]; only the last layer is a half-space")
            last = self.layers[-1]
            if last.thickness is not None or last.element_stiffness is not None:
                raise ValueError(f"track.layers[{len(self.layers)-1}] ({last.name}): the last layer is the half-space, leave thickness and element_stiffness empty")
        return self


# --------------------------------------------------------------------------- vehicle
class Contact(_Model):
    """Wheel–rail contact geometry for Hertz theory (paper 000 eqs 7–10)."""

    wheel_radius: Pos = Field(0.425, description="Wheel rolling (longitudinal) radius R_W [m]")
    wheel_transverse_radius: Optional[Pos] = Field(0.6, description="Wheel transverse profile radius R_WT [m]; None = flat (infinite)")
    rail_radius: Optional[Pos] = Field(None, description="Rail longitudinal radius R_R [m]; None = straight rail (infinite)")
    rail_transverse_radius: Optional[Pos] = Field(0.305, description="Rail head transverse radius R_RT [m]; None = flat")
    E: Pos = Field(RAIL_STEEL_YOUNG_MODULUS, description="Young's modulus of wheel and rail steel [Pa]")
    nu: float = Field(0.3, ge=0, lt=0.5, description="Poisson's ratio of wheel and rail steel [-]")
    model: Literal["hertz", "paper002", "linear"] = Field("hertz", description="Contact law: Hertz from the radii (paper 000 eq 10), paper 002 eq 8 (G from the wheel radius), or linearised [-]")
    hertz_constant: Optional[Pos] = Field(None, description="Hertz constant K_H of one wheel, F = K_H·δ^1.5 [N/m^1.5], given directly (e.g. to reproduce another tool's contact; from a flexibility G of δ = G·F^(2/3): K_H = G^(-3/2)); None: from the radii and E, ν ('hertz') or from the wheel radius ('paper002'). Overrides both rules when set")


class Car(_Model):
    name: str = Field("car", description="Car name [-]")
    length: Pos = Field(..., description="Car length over couplers [m]")
    bogie_distance: Pos = Field(..., description="Distance between bogie centres [m]")
    wheelbase: Pos = Field(..., description="Axle distance within a bogie [m]")
    front_overhang: NonNeg = Field(..., description="Distance from car front to the first bogie centre minus half wheelbase, i.e. car front to first axle [m]")
    unsprung_mass: Pos = Field(..., description="Unsprung mass per axle m1 (wheelset, half axle-box) [kg]")
    sprung_mass: Pos = Field(..., description="Sprung mass per axle m2 (share of bogie frame and car body) [kg]")
    primary_stiffness: Pos = Field(..., description="Primary suspension stiffness per axle k2 [N/m]")
    primary_damping: NonNeg = Field(..., description="Primary suspension damping per axle c2 [N·s/m]")
    bogie_mass: Optional[Pos] = Field(None, description="Bogie frame mass [kg] (bogie/car-body option)")
    body_mass: Optional[Pos] = Field(None, description="Car body mass [kg] (bogie/car-body option)")
    body_pitch_inertia: Optional[Pos] = Field(None, description="Car body pitch moment of inertia [kg·m²]")
    secondary_stiffness: Optional[Pos] = Field(None, description="Secondary suspension stiffness per bogie [N/m]")
    secondary_damping: Optional[NonNeg] = Field(None, description="Secondary suspension damping per bogie [N·s/m]")

    @model_validator(mode="after")
    def _geometry(self):
        last = self.front_overhang + self.bogie_distance + self.wheelbase
        if last > self.length + 1e-9:
            raise ValueError(f"car {self.name!r}: the last axle at {last:.3f} m lies beyond the car length {self.length} m")
        return self

    def axle_offsets(self) -> list[float]:
        """Axle positions from the car front [m], four axles (two bogies)."""
        a = self.front_overhang
        return [a, a + self.wheelbase, a + self.bogie_distance, a + self.bogie_distance + self.wheelbase]

    @property
    def static_axle_load(self) -> float:
        """Static load per axle Q = (m1 + m2)·g [N]."""
        return (self.unsprung_mass + self.sprung_mass) * G_STANDARD


class Train(_Model):
    name: str = Field("train", description="Train name [-]")
    cars: list[Car] = Field(..., min_length=1, description="Cars from the front [-]")

    def axle_positions(self) -> np.ndarray:
        """Axle positions behind the first axle [m], increasing."""
        pos, front = [], 0.0
        for car in self.cars:
            pos += [front + a for a in car.axle_offsets()]
            front += car.length
        p = np.asarray(pos)
        return p - p[0]

    def axle_cars(self) -> list[Car]:
        return [c for c in self.cars for _ in range(4)]


# --------------------------------------------------------------------------- irregularity
class RandomRoughness(_Model):
    """Random vertical rail roughness generated from a seed."""

    kind: Literal["butterworth", "psd"] = Field("psd", description="'butterworth': paper 002's low-pass-filtered white noise; 'psd': the standard form S(n) = A·nc²/(n²+nc²)... see solvers.track.roughness [-]")
    rms: Pos = Field(1e-4, description="RMS roughness amplitude [m]")
    wavelength_min: Pos = Field(0.05, description="Shortest wavelength kept [m]")
    wavelength_max: Pos = Field(30.0, description="Longest wavelength kept [m]")
    seed: int = Field(0, description="Random seed [-]")


class Sensor(_Model):
    name: str = Field(..., description="Sensor name [-]")
    location: Literal["rail", "sleeper", "ground"] = Field("sleeper", description="Where the sensor sits [-]")
    x: float = Field(0.0, allow_inf_nan=False, description="Position along the track relative to the reference sleeper [m]")
    depth: NonNeg = Field(0.0, description="Depth below the sleeper top [m] (0 = on the sleeper; in the layered model, measured from the top of the second layer, i.e. below the rail-pad layer; ignored for location 'rail')")
    fs: Pos = Field(8192.0, description="Sample rate [Hz]")
    bandwidth: Optional[Pos] = Field(None, description="Upper limit of the sensor bandwidth [Hz] (None: fs/2)")
    noise_rms: NonNeg = Field(0.0, description="Sensor noise RMS added to simulated records [m/s²]")

    @model_validator(mode="after")
    def _bw(self):
        if self.bandwidth is not None and self.bandwidth > self.fs / 2:
            raise ValueError(f"sensor {self.name!r}: bandwidth {self.bandwidth} Hz exceeds the Nyquist frequency fs/2 = {self.fs/2} Hz")
        return self


# --------------------------------------------------------------------------- analyses
class PassageAnalysis(_Model):
    """Analytical five-layer passage (paper 000)."""

    kind: Literal["passage"] = "passage"
    n_harmonics: int = Field(3, ge=0, le=50, description="Number of dynamic harmonic loads taken from the quarter-car force [-]")
    duration: Optional[Pos] = Field(None, description="Record length [s]; None: train passage plus margins")
    margin: NonNeg = Field(1.0, description="Time before the first and after the last axle passes the sensor [s]")
    load_width: Pos = Field(2.0, description="Width across the track over which the 2-D model spreads one axle load (sleeper length) [m]")
    equivalence_length: Optional[Pos] = Field(None, description="Length along the track over which one axle's element stiffness acts in the equivalence rule [m]; None: sleeper spacing")
    quarter_car_method: Literal["exact", "paper"] = Field("exact", description="Quarter-car integrator: exact discretisation, or the paper's first-order scheme (eqs 13–14) [-]")


class TimeDomainAnalysis(_Model):
    """Time-domain vehicle–track interaction on discrete sleepers (paper 002)."""

    kind: Literal["time_domain"] = "time_domain"
    options: TimeDomainOptions = Field(default_factory=TimeDomainOptions, description="Integration and discretisation options [-]")


class ReceptanceAnalysis(_Model):
    kind: Literal["receptance"] = "receptance"
    f_min: Pos = Field(5.0, description="Lowest frequency [Hz]")
    f_max: Pos = Field(2000.0, description="Highest frequency [Hz]")
    n_freq: int = Field(400, ge=10, le=20000, description="Number of frequencies (log-spaced) [-]")
    positions: list[Literal["on_support", "mid_span"]] = Field(default_factory=lambda: ["on_support", "mid_span"], description="Excitation positions [-]")
    options: TimeDomainOptions = Field(default_factory=TimeDomainOptions, description="Track model options (rail beam theory, elements per span, time step) [-]")

    @model_validator(mode="after")
    def _range(self):
        if self.f_min >= self.f_max:
            raise ValueError(f"analysis.f_min ({self.f_min} Hz) must be below analysis.f_max ({self.f_max} Hz)")
        return self


class HammerAnalysis(_Model):
    kind: Literal["hammer"] = "hammer"
    position: Literal["on_support", "mid_span"] = Field("on_support", description="Impact position [-]")
    n_impacts: int = Field(5, ge=1, le=100, description="Number of averaged impacts [-]")
    noise_rms: NonNeg = Field(0.0, description="Response noise RMS [m/s²]")
    f_max: Pos = Field(2000.0, description="Upper frequency of interest [Hz]")
    options: TimeDomainOptions = Field(default_factory=TimeDomainOptions, description="Track model options (rail beam theory, elements per span, time step) [-]")


class LaserScanAnalysis(_Model):
    kind: Literal["laser_scan"] = "laser_scan"
    wheel_laser_shift: float = Field(0.0, allow_inf_nan=False, description="Distance from the contact point to the laser spot Δx [m] (paper 002)")
    n_sleepers: int = Field(5, ge=1, le=200, description="Number of sleepers estimated [-]")
    nperseg: int = Field(256, ge=16, description="Segment length of the H1 estimator [samples]")
    options: TimeDomainOptions = Field(default_factory=TimeDomainOptions, description="Track model options (rail beam theory, elements per span, time step; run-in and duration are set by the scan) [-]")


class CalibrationAnalysis(_Model):
    """Fit layer damping to a measured accelerogram by minimising RMSD (paper 000)."""

    kind: Literal["calibration"] = "calibration"
    measurement_id: Optional[str] = Field(None, description="Id of an uploaded measurement; the service resolves it into 'measured' [-]")
    measured: Optional[TimeSeries] = Field(None, description="The measured accelerogram (SI) [-]")
    sensor: str = Field(..., description="Name of the scenario sensor the measurement corresponds to [-]")
    parameters: list[Literal["mu_star", "lam_star"]] = Field(default_factory=lambda: ["mu_star"], min_length=1, description="Which damping coefficients to fit [-]")
    layers: Optional[list[int]] = Field(None, description="Indices of the layers whose damping is fitted (default: all) [-]")
    max_evaluations: int = Field(60, ge=5, le=2000, description="Most forward runs of the fit [-]")
    passage: PassageAnalysis = Field(default_factory=PassageAnalysis, description="Options of the forward passage runs [-]")

    @model_validator(mode="after")
    def _need_data(self):
        if self.measured is None and self.measurement_id is None:
            raise ValueError("analysis: calibration needs 'measured' (a time series) or 'measurement_id' (an upload)")
        return self


class SweepAnalysis(_Model):
    kind: Literal["sweep"] = "sweep"
    parameter: str = Field(..., description="Dotted path of the swept scenario field, e.g. 'track.ballast.stiffness' [-]")
    values: list[float] = Field(..., min_length=1, max_length=1000, description="Values of the swept field, in that field's unit [-]")
    base_kind: Literal["passage", "time_domain", "receptance"] = Field("passage", description="The analysis run at each value [-]")


from solvers.diagnosis_schema import DiagnosisOptions  # noqa: E402  (no cycle: it imports no solver)


class DiagnoseAnalysis(_Model):
    """Diagnose measured passages against this scenario (solvers.diagnosis, docs/diagnosis.md)."""

    kind: Literal["diagnose"] = "diagnose"
    passages: list[dict] = Field(default_factory=list, description="Measured passages, each {records: [TimeSeries], reported_speed [m/s], first_axle_time [s] or null, rail_profile or null}; the service resolves upload ids (validated by solvers.diagnosis.MeasuredPassage) [-]")
    # the JSON-schema default {} (the server fills the option defaults): a form that starts a
    # new analysis from the schema then sends only what the user set
    options: DiagnosisOptions = Field(default_factory=DiagnosisOptions, json_schema_extra={"default": {}},
                                      description="Diagnosis options (each field states its unit) [-]")


from solvers.rig.config import RigAnalysis  # noqa: E402  (the TRADYS rig, paper 004)
from solvers.turnout.config import ModesAnalysis, TurnoutImpactAnalysis, TurnoutPassageAnalysis  # noqa: E402  (turnouts, paper 001)
from solvers.vehicle_dynamics.config import VehicleDynamicsAnalysis  # noqa: E402  (paper 003)
from solvers.transfer.config import DecayRateAnalysis, HammerRecordAnalysis, LaserRecordAnalysis  # noqa: E402  (measured hammer tests, docs/hammer.md)

# --------------------------------------------------------------------------- the analysis registry
#: kind -> config model of every analysis a Scenario accepts: the built-in ones below, then the
#: plug-ins (``solvers.run.register_analysis``, docs/plugins.md). ``Analysis``, the discriminated
#: union of ``Scenario.analysis``, is built from it and rebuilt when a plug-in adds a kind.
_ANALYSIS_MODELS: dict[str, type[BaseModel]] = {}
_KIND = re.compile(r"[a-z][a-z0-9_]{0,49}\Z")


def _kind_of(model: type) -> str:
    f = getattr(model, "model_fields", {}).get("kind") if isinstance(model, type) else None
    if f is None or not isinstance(f.default, str) or typing.get_args(f.annotation) != (f.default,):
        raise TypeError(f"{getattr(model, '__name__', model)!r}: an analysis config is a pydantic model with a field "
                        "kind: Literal['<name>'] = '<name>'")
    if not _KIND.match(f.default):
        raise ValueError(f"kind: {f.default!r}: lower-case letters, digits and '_', starting with a letter, at most 50")
    return f.default


def register_analysis_model(model: type[BaseModel]) -> str:
    """Add an analysis config model to the ``Scenario.analysis`` union; returns its kind.

    The model needs ``kind: Literal['<name>'] = '<name>'``. Registering the same class again
    is a no-op (a module imported twice); another class for a kind already taken is refused
    (ValueError): a plug-in cannot silently replace a built-in analysis' contract."""
    kind = _kind_of(model)
    old = _ANALYSIS_MODELS.get(kind)
    if old is model:
        return kind
    if old is not None:
        raise ValueError(f"kind: {kind!r} is already the analysis {old.__module__}.{old.__qualname__}; "
                         f"{model.__module__}.{model.__qualname__} needs another kind")
    _ANALYSIS_MODELS[kind] = model
    if "Scenario" in globals():  # a plug-in after the contract was built: rebuild it
        _rebuild_analysis_union()
    return kind


def analysis_kinds() -> list[str]:
    """Every analysis kind a Scenario accepts (built-in first, then plug-ins, in registration order)."""
    return list(_ANALYSIS_MODELS)


def analysis_model(kind: str) -> type[BaseModel]:
    """The config model of analysis ``kind``; ValueError naming the kinds when unknown."""
    if kind not in _ANALYSIS_MODELS:
        raise ValueError(f"analysis.kind: {kind!r} is not an analysis kind; kinds: {', '.join(_ANALYSIS_MODELS)}")
    return _ANALYSIS_MODELS[kind]


def _analysis_union():
    return Annotated[Union[tuple(_ANALYSIS_MODELS.values())], Field(discriminator="kind")]


for _m in (PassageAnalysis, TimeDomainAnalysis, ReceptanceAnalysis, HammerAnalysis,
           LaserScanAnalysis, CalibrationAnalysis, SweepAnalysis, DiagnoseAnalysis, RigAnalysis,
           ModesAnalysis, TurnoutImpactAnalysis, TurnoutPassageAnalysis, VehicleDynamicsAnalysis,
           HammerRecordAnalysis, DecayRateAnalysis, LaserRecordAnalysis):
    register_analysis_model(_m)
del _m

Analysis = _analysis_union()


class Scenario(_Model):
    """A complete, validated description of one TrackVib analysis."""

    name: str = Field("scenario", description="Scenario name [-]")
    description: str = Field("", description="Free text [-]")
    track: Track = Field(..., description="Track [-]")
    train: Train = Field(..., description="Train consist [-]")
    contact: Contact = Field(default_factory=Contact, description="Wheel–rail contact [-]")
    speed: Pos = Field(..., description="Train speed [m/s]")
    rail_profile: Optional[RailProfile] = Field(None, description="Measured vertical rail profile: position [m] and elevation [m] (solvers.timeseries.RailProfile) [-]")
    roughness: Optional[RandomRoughness] = Field(None, description="Random rail roughness [-]")
    defects: Defects = Field(default_factory=Defects, description="Track and wheel defects (time-domain model) [-]")
    sensors: list[Sensor] = Field(default_factory=lambda: [Sensor(name="sleeper")], min_length=1, description="Sensors [-]")
    analysis: Analysis = Field(default_factory=PassageAnalysis, description="The analysis to run [-]")
    seed: int = Field(0, description="Seed of every random number in the run [-]")
    sources: dict[str, str] = Field(default_factory=dict, description="Where each parameter value comes from: dotted field path → source [-]")

    @field_validator("sensors")
    @classmethod
    def _unique_sensors(cls, v):
        from collections import Counter
        dup = sorted(n for n, k in Counter(s.name for s in v).items() if k > 1)  # linear: 40 000 sensors in ms
        if dup:
            raise ValueError(f"sensor names must be unique; repeated: {', '.join(dup)}")
        return v

    def scenario_hash(self) -> str:
        """SHA-256 of the canonical JSON (provenance and result cache key)."""
        return hashlib.sha256(canonical_json(self).encode()).hexdigest()


def _refers_to(annotation, targets: tuple) -> bool:
    """Whether a type annotation mentions one of ``targets`` (through Optional, list, dict...)."""
    if isinstance(annotation, type) and issubclass(annotation, targets):
        return True
    return any(_refers_to(a, targets) for a in typing.get_args(annotation))


def _models_below(cls: type) -> list[type]:
    out, stack = [], list(cls.__subclasses__())
    while stack:
        c = stack.pop()
        out.append(c)
        stack.extend(c.__subclasses__())
    return out


def _rebuild_analysis_union() -> None:
    """Rebuild ``Scenario`` with the union of the registered kinds, then every model that holds
    a Scenario (the API's JobCreate, the diagnosis inputs...), transitively: pydantic copies a
    field model's schema into the holder's when the holder is built."""
    global Analysis
    Analysis = _analysis_union()
    Scenario.model_fields["analysis"].annotation = typing.get_args(Analysis)[0]
    Scenario.model_rebuild(force=True)
    done: tuple = (Scenario,)
    while True:
        holders = [m for m in _models_below(BaseModel) if m not in done and not m.__pydantic_generic_metadata__["origin"]
                   and any(_refers_to(f.annotation, done) for f in m.model_fields.values())]
        if not holders:
            return
        for m in holders:
            m.model_rebuild(force=True)
        done += tuple(holders)


def __getattr__(name: str):
    # RailProfileSamples(position, elevation) was this module's copy of the profile model;
    # the one model is solvers.timeseries.RailProfile (same field names). Removed in 1.0.
    if name == "RailProfileSamples":
        import warnings
        warnings.warn("solvers.config.RailProfileSamples is deprecated; use solvers.timeseries.RailProfile "
                      "(the same fields: position, elevation)", DeprecationWarning, stacklevel=2)
        return RailProfile
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def canonical_json(model: BaseModel) -> str:
    return json.dumps(model.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))


def scenario_schema() -> dict:
    """The scenario JSON Schema (served at /api/v1/schema, drives the browser forms)."""
    return Scenario.model_json_schema()


def with_changes(scenario: Scenario, changes: dict[str, object]) -> Scenario:
    """Return a re-validated copy with dotted-path fields replaced (used by sweeps and fits).

    ``changes = {"track.ballast.stiffness": 7e7, "track.layers.0.mu_star": 4e5}``
    """
    data = scenario.model_dump(mode="python")
    for path, value in changes.items():
        if "." not in path and path in data:
            data[path] = value
            continue
        node = data
        keys = path.split(".")
        for k in keys[:-1]:
            child = node[int(k)] if isinstance(node, list) else node[k]
            if isinstance(child, np.ndarray):  # an array field (a rail profile's samples): a list to edit
                child = child.tolist()
                node[int(k) if isinstance(node, list) else k] = child
            node = child
        last = keys[-1]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            if last not in node:
                raise ValueError(f"{path}: no such scenario field")
            node[last] = value
    return Scenario.model_validate(data)


def get_field(scenario: Scenario, path: str):
    node = scenario.model_dump(mode="python")
    for k in path.split("."):
        try:
            node = node[int(k)] if isinstance(node, (list, np.ndarray)) else node[k]
        except (KeyError, IndexError, ValueError):
            raise ValueError(f"{path}: no such scenario field") from None
    return node
