"""The diagnosis report: the typed findings of a ``diagnose`` result (issues 10 and 17).

``Result.diagnosis`` holds one :class:`DiagnosisReport`: the verdict and its reasons, the
ranked causes, every candidate's :class:`Finding` (fitted parameters, misfits before and after
on the calibration and the validation data, validated gains, 1-sigma uncertainties), the
evidence per cause, the :class:`UnexplainedResidual` and the extended scenario. The solver
fills it (``solvers.diagnosis.api``), the API's OpenAPI shows it (``ResultOut.diagnosis``), and
the browser, the HTML report and the CLI read it. The JSON field names are the keys the
diagnosis wrote into ``Result.info`` before the report was typed, so a client can read either.

A finding's ``parameters`` stay a mapping name → value, so a cause that reports a new
parameter needs no change here. The name carries the unit (:func:`parameter_unit`):
``_m`` [m], ``_hz`` [Hz], ``_m_s`` [m/s], ``_s`` [s], ``_db`` [dB], ``_pct`` [%], ``_rad`` [rad];
no suffix is dimensionless only for factors, ratios, indices and orders (``DIMENSIONLESS``).

This module imports pydantic and :mod:`solvers.diagnosis_schema` only: the result contract
(:mod:`solvers.results`) uses it without importing the diagnosis.
"""
from __future__ import annotations

from typing import Any, Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, computed_field, model_validator

from solvers.diagnosis_schema import CAUSES, NONE, PRIMARY_METRIC, UNEXPLAINED

#: The verdict: claimed causes and the extended model explains the data; nothing claimed and
#: the nominal model explains it; or the final model does not explain it (docs/diagnosis.md).
Verdict = Literal["explained", "none", "unexplained"]
#: The misfits a cause can be judged on (solvers.diagnosis_schema.PRIMARY_METRIC).
MisfitKind = Literal["time", "spectrum", "envelope", "impact"]
#: Unit of each misfit: the RMSD of paper 000 eq 24 is relative; the others are RMS level differences.
MISFIT_UNITS = {"time": "-", "spectrum": "dB", "envelope": "dB", "impact": "dB"}
CauseName = Literal[CAUSES]  # type: ignore[valid-type]
CauseOrVerdict = Literal[CAUSES + (NONE, UNEXPLAINED)]  # type: ignore[valid-type]

#: A fitted parameter's value: a number, an index, or a list of numbers (a series of defects).
ParameterValue = Union[int, float, list[float], None]

_SUFFIX_UNITS = (("_m_s2", "m/s^2"), ("_m_s", "m/s"), ("_hz", "Hz"), ("_m", "m"), ("_s", "s"),
                 ("_db", "dB"), ("_pct", "%"), ("_rad", "rad"))
#: Parameter names without a unit suffix that are dimensionless (indices, orders, factors, ratios).
DIMENSIONLESS = frozenset({"axle", "order", "sleeper", "gain", "peak_amplification", "count"})


def parameter_unit(name: str) -> str:
    """Unit of a finding's parameter from its name: ``'length_m'`` → ``'m'``,
    ``'true_speed_m_s'`` → ``'m/s'``, ``'speed_factor'`` → ``'-'``; ``''`` when the name does not
    state it (a dimensional parameter must carry its unit suffix)."""
    for suffix, unit in _SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    if name in DIMENSIONLESS or name.endswith(("_factor", "_ratio", "_index", "_order", "_count", "_share")):
        return "-"
    return ""


class _ReportModel(BaseModel):
    """Strict models (a key the diagnosis writes must be declared here); when validated with
    ``context={"legacy": True}`` (a result stored before the report was typed) keys unknown
    here are dropped instead of refused. Computed fields read back from JSON are dropped."""

    model_config = ConfigDict(extra="forbid")

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any, info: ValidationInfo) -> Any:
        if not isinstance(data, dict):
            return data
        drop = set(cls.model_computed_fields)
        if info.context and info.context.get("legacy"):
            drop |= set(data) - set(cls.model_fields)
        return {k: v for k, v in data.items() if k not in drop} if drop & set(data) else data


class FindingParameter(_ReportModel):
    """One fitted parameter of a finding with its unit and its reported 1-sigma."""

    name: str = Field(..., description="Parameter name as in Finding.parameters, its unit as suffix (e.g. 'length_m') [-]")
    value: ParameterValue = Field(..., description="Fitted value [unit]")
    unit: str = Field(..., description="Unit from the name's suffix ('-' dimensionless; '' when the name states none) [-]")
    uncertainty: Optional[float] = Field(None, description="Reported 1-sigma [unit]; null when none is reported (integer, bias-dominated or unclaimed) [unit]")


class Finding(_ReportModel):
    """One candidate cause: its fit on the calibration data and its score on the validation data.

    Misfits (``<data>_<kind>_before/after``) are given for the kinds the candidate was scored
    on: always ``time`` [-] (RMSD, paper 000 eq 24, band-passed) and ``spectrum`` [dB] (RMS
    difference of 1/6-octave band levels after the roughness fit); also ``envelope`` [dB] (50 ms
    power envelopes) or ``impact`` [dB] (10 ms power envelopes above 150 Hz) when that is the
    cause's primary misfit. None of them for a failed fit.
    """

    cause: CauseName = Field(..., description="Candidate cause, a name of the catalogue (solvers.diagnosis_schema.CAUSES) [-]")
    rank: Optional[int] = Field(None, ge=1, description="Rank among the first round's candidates (1 = best; in 'findings' only, null in 'accepted' and 'rounds') [-]")
    metric: MisfitKind = Field(..., description="The cause's primary misfit, on which gain_pct is measured: time [-], spectrum, envelope or impact [dB] [-]")
    parameters: dict[str, ParameterValue] = Field(default_factory=dict, description="Fitted parameters, name → value; the name's suffix gives the unit (length_m [m], frequency_hz [Hz], true_speed_m_s [m/s]; factors, ratios and indices dimensionless); empty when the fit failed [unit of each name]")
    nuisance: str = Field("", description="What is refitted per passage on the validation data (e.g. a flat's angular position) [-]")
    channel_location: Optional[Literal["sleeper", "rail"]] = Field(None, description="The one channel the fitted effect acts on, by its sensor's location (a sensor-mount resonance); null: every channel [-]")
    failed: bool = Field(False, description="True when the candidate's fit failed numerically (reported, not raised; the other candidates go on) [-]")
    failure: str = Field("", description="Why the fit failed: exception type and message [-]")
    claimed: bool = Field(..., description="True when the cause is claimed: its effect test passes, the other view is not made worse, and its validated gain reaches min_gain_pct (claim_basis 'gain') or, below it but at half of it or more, two independent fits agree (claim_basis 'agreement'), or, for a cause with an evidence test of its own (the voided sleeper's sleeper/rail transfer), that test passes on the validation data (claim_basis 'evidence') [-]")
    claim_basis: Optional[Literal["gain", "agreement", "evidence"]] = Field(None, description="On what the claim rests: 'gain' (validated gain at its threshold), 'agreement' (the cause fitted independently on the validation data agrees with the calibration fit, both pass the effect test, validated gain at half its threshold or more: core.AGREEMENT_MIN_GAIN_FRACTION) or 'evidence' (the cause's own evidence on the validation data, for a cause the band levels cannot show without the roughness's phase: Cause.evidence_claim, see evidence_claim); null when not claimed [-]")
    evidence_claim: Optional[dict[str, Any]] = Field(None, description="The claim test on the cause's own evidence (Cause.evidence_claim: the void's gain on the sleeper/rail transfer on the validation data), with 'passed' and 'test' in words; null when not tried (claimed before it, effect test failed, other view made worse) or the cause has none [-]")
    agreement: Optional[bool] = Field(None, description="True when the fit on the validation data (over the validation model) agrees with the calibration fit within the cause's resolution (Cause.agree); null when not tested (claimed on gain, effect test failed, gain not positive) or the second fit failed [-]")
    agreement_reason: str = Field("", description="The agreement test in words with both fits' values and its tolerance, or why it was not tested [-]")
    validation_fit_parameters: dict[str, ParameterValue] = Field(default_factory=dict, description="Parameters of the independent fit on the validation data, as 'parameters' (the calibration fit's); empty when not tested [unit of each name]")
    validation_fit_significant: Optional[bool] = Field(None, description="Whether the independent validation fit passes the cause's effect test; null when not tested [-]")
    agreement_seconds: Optional[float] = Field(None, ge=0, description="Wall time of the validation evidence, fit and agreement test; null when not tested [s]")
    effect_significant: bool = Field(..., description="True when the fitted effect exceeds the cause's effect threshold against the nominal [-]")
    effect_test: str = Field("", description="The cause's effect test in words [-]")
    at_search_bound: dict[str, dict[str, Any]] = Field(default_factory=dict, description="Key parameters fitted at a bound of the range searched (within the cause's stated resolution, or the 1-sigma where wider: Cause.search_bounds, core.bound_test), name → {value, bound, side, search_range, tolerance, log, resolution_note}; a claim with any is refused; empty when none [unit of each name]")
    bound_test: str = Field("", description="Why a key parameter at its search bound refuses the claim, in words ('not claimed …' where it refused one); empty when no key parameter lies at a bound [-]")
    gain_pct: Optional[float] = Field(..., description="Validated gain on the primary misfit, 100·(1 − after/before) on the validation data; null when the fit failed [%]")
    other_gain_pct: Optional[float] = Field(None, description="Validated gain on the other view of the data (spectrum for time/envelope/impact causes, time for spectral ones) [%]")
    calibration_gain_pct: Optional[float] = Field(None, description="Gain on the primary misfit on the calibration data the fit saw [%]")
    combined_gain_pct: Optional[float] = Field(None, description="Mean of gain_pct and other_gain_pct, the ranking of unclaimed candidates [%]")
    min_gain_pct: float = Field(..., description="The cause's claim threshold on gain_pct (DiagnosisOptions.min_gain_pct) [%]")
    other_view_used: Optional[bool] = Field(None, description="True when the other view entered the claim (the waveform only where the model predicts it: RMSD before < WAVEFORM_KNOWN_RMSD) [-]")
    calibration_time_before: Optional[float] = Field(None, description="RMSD of the band-passed records, calibration data, model without this cause [-]")
    calibration_time_after: Optional[float] = Field(None, description="RMSD of the band-passed records, calibration data, model with this cause [-]")
    calibration_spectrum_before: Optional[float] = Field(None, description="RMS 1/6-octave band-level difference after the roughness fit, calibration data, without this cause [dB]")
    calibration_spectrum_after: Optional[float] = Field(None, description="RMS 1/6-octave band-level difference after the roughness fit, calibration data, with this cause [dB]")
    calibration_envelope_before: Optional[float] = Field(None, description="RMS difference of the 50 ms power envelopes, calibration data, without this cause [dB]")
    calibration_envelope_after: Optional[float] = Field(None, description="RMS difference of the 50 ms power envelopes, calibration data, with this cause [dB]")
    calibration_impact_before: Optional[float] = Field(None, description="RMS difference of the 10 ms power envelopes above 150 Hz, calibration data, without this cause [dB]")
    calibration_impact_after: Optional[float] = Field(None, description="RMS difference of the 10 ms power envelopes above 150 Hz, calibration data, with this cause [dB]")
    validation_time_before: Optional[float] = Field(None, description="RMSD of the band-passed records, validation data, without this cause [-]")
    validation_time_after: Optional[float] = Field(None, description="RMSD of the band-passed records, validation data, with this cause [-]")
    validation_spectrum_before: Optional[float] = Field(None, description="RMS 1/6-octave band-level difference after the roughness fit, validation data, without this cause [dB]")
    validation_spectrum_after: Optional[float] = Field(None, description="RMS 1/6-octave band-level difference after the roughness fit, validation data, with this cause [dB]")
    validation_envelope_before: Optional[float] = Field(None, description="RMS difference of the 50 ms power envelopes, validation data, without this cause [dB]")
    validation_envelope_after: Optional[float] = Field(None, description="RMS difference of the 50 ms power envelopes, validation data, with this cause [dB]")
    validation_impact_before: Optional[float] = Field(None, description="RMS difference of the 10 ms power envelopes above 150 Hz, validation data, without this cause [dB]")
    validation_impact_after: Optional[float] = Field(None, description="RMS difference of the 10 ms power envelopes above 150 Hz, validation data, with this cause [dB]")
    uncertainty: dict[str, float] = Field(default_factory=dict, description="Reported 1-sigma per parameter, in the parameter's unit (claimed findings; none for bias-dominated parameters) [unit of each name]")
    uncertainty_statistical: dict[str, float] = Field(default_factory=dict, description="Statistical 1-sigma of every continuous parameter (Gauss-Newton, residual autocorrelation), bias-dominated ones included [unit of each name]")
    uncertainty_note: str = Field("", description="How the uncertainty was computed and what it excludes [-]")
    extension: dict[str, Any] = Field(default_factory=dict, description="The fitted surrogate extension alone (solvers.diagnosis.model.Extension fields, SI units) [-]")
    extension_validation: dict[str, Any] = Field(default_factory=dict, description="The extension as transferred to the validation data (nuisance refitted) [-]")
    model_calibration: dict[str, Any] = Field(default_factory=dict, description="The whole extended model on the calibration data (Extension fields) [-]")
    model_validation: dict[str, Any] = Field(default_factory=dict, description="The whole extended model on the validation data (Extension fields) [-]")
    seconds: float = Field(0.0, ge=0, description="Wall time of this candidate's fit and scoring [s]")

    def misfit(self, data: Literal["calibration", "validation"], kind: str, when: Literal["before", "after"]) -> Optional[float]:
        """``<data>_<kind>_<when>``, e.g. ``misfit('validation', row.metric, 'before')`` [MISFIT_UNITS[kind]]."""
        return getattr(self, f"{data}_{kind}_{when}", None)

    @computed_field(description="The fitted parameters with their units and reported 1-sigma, in the order of 'parameters' [-]")
    @property
    def parameter_table(self) -> list[FindingParameter]:
        return [FindingParameter(name=k, value=v, unit=parameter_unit(k), uncertainty=self.uncertainty.get(k))
                for k, v in self.parameters.items()]


class UnexplainedEvent(_ReportModel):
    """A 50 ms window whose measured power exceeds the model's expected power by EVENT_DB."""

    channel_location: str = Field(..., description="Where the channel's sensor sits: 'sleeper' or 'rail' [-]")
    t_s: float = Field(..., description="Time of the largest excess, on the record's clock [s]")
    excess_db: float = Field(..., description="Largest excess of the measured over the expected power [dB re the model's expected power]")
    duration_s: float = Field(..., ge=0, description="Duration of the excess [s]")


class DataSetAssessment(_ReportModel):
    """The verdict's figures on one data set (calibration or validation)."""

    data: str = Field(..., description="Which data: the calibration or validation label [-]")
    spectrum_rms_db: float = Field(..., description="RMS of the band-level residual after the roughness fit, 10 % largest left out [dB]")
    outlier_band_share: float = Field(..., ge=0, le=1, description="Share of bands more than OUTLIER_DB off [-]")
    roughness_level_db: list[float] = Field(default_factory=list, description="Rail roughness the fit needs, 1/3-octave equivalent [dB re 1 µm]")
    roughness_wavelength_m: list[float] = Field(default_factory=list, description="Wavelengths of roughness_level_db [m]")
    implausible_roughness_share: float = Field(0.0, ge=0, le=1, description="Share of those levels outside the plausible range [-]")
    roughness_too_high_share: float = Field(0.0, ge=0, le=1, description="Share of those levels above the plausible range [-]")
    events: list[UnexplainedEvent] = Field(default_factory=list, description="Energy the model has no account of [-]")
    n_events: int = Field(0, ge=0, description="Number of events [-]")


class UnexplainedResidual(_ReportModel):
    """What the final (extended or nominal) model does not explain (solvers.diagnosis.verdict.assess)."""

    per_data_set: list[DataSetAssessment] = Field(default_factory=list, description="The figures per data set [-]")
    reasons: list[str] = Field(default_factory=list, description="Why the model does not explain the measurement, in words (empty: it does) [-]")
    unexplained: bool = Field(..., description="True when any reason holds [-]")
    n_events: int = Field(0, ge=0, description="Events over all data sets [-]")
    note: str = Field("", description="What an event is [-]")
    chain_faults: list[str] = Field(default_factory=list, description="Recording-chain faults of the input (clipping, baseline wander), also among the reasons [-]")
    sensor_artefacts: list[str] = Field(default_factory=list, description="Sensor-side events (one-channel bursts away from the axles, a loose mount's one-sided response: solvers.diagnosis.verdict.sensor_side), also among the reasons; no catalogue cause is ranked above 'unexplained' when any holds [-]")
    sensor_side: list[dict[str, Any]] = Field(default_factory=list, description="Per data set, the sensor-side tests' figures: its one-channel bursts (channel, time, excess over the model and over the other channel [dB], nearest axle [m]) and per channel the up/down peak ratio [-]")


class DiagnosisReport(_ReportModel):
    """The report of a diagnosis: verdict, causes, findings, evidence, what remains unexplained."""

    verdict: Verdict = Field(..., description="'explained' (claimed causes explain the data), 'none' (nothing claimed, the nominal model explains it), 'unexplained' (the final model does not explain it) [-]")
    headline: str = Field("", description="One sentence for the top of the page and the CLI; warnings change it [-]")
    verdict_reasons: list[str] = Field(default_factory=list, description="Why the data are unexplained (chain faults first); empty otherwise [-]")
    causes: list[CauseOrVerdict] = Field(..., min_length=1, description="Claimed causes in the order claimed; ['none'] or ['unexplained'] when nothing is claimed [-]")
    top_cause: CauseOrVerdict = Field(..., description="causes[0] [-]")
    accepted: list[Finding] = Field(default_factory=list, description="The claimed findings, one per greedy round [-]")
    findings: list[Finding] = Field(default_factory=list, description="Every candidate of the first round, ranked (claimed first, failed fits last) [-]")
    rounds: list[list[Finding]] = Field(default_factory=list, description="Every candidate of every greedy round, ranked [-]")
    evidence: dict[str, dict[str, Any]] = Field(default_factory=dict, description="Per cause, the numbers its evidence extractor read from the nominal model's residual; keys carry their unit as suffix (_m, _hz, _db; none: counts or dimensionless) [-]")
    split: str = Field("", description="How calibration and validation data were formed (two passages, or one split in time) [-]")
    unexplained_residual: Optional[UnexplainedResidual] = Field(None, description="What the final model does not explain [-]")
    extended_scenario: dict[str, Any] = Field(default_factory=dict, description="The nominal scenario with the claimed causes written into its fields (a solvers.config.Scenario, SI units) [-]")
    timing: dict[str, float] = Field(default_factory=dict, description="Wall time per stage (setup_s, evidence_round<i>_s, fits_round<i>_s, total_s) [s]")
    summary: str = Field("", description="The diagnosis in one line: each claimed cause with its parameters and validated misfit, or why none [-]")

    @model_validator(mode="after")
    def _consistent(self) -> "DiagnosisReport":
        if self.top_cause != self.causes[0]:
            raise ValueError(f"top_cause {self.top_cause!r}: must be causes[0] ({self.causes[0]!r})")
        return self

    @classmethod
    def from_info(cls, info: dict) -> "DiagnosisReport":
        """The report of a result stored before it was typed (its diagnosis keys in ``info``).

        Keys unknown here are dropped; what older results lack is filled as the browser did:
        the verdict from the claims, a finding's misfit kind from its cause's primary misfit
        (``time`` for a cause no longer in the catalogue's table).
        """
        keys = set(cls.model_fields)
        d = {k: v for k, v in info.items() if k in keys}
        acc = d.get("accepted") or []
        d.setdefault("verdict", "explained" if acc else NONE)
        causes = d.get("causes") or ([a.get("cause") for a in acc] or [NONE])
        d["causes"] = causes
        d.setdefault("top_cause", causes[0])

        def row(r):
            r = dict(r)
            r.setdefault("metric", PRIMARY_METRIC.get(r.get("cause"), "time"))
            r.setdefault("claimed", False)
            r.setdefault("effect_significant", bool(r.get("claimed")))
            r.setdefault("gain_pct", None)
            r.setdefault("min_gain_pct", 0.0)
            return r
        for k in ("accepted", "findings"):
            if k in d:
                d[k] = [row(r) for r in d[k]]
        if "rounds" in d:
            d["rounds"] = [[row(r) for r in rs] for rs in d["rounds"]]
        return cls.model_validate(d, context={"legacy": True})

