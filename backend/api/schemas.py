"""Request and response models of the REST API (separate from the database models)."""
from __future__ import annotations

import math
from typing import Annotated, Any, Literal, Optional

from pydantic import BaseModel, Field, model_validator

from solvers.config import Scenario
from solvers.diagnosis_report import DiagnosisReport
from solvers.results import Metric, Metrics, Provenance, Result, SeriesMeta, Table

from ..jobs.models import Job, Measurement
from ..jobs.store import as_dt

JobState = Literal["queued", "running", "succeeded", "failed", "cancelled", "interrupted"]


def clean(x: Any) -> Any:
    """JSON-safe copy: NaN and infinities become null."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        if x and _finite_numbers(x):  # a record of finite numbers (a rail profile): a copy, one pass in C
            return list(x)
        return [clean(v) for v in x]
    return x


def _finite_numbers(x) -> bool:
    """True when ``sum(x)`` is a finite number, so that :func:`clean` would copy ``x`` unchanged:
    the sum refuses what ``clean`` walks into (a dict, list or tuple item: ``TypeError``) and
    what it turns to null (a NaN or an infinite item makes the sum non-finite), and every
    item it takes (int, finite float, bool, numpy scalar) ``clean`` returns as it is. An
    overflowing sum, or ints past the float range, go to the walk. One pass in C: the result
    route's scenario holds 5 000 such numbers, and the walk item by item was 0.24 ms of every
    result request."""
    try:
        return math.isfinite(sum(x, 0.0))
    except (TypeError, OverflowError, ValueError):  # not numbers (or not all): the walk decides
        return False


def metric_list(metrics: Any, kind: str) -> list[Metric]:
    """Typed metrics for a response: from a :class:`Metrics` or the stored mapping
    ``{"name [unit]": value}`` (the job row, old manifests), described from the catalogue of
    ``kind``, with null for a value that is not finite."""
    m = Metrics.model_validate(metrics or {})
    m.describe(kind)
    return [x if x.value is None or math.isfinite(x.value)
            else Metric.model_construct(name=x.name, unit=x.unit, value=None, description=x.description) for x in m.root]


class Health(BaseModel):
    status: Literal["ok", "degraded"] = Field(..., description="'ok' when the database and the engine answer [-]")
    version: str = Field(..., description="TrackVib version [-]")
    engine: str = Field(..., description="'embedded' (LocalCluster) or the scheduler address [-]")
    workers: int = Field(..., description="Dask workers connected [-]")
    queued: int = Field(..., description="Jobs waiting [-]")
    running: int = Field(..., description="Jobs running [-]")
    keys_required: bool = Field(..., description="Whether requests need an API key [-]")
    detail: str = Field("", description="What is wrong when degraded; who runs the jobs when standby [-]")
    engine_role: Literal["active", "standby"] = Field("active", description="'active': this API's engine runs the jobs of the database; 'standby': another API process's engine does (this one takes over if it stops) [-]")


class PresetInfo(BaseModel):
    name: str = Field(..., description="Preset name (use in /api/v1/presets/{name} or JobCreate.preset) [-]")
    title: str = Field("", description="Scenario name [-]")
    description: str = Field("", description="What the preset reproduces [-]")
    analysis: str = Field("", description="Analysis kind [-]")


class MetricInfo(BaseModel):
    kind: str = Field(..., description="Analysis kind [-]")
    metric: str = Field(..., description="Metric key as in Metric.key of JobOut.metrics, 'name [unit]'; braces mark a name the scenario gives [-]")
    pattern: str = Field(..., description="The catalogue's pattern of the key [-]")
    unit: str = Field(..., description="SI unit of the value [-]")
    meaning: str = Field(..., description="What the value is [-]")


class JobCreate(BaseModel):
    """Submit a scenario, or a preset by name."""

    model_config = {"extra": "forbid"}
    scenario: Optional[Scenario] = Field(None, description="The scenario to run [-]")
    preset: Optional[str] = Field(None, max_length=200, description="Name of a preset to run instead of a scenario [-]")
    changes: Optional[dict[str, Any]] = Field(None, max_length=1000, description="With preset: dotted scenario paths and their new values, e.g. {\"speed\": 20, \"track.ballast.stiffness\": 7e7}; the changed scenario is validated whole [-]")
    name: str = Field("", max_length=200, description="Label of the job; default: the scenario name [-]")
    use_cache: bool = Field(False, description="Return your earlier succeeded job with the same scenario hash instead of running again [-]")

    @model_validator(mode="after")
    def _one(self):
        if (self.scenario is None) == (self.preset is None):
            raise ValueError("give exactly one of 'scenario' and 'preset'")
        if self.changes is not None and self.preset is None:
            raise ValueError("'changes' applies to a preset: give {\"preset\": name, \"changes\": {...}}")
        return self


class JobOut(BaseModel):
    id: str = Field(..., description="Job id [-]")
    name: str = Field(..., description="Label [-]")
    kind: str = Field(..., description="Analysis kind, or 'validation' [-]")
    state: JobState = Field(..., description="Job state [-]")
    progress: float = Field(..., description="Progress 0..1 [-]")
    message: str = Field(..., description="Latest progress message, or why the job ended [-]")
    scenario_hash: str = Field(..., description="SHA-256 of the canonical scenario JSON [-]")
    created_at: str = Field(..., description="UTC submission time (ISO 8601) [-]")
    started_at: Optional[str] = Field(None, description="UTC time the first attempt started [-]")
    finished_at: Optional[str] = Field(None, description="UTC time the job ended [-]")
    attempts: int = Field(..., description="Starts on a worker that count against the attempt limit (a start a service restart interrupted is given back) [-]")
    cancel_requested: bool = Field(..., description="A cancel was asked for [-]")
    error: str = Field("", description="Error and traceback when failed [-]")
    metrics: list[Metric] = Field(default_factory=list, description="Scalar results, each with name, unit, value and key 'name [unit]' [-]")
    cached: bool = Field(False, description="True when this answer is an earlier job returned for use_cache [-]")

    @classmethod
    def of(cls, j: Job, cached: bool = False) -> "JobOut":
        return cls(id=j.id, name=j.name, kind=j.kind, state=j.state, progress=j.progress, message=j.message,
                   scenario_hash=j.scenario_hash, created_at=as_dt(j.created_at), started_at=as_dt(j.started_at),
                   finished_at=as_dt(j.finished_at), attempts=j.attempts, cancel_requested=j.cancel_requested,
                   error=j.error or "", metrics=metric_list(j.metrics, j.kind), cached=cached)


class JobList(BaseModel):
    jobs: list[JobOut] = Field(..., description="Jobs, newest first [-]")


class SeriesInfo(SeriesMeta):
    """A result array's description (solvers.results.SeriesMeta) and its length."""

    length: int = Field(0, description="Number of values [-]")


class ResultOut(BaseModel):
    job_id: str = Field(..., description="Job id [-]")
    kind: str = Field(..., description="Analysis kind [-]")
    metrics: list[Metric] = Field(default_factory=list, description="Scalar results, each with name, unit, value and key 'name [unit]' [-]")
    tables: list[Table] = Field(default_factory=list, description="Tables, each with its columns (key, name, unit) and rows [-]")
    series: list[SeriesInfo] = Field(default_factory=list, description="Arrays available at /series/{name} [-]")
    info: dict[str, Any] = Field(default_factory=dict, description="Other results of the analysis, free-form JSON per kind; for a diagnosis a deprecated copy of the report's keys (read 'diagnosis'; the copy goes in 0.2) [-]")
    diagnosis: Optional[DiagnosisReport] = Field(None, description="The typed diagnosis report (kind 'diagnose'; also for results stored before it was typed): verdict, causes, findings, evidence, unexplained residual, extended scenario; null for other kinds [-]")
    warnings: list[str] = Field(default_factory=list, description="Warnings of the run [-]")
    provenance: Provenance = Field(..., description="Model, version, scenario and inputs hashes, processing steps [-]")
    scenario: dict[str, Any] = Field(default_factory=dict, description="The scenario as run [-]")

    @classmethod
    def of(cls, job_id: str, r: Result, series: list[SeriesInfo]) -> "ResultOut":
        """The response for a stored result (read through :class:`Result`, so older manifests convert)."""
        return cls(job_id=job_id, kind=r.kind, metrics=metric_list(r.metrics, r.kind),
                   tables=[Table.of(t.name, clean(t.rows)) for t in r.table_list()], series=series,
                   info=clean(r.info), warnings=r.warnings,
                   diagnosis=None if r.diagnosis is None else DiagnosisReport.model_validate(clean(r.diagnosis.model_dump(mode="json"))),
                   provenance=Provenance.model_validate(clean(r.provenance.model_dump(mode="json"))), scenario=clean(r.scenario))


class SeriesOut(BaseModel):
    name: str = Field(..., description="Array name [-]")
    quantity: str = Field(..., description="Physical quantity [-]")
    unit: str = Field(..., description="SI unit of y [-]")
    label: str = Field("", description="Label [-]")
    axis: Optional[str] = Field(None, description="Name of the abscissa array [-]")
    axis_unit: str = Field("", description="Unit of x [-]")
    x: list[Optional[float]] = Field(..., description="Abscissa values (index when the series has no axis) [axis_unit]")
    y: list[Optional[float]] = Field(..., description="Values [unit]; null for NaN [-]")
    n_total: int = Field(..., description="Values in the requested range before decimation [-]")
    decimated: bool = Field(..., description="True when min/max decimation was applied [-]")
    rms: Optional[float] = Field(None, description="RMS of the finite values in the requested range, at full resolution [unit]")
    peak: Optional[float] = Field(None, description="Largest absolute finite value in the requested range, at full resolution [unit]")


class ChannelInfo(BaseModel):
    channel: str = Field(..., description="Channel name [-]")
    quantity: str = Field("", description="Quantity [-]")
    unit: str = Field("", description="SI unit after conversion [-]")
    fs: Optional[float] = Field(None, description="Sample rate [Hz]")
    t0: Optional[float] = Field(None, description="Start time [s]")
    n_samples: int = Field(0, description="Samples (or profile points) [-]")
    original_unit: str = Field("", description="Unit as written in the file [-]")


class MeasurementOut(BaseModel):
    id: str = Field(..., description="Measurement id (use in scenarios) [-]")
    kind: Literal["measurement", "profile"] = Field(..., description="Accelerogram/time series or rail profile [-]")
    filename: str = Field(..., description="Name of the uploaded file [-]")
    format: str = Field("", description="Detected format [-]")
    size: int = Field(..., description="Upload size [bytes]")
    sha256: str = Field(..., description="SHA-256 of the upload [-]")
    created_at: str = Field(..., description="UTC upload time [-]")
    channels: list[ChannelInfo] = Field(default_factory=list, description="Channels read [-]")

    @classmethod
    def of(cls, m: Measurement) -> "MeasurementOut":
        return cls(id=m.id, kind=m.kind, filename=m.filename, format=m.format, size=m.size, sha256=m.sha256,
                   created_at=as_dt(m.created_at), channels=[ChannelInfo(**c) for c in m.channels])


class MeasurementList(BaseModel):
    measurements: list[MeasurementOut]


class MeasurementData(BaseModel):
    id: str
    kind: str
    series: list[dict[str, Any]] = Field(..., description="TimeSeries/RailProfile dicts (SI units) [-]")


class ValidationRow(BaseModel):
    model_config = {"extra": "allow"}
    id: str
    title: str = ""
    source: str = ""
    metric: str = ""
    passed: bool = False
    status: str = Field("", description="pass | FAIL | known-discrepancy | unexpected-pass [-]")
    known_discrepancy: Optional[str] = Field(None, description="Why a published number is not reproduced [-]")


class ValidationRequest(BaseModel):
    model_config = {"extra": "forbid"}
    cases: list[Annotated[str, Field(max_length=200)]] = Field(default_factory=list, max_length=1000, description="Case ids; empty: every case [-]")
    refresh: bool = Field(False, description="Recompute even when a fresh table exists [-]")


class ValidationOut(BaseModel):
    state: JobState = Field(..., description="State of the job computing the table [-]")
    stale: bool = Field(False, description="The table is older than TRACKVIB_VALIDATION_TTL; POST to recompute [-]")
    job_id: str = Field(..., description="The validation job [-]")
    computed_at: Optional[str] = Field(None, description="UTC time the table was computed [-]")
    rows: list[ValidationRow] = Field(default_factory=list, description="Verification cases; empty until computed [-]")


class PreviewColumn(BaseModel):
    index: int = Field(..., description="0-based column (or channel) index in the file [-]")
    header: str = Field(..., description="Header field as written, e.g. 'sleeper_accel_m_s2' or 'a [g]' [-]")
    name: str = Field(..., description="Header without a bracketed unit; the name messages quote [-]")
    unit: Optional[str] = Field(None, description="Unit as found or guessed (values in the file are in it) [-]")
    unit_source: Optional[str] = Field(None, description="header | suffix | mapping | comment | declared | file, or null when none [-]")
    role: str = Field(..., description="time | channel | position | elevation | ignored [-]")
    channel: Optional[str] = Field(None, description="Channel name the column becomes [-]")
    quantity: Optional[str] = Field(None, description="acceleration | velocity | displacement | force, from the unit [-]")
    sign: Optional[int] = Field(None, description="+1/-1 when a sign was declared [-]")
    problem: Optional[str] = Field(None, description="Why the column cannot be read as it is, or null [-]")


class MeasurementPreview(BaseModel):
    format: str = Field(..., description="Detected format [-]")
    kind: Literal["measurement", "profile"] = Field(..., description="What the file was previewed as [-]")
    filename: str = Field(..., description="Name of the file [-]")
    delimiter: Optional[str] = Field(None, description="comma | semicolon | tab | whitespace (text files) [-]")
    decimal_comma: bool = Field(False, description="Whether numbers use a decimal comma [-]")
    header: bool = Field(True, description="Whether the first row names the columns [-]")
    meta: dict[str, str] = Field(default_factory=dict, description="Comment lines 'key: value' [-]")
    n_rows: int = Field(..., description="Data rows (samples) in the file [-]")
    rows: list[list[str]] = Field(default_factory=list, description="First rows as written (text) or first samples in the file's units [-]")
    columns: list[PreviewColumn] = Field(default_factory=list, description="Every column with its guessed role and unit [-]")
    problems: list[str] = Field(default_factory=list, description="Problems of the file as a whole [-]")
    ok: bool = Field(..., description="Whether an upload with these options would be read [-]")
    fs: Optional[float] = Field(None, description="Sample rate [Hz]")
    t0: Optional[float] = Field(None, description="Time of the first sample [s]")
    duration: Optional[float] = Field(None, description="Record length [s]")
    x_start: Optional[float] = Field(None, description="Profiles: first position [m]")
    x_end: Optional[float] = Field(None, description="Profiles: last position [m]")


class XY(BaseModel):
    x: list[Optional[float]] = Field(..., description="Abscissa: time [s] or frequency [Hz]")
    y: list[Optional[float]] = Field(..., description="Values [the record's unit, or - for coherence]; null for NaN")
    n_total: Optional[int] = Field(None, description="Samples before decimation [-]")
    decimated: Optional[bool] = Field(None, description="True when min/max decimation was applied [-]")


class BandLevels(BaseModel):
    centre: list[Optional[float]] = Field(..., description="Exact mid-band frequencies 1000·10^(n/10) [Hz]")
    nominal: list[Optional[float]] = Field(..., description="Nominal band labels of IEC 61260-1 annex E, e.g. 12.5, 80 [Hz]")
    reference: float = Field(..., description="Level reference of ISO 1683 in the record's SI unit, e.g. 1e-6 m/s^2")
    reference_unit: str = Field(..., description="SI unit of the reference [-]")
    levels: dict[str, list[Optional[float]]] = Field(..., description="'measured' / 'predicted' → band levels [dB re reference]")


class SignalAnalysis(BaseModel):
    """A predicted time history, alone (spectrum and band levels) or against a measured channel
    (aligned overlay, residual, RMSD, paper-000 criteria, spectra, coherence, band levels)."""
    series: str = Field(..., description="Predicted series name [-]")
    label: str = Field("", description="Its label [-]")
    quantity: str = Field(..., description="Physical quantity [-]")
    unit: str = Field(..., description="SI unit of the samples [-]")
    fs: float = Field(..., description="Common sample rate of the comparison, min of both records' [Hz]")
    rms: Optional[float] = Field(None, description="RMS of the whole (weighted) predicted record at full resolution [unit]")
    peak: Optional[float] = Field(None, description="Largest absolute value of the whole (weighted) predicted record [unit]")
    weighting: Optional[str] = Field(None, description="Frequency weighting applied to both records before everything else: Wk, Wm (ISO 2631), KB (DIN 4150-2), or null [-]")
    weighting_source: Optional[str] = Field(None, description="The standard that defines the applied weighting [-]")
    duration_s: Optional[float] = Field(None, description="Length of the predicted record [s]")
    measurement: Optional[str] = Field(None, description="Measurement id [-]")
    measurement_filename: Optional[str] = Field(None, description="Uploaded file name [-]")
    channel: Optional[str] = Field(None, description="Measured channel [-]")
    shift_s: Optional[float] = Field(None, description="Time added to the predicted clock: measured time = predicted time + shift [s]")
    shift_auto_s: Optional[float] = Field(None, description="Shift found by RMS-envelope cross-correlation [s]")
    method: Optional[str] = Field(None, description="'envelope cross-correlation' or 'manual' [-]")
    rmsd: Optional[float] = Field(None, description="RMSD of paper 000 eq 24 over the overlap, sqrt(Σ(a_r−a_m)²/Σa_r²) [-]")
    overlap_s: Optional[float] = Field(None, description="Length of the compared overlap [s]")
    criteria: Optional[list[dict]] = Field(None, description="Calibration criteria of paper 000 tables 3–4 (acceleration only): criterion, unit, model, data, difference")
    criteria_error: Optional[str] = Field(None, description="Why the criteria could not be computed [-]")
    time: Optional[dict[str, XY]] = Field(None, description="'measured', 'predicted' (shifted), 'residual' (measured − predicted) on the measured clock [s → unit]")
    coherence: Optional[XY] = Field(None, description="Magnitude-squared coherence (Welch) measured–predicted [Hz → -]")
    spectrum: dict[str, XY] = Field(..., description="Single-sided amplitude spectra (Hann, coherent-gain corrected) [Hz → unit]")
    bands: BandLevels = Field(..., description="One-third-octave band levels of the same records")
