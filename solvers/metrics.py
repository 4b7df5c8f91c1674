"""The metrics each analysis produces: name pattern, unit and meaning.

A metric key is ``name [unit]`` (``Result.metrics``). Names that depend on the scenario carry a
placeholder in braces:

* ``{sensor}``: a sensor's ``name`` (``scenario.sensors``);
* ``{position}``: a force position of the receptance analysis (``analysis.positions``);
* ``{n}``: an index (mode ``n``, 1-based; passage, finding, sleeper fragment, 0-based);
* ``{model}``: ``baseline`` (the nominal model) or ``extended`` (with the diagnosed causes);
* ``{body}``: a body of the vehicle model (the leading wheelset, the bogie frames, the car body);
* ``{field}``: a fitted scenario field (dotted path, e.g. ``track.pad.stiffness``);
* ``{value}``, ``{first}``: a ballast bedding modulus of the sweep and the first one [MN/m^3].

The catalogue is kept honest by ``tests/solvers/test_metrics_catalogue.py``: every metric key
the solvers' source writes has an entry here and every entry a writer there (a static scan),
and the analyses cheap enough to run produce only keys the catalogue of their kind knows.
Used by ``trackvib metrics`` and ``GET /api/v1/metrics``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Optional

PLACEHOLDER = re.compile(r"\{(\w+)\}")


@dataclass(frozen=True)
class MetricSpec:
    pattern: str   #: ``name [unit]`` with placeholders
    meaning: str

    @property
    def unit(self) -> str:
        return self.pattern[self.pattern.rfind("[") + 1:-1]

    @property
    def name(self) -> str:
        return self.pattern[: self.pattern.rfind(" [")]

    def regex(self, with_unit: bool = True) -> re.Pattern:
        parts = PLACEHOLDER.split(self.pattern if with_unit else self.name)  # literal, field, literal, field, ...
        return re.compile("".join(re.escape(p) if i % 2 == 0 else r".+?" for i, p in enumerate(parts)) + r"\Z")

    def expand(self, values: dict[str, list[str]]) -> list[str]:
        """The concrete names for the placeholders known in ``values`` (others stay as written)."""
        out = [self.pattern]
        for field in PLACEHOLDER.findall(self.pattern):
            if field in values and values[field]:
                out = [o.replace("{" + field + "}", v, 1) for o in out for v in values[field]]
        return out


def _c(*rows: tuple[str, str]) -> tuple[MetricSpec, ...]:
    return tuple(MetricSpec(p, m) for p, m in rows)


_CONTACT = (
    ("max_contact_force [N]", "largest wheel–rail contact force of any wheel"),
    ("static_wheel_load [N]", "static load of the heaviest wheel"),
    ("dynamic_factor [-]", "largest contact force over its wheel's static load"),
)

_LEVELS = tuple((f"db.{k} [dB]", f"20·log10(model / measured) of the {w} crossing acceleration (paper 001 tables 1, 3; "
                "with analysis.measured only)") for k, w in (("max", "largest"), ("abs_min", "most negative"), ("rms", "RMS")))

CATALOGUE: dict[str, tuple[MetricSpec, ...]] = {
    "passage": _c(
        ("k1 [N/m]", "equivalent track spring under one axle (paper 000 eq 6)"),
        ("hertz_constant [N/m^1.5]", "Hertz constant K_H of the wheel–rail contact, F = K_H·δ^1.5"),
        ("contact_stiffness_per_axle [N/m]", "linearised Hertz contact stiffness per axle at the static load"),
        ("static_axle_load [N]", "static axle load of the first car group"),
        ("{sensor}.growth_time [s]", "time the sensor's accelerogram takes to grow to its peak (paper 000 criteria)"),
        ("{sensor}.decay_time [s]", "time the sensor's accelerogram takes to decay after the last axle (paper 000 criteria)"),
        ("{sensor}.max_peak [m/s^2]", "largest (positive) acceleration at the sensor"),
        ("{sensor}.abs_min_peak [m/s^2]", "magnitude of the most negative acceleration at the sensor"),
        ("{sensor}.rms [m/s^2]", "RMS acceleration at the sensor over the record"),
        ("{sensor}.ppv [m/s]", "peak particle velocity at the sensor"),
    ),
    "time_domain": _c(
        ("sensor.{sensor}.peak_acceleration [m/s^2]", "largest |acceleration| at the sensor, resampled to its rate and bandwidth"),
        ("sensor.{sensor}.peak_displacement [m]", "largest |displacement| at the sensor (model rate)"),
        *_CONTACT,
        ("min_contact_force [N]", "smallest contact force of any wheel (≤ 0: contact lost)"),
        ("contact_loss_fraction [-]", "fraction of the time steps × wheels without contact"),
        ("dt [s]", "time step of the integration"),
        ("stability_limit_dt [s]", "largest stable time step of the explicit scheme"),
        ("track_length [m]", "length of the modelled track"),
        ("duration [s]", "simulated time"),
    ),
    "receptance": _c(
        ("{position}.static_receptance [m/N]", "rail receptance at the lowest frequency, force at the position (≈ static compliance)"),
        ("sleeper_resonance [Hz]", "frequency of the sleeper-on-ballast resonance peak (20–400 Hz, force on a support)"),
        ("pinned_pinned [Hz]", "pinned–pinned frequency of the rail at mid-span (500–1500 Hz)"),
    ),
    "hammer": _c(
        ("sleeper_resonance [Hz]", "sleeper resonance from the simulated hammer test's H1 (coherent bins, 20–400 Hz)"),
        ("min_coherence_sleeper [-]", "lowest coherence of the sleeper response from 20 Hz to f_max"),
    ),
    "hammer_record": _c(
        ("hits_detected [-]", "impacts found in the force record (accepted or not)"),
        ("hits_accepted [-]", "impacts averaged (not rejected for double hit, overload or record end)"),
        ("frequency_resolution [Hz]", "FRF resolution: sample rate over the samples per hit"),
        ("coherent_band_low [Hz]", "lowest frequency of the coherent band (γ² ≥ coherence_min, force within force_drop)"),
        ("coherent_band_high [Hz]", "highest frequency of the coherent band"),
        ("exponential_window_added_decay [1/s]", "decay rate 1/τ the exponential window adds to every mode (damping ratio + 1/(ω_n·τ))"),
        ("misfit_rms [dB]", "RMS of 20·log10(|α_model|/|α_H1|) over the coherent band, scenario's track"),
        ("misfit_mean [dB]", "mean of 20·log10(|α_model|/|α_H1|) over the coherent band (model level bias)"),
        ("fitted_misfit_rms [dB]", "RMS level misfit over the coherent band of the fitted track"),
        ("fitted.{field} [N/m]", "fitted stiffness (track.pad.stiffness or track.ballast.stiffness)"),
        ("fitted.{field} [N*s/m]", "fitted damping (track.pad.damping or track.ballast.damping)"),
        ("fitted.{field}.sigma [%]", "1σ relative uncertainty of the fitted field (Gauss–Newton covariance)"),
    ),
    "decay_rate": _c(
        ("tests [-]", "hammer tests along the rail used"),
        ("bands [-]", "one-third-octave bands with FRF bins in every test"),
        ("decay_rate_min [dB/m]", "lowest EN 15461 decay rate over the bands"),
        ("decay_rate_min_band [Hz]", "centre of the band with the lowest decay rate"),
        ("farthest_position [m]", "largest distance of a test from the point position"),
        ("decay_rate_misfit_rms [dB]", "RMS over the bands of 10·log10(DR_measured/DR_model)"),
    ),
    "laser_record": _c(
        ("sleepers [-]", "sleepers whose fragment is in the record (the H1 averages over them)"),
        ("fragment_samples [-]", "samples per sleeper fragment (the spot on the sleeper: width/speed)"),
        ("fragment_duration [s]", "duration T of a sleeper fragment"),
        ("frequency_resolution [Hz]", "1/T of the fragment"),
        ("coherent_band_low [Hz]", "lowest frequency of the run of bins with γ² ≥ coherence_min spanning the most octaves"),
        ("coherent_band_high [Hz]", "highest frequency of that run"),
        ("model_peak [Hz]", "frequency of the model sleeper receptance's largest magnitude"),
        ("resolution_bias_at_model_peak [dB]", "level of the model seen through the fragment window re the model, at its peak"),
        ("misfit_to_expected_rms [dB]", "RMS of 20·log10(|Ĥ|/|E[Ĥ]|) over the coherent band (E: the model through the window)"),
        ("misfit_to_model_rms [dB]", "RMS of 20·log10(|Ĥ|/|α_model|) over the coherent band"),
        ("hammer_bias_mean [dB]", "mean of 20·log10(|Ĥ_laser|/|α_hammer|) over the bands where both are coherent"),
        ("hammer_bias_rms [dB]", "RMS of 20·log10(|Ĥ_laser|/|α_hammer|) over that band"),
        ("hammer_phase_bias_mean [rad]", "mean phase of Ĥ_laser/α_hammer over that band"),
    ),
    "laser_scan": _c(
        ("sleeper{n}.fragment_samples [-]", "samples of the laser record on sleeper n"),
        ("sleeper{n}.rms_deviation_80_1000Hz [dB]", "RMS level difference of sleeper n's measured to the model's transfer, 80–1000 Hz"),
        ("frequency_resolution [Hz]", "frequency resolution of the fragment spectra (speed over fragment length)"),
        ("rms_deviation_80_1000Hz [dB]", "RMS level difference over all sleepers, 80–1000 Hz"),
        ("max_contact_force [N]", "largest wheel–rail contact force of the passage"),
    ),
    "calibration": _c(
        ("rmsd_before [-]", "RMSD of the nominal model against the measurement (paper 000 eq 24)"),
        ("rmsd_after [-]", "RMSD of the calibrated model against the measurement (paper 000 eq 24)"),
        ("rmsd_accepted [-]", "1 when rmsd_after ≤ 0.05 (paper 000's acceptance), else 0"),
    ),
    "sweep": (),  # a sweep tabulates its base analysis's metrics (tables.sweep, arrays sweep_*)
    "diagnose": _c(
        ("passage{n}.{model}.rmsd [-]", "RMSD of the model against passage n, both band-passed"),
        ("passage{n}.{model}.rmsd_unfiltered [-]", "RMSD of the model against passage n, unfiltered"),
        ("passage{n}.{model}.rms_measured [m/s^2]", "RMS of passage n's measured acceleration"),
        ("passage{n}.{model}.rms_model [m/s^2]", "RMS of the model's acceleration for passage n"),
        ("passage{n}.{model}.mean_coherence_25_1000Hz [-]", "mean coherence of model and measurement, 25–1000 Hz"),
        ("passage{n}.{model}.third_octave_rms_difference [dB]", "RMS difference of the third-octave levels, 25–1000 Hz"),
        ("passage{n}.first_axle_time [s]", "time of the first axle in passage n's record"),
        ("finding{n}.gain [%]", "improvement of the fit that accepted cause n brings"),
        ("diagnosis.time [s]", "wall time of the diagnosis"),
    ),
    "rig": _c(
        ("static_wheel_load [N]", "static wheel load on the rig"),
        ("max_actuator_force [N]", "largest actuator force"),
        ("min_actuator_force [N]", "smallest actuator force"),
        ("dynamic_factor [-]", "largest actuator force over the static load"),
        ("rms_dynamic_wheel_load [N]", "RMS of the dynamic wheel load (after the start-up)"),
        ("max_imposed_displacement [m]", "largest imposed irregularity displacement"),
        ("constraint_drift_max [m]", "largest drift of the achieved from the imposed displacement"),
        ("constraint_drift_relative [-]", "constraint_drift_max over max_imposed_displacement"),
        ("unsprung_mass_per_rail [kg]", "unsprung mass carried per rail"),
        ("dt [s]", "time step"),
        ("duration [s]", "simulated time"),
        ("amplification_peak_frequency [Hz]", "frequency of the peak of load amplification, 20–150 Hz (coherence > 0.5)"),
        ("amplification_peak [-]", "peak load amplification, 20–150 Hz"),
        ("amplification_50_60Hz [dB]", "mean amplification level, 50–60 Hz"),
        ("load_sensor_shortfall_60_100Hz [dB]", "load sensor's level below the actuator force, 60–100 Hz (paper 004)"),
        ("load_sensor_shortfall_0_30Hz [dB]", "load sensor's level below the actuator force, 1–30 Hz"),
    ),
    "modes": _c(
        ("mode{n}.frequency [Hz]", "eigenfrequency of mode n (1-based, ascending)"),
        ("mode{n}.damping_ratio [-]", "damping ratio of mode n (damped analysis only)"),
        ("ballast_stiffness_per_rail_seat_mean [N/m]", "mean ballast stiffness per rail seat"),
        ("ballast_damping_per_rail_seat_mean [N*s/m]", "mean ballast damping per rail seat"),
        ("sweep.mode1_ratio_{value}_to_{first} [-]", "first eigenfrequency at bedding modulus {value} over that at {first} [MN/m^3]"),
        ("reference.mode1_ratio_{value}_to_{first} [-]", "the same ratio from the paper's reference values"),
    ),
    "turnout_impact": _c(
        ("drop [m]", "depth of the wheel's drop into the flange-way gap"),
        ("impact.vz [m/s]", "wheel's vertical velocity when it reaches the ramp (down positive)"),
        ("impact.dvz [m/s]", "closing speed at the ramp, V_z + V·d/L (paper 001 eq 6)"),
        ("impact.x [m]", "position of the impact along the ramp"),
        ("impact.y [m]", "height of the impact point"),
        ("impact.flight_time [s]", "time the wheel flies over the gap"),
        ("wheel_initial_acceleration [m/s^2]", "wheel's downward acceleration when it leaves the rail, (M + m)·g/m"),
        ("crossing.max_acceleration [g]", "largest crossing acceleration (response run)"),
        ("crossing.abs_min_acceleration [g]", "magnitude of the most negative crossing acceleration (response run)"),
        ("crossing.rms_acceleration [g]", "RMS crossing acceleration (response run)"),
        *_CONTACT,
        ("contact_loss_fraction [-]", "fraction of the time steps without contact (response run)"),
        ("crossing.max_deflection [m]", "largest rail deflection at the crossing (response run)"),
        ("ballast_stiffness_per_rail_seat_at_crossing [N/m]", "ballast stiffness per rail seat under the crossing"),
        ("closing_speed [m/s]", "closing speed of wheel and ramp in the response run"),
        *_LEVELS,
    ),
    "turnout_passage": _c(
        ("crossing.max_acceleration [g]", "largest crossing acceleration"),
        ("crossing.abs_min_acceleration [g]", "magnitude of the most negative crossing acceleration"),
        ("crossing.rms_acceleration [g]", "RMS crossing acceleration"),
        *_CONTACT,
        ("drop [m]", "drop depth into the flange-way gap (0 for a flange-bearing crossing)"),
        ("gap_edge_x [m]", "position of the gap's edge along the track"),
        ("passage.lift_off_sag [m]", "wheel's sag below the undeformed surface at lift-off"),
        ("impact_model_from_sag.x [m]", "impact position of paper 001's model for the drop less the sag"),
        ("impact_model_from_sag.vz [m/s]", "impact velocity of paper 001's model for the drop less the sag"),
        ("passage.landing_x [m]", "where the first wheel lands after the gap's edge (time-domain run)"),
        ("passage.landing_vz [m/s]", "the first wheel's vertical velocity change over its flight"),
        ("passage.flight_time [s]", "the first wheel's flight time"),
        ("impact_model.x [m]", "impact position of paper 001's closed-form model"),
        ("impact_model.vz [m/s]", "impact velocity of paper 001's closed-form model"),
        ("impact_model.flight_time [s]", "flight time of paper 001's closed-form model"),
        *_LEVELS,
    ),
    "vehicle_dynamics": _c(
        ("hunting_frequency [Hz]", "hunting frequency from the leading wheelset's yaw-rate peak"),
        ("hunting_frequency_linear [Hz]", "hunting frequency of the linearised model's least damped mode"),
        ("hunting_damping_ratio_linear [-]", "damping ratio of that mode"),
        ("klingel_frequency_wheelset [Hz]", "kinematic (Klingel) frequency of a free wheelset, V/L_w"),
        ("klingel_frequency_bogie [Hz]", "kinematic frequency of a rigid bogie, V/L_b (more than one wheelset)"),
        ("critical_speed [m/s]", "linear critical speed (NaN: none found in the searched range)"),
        ("max_flange_force [N]", "largest flange contact force"),
        ("max_Y_over_Q [-]", "largest ratio of lateral to vertical wheel force (derailment quotient)"),
        ("min_Q [N]", "smallest vertical wheel force"),
        ("static_wheel_load [N]", "static vertical wheel load"),
        ("{body}.rms_vertical_acceleration [m/s^2]", "RMS vertical acceleration of the body (leading wheelset, frames, car body)"),
        ("{body}.rms_lateral_displacement [m]", "RMS lateral displacement of the leading wheelset"),
        ("{body}.rms_lateral_acceleration [m/s^2]", "RMS lateral acceleration of a body that is not a wheelset"),
        ("dt [s]", "time step"),
        ("distance [m]", "distance run"),
        ("nadal_limit [-]", "Nadal's limit of Y/Q for the flange angle and friction"),
        ("time_over_nadal [s]", "time Y/Q of any wheel exceeds Nadal's limit"),
    ),
}


_PATTERN = re.compile(r"\S(?:.*\S)? \[[^\[\]]+\]\Z")


def check_rows(kind: str, rows) -> None:
    """Refuse a plug-in's metric list that is not ``(pattern "name [unit]", meaning)`` rows
    (ValueError naming the row)."""
    for i, r in enumerate(rows):
        if len(r) != 2 or not all(isinstance(x, str) for x in r):
            raise ValueError(f"metrics[{i}] of {kind!r}: give (pattern, meaning) strings, got {r!r}")
        if not _PATTERN.match(r[0]):
            raise ValueError(f"metrics[{i}] of {kind!r}: {r[0]!r} is not 'name [unit]' (SI unit in brackets, '-' if none)")
        if not r[1].strip():
            raise ValueError(f"metrics[{i}] of {kind!r}: {r[0]!r} needs a meaning")


def register(kind: str, rows) -> None:
    """Add the metric catalogue of a plug-in analysis ``kind`` (solvers.run.register_analysis)."""
    rows = [tuple(r) for r in rows]
    check_rows(kind, rows)
    CATALOGUE[kind] = _c(*rows)


def kinds() -> list[str]:
    return sorted(CATALOGUE)


def catalogue(kind: str) -> tuple[MetricSpec, ...]:
    """The metric specs of analysis ``kind``; ValueError naming the kinds when unknown."""
    if kind not in CATALOGUE:
        raise ValueError(f"kind: {kind!r} is not an analysis kind; kinds: {', '.join(kinds())}")
    return CATALOGUE[kind]


def lookup(kind: str, key: str) -> Optional[MetricSpec]:
    """The spec of ``kind`` a concrete metric key matches, or None."""
    for s in catalogue(kind):
        if s.regex().match(key):
            return s
    return None


def find(key: str) -> list[tuple[str, MetricSpec]]:
    """Every (kind, spec) a metric key (with or without its ``[unit]``) matches."""
    out = []
    for kind, specs in CATALOGUE.items():
        for s in specs:
            if s.regex(with_unit=key.endswith("]")).match(key):
                out.append((kind, s))
    return out


def placeholders_of(scenario) -> dict[str, list[str]]:
    """The values a scenario gives the placeholders it determines (sensor names, positions)."""
    vals: dict[str, list[str]] = {"sensor": [s.name for s in scenario.sensors], "model": ["baseline", "extended"]}
    pos = getattr(scenario.analysis, "positions", None)
    if pos:
        vals["position"] = list(pos)
    return vals


def describe(kind: str, scenario=None) -> list[dict]:
    """Rows ``{name, pattern, unit, meaning}`` for ``kind``; with a scenario, its sensor names
    (and positions) replace the placeholders."""
    vals = placeholders_of(scenario) if scenario is not None else {}
    rows = []
    for s in catalogue(kind):
        for name in s.expand(vals):
            rows.append({"metric": name, "pattern": s.pattern, "unit": s.unit, "meaning": s.meaning})
    return rows
