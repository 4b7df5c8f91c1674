"""The diagnosis' catalogue and options, importable by the scenario schema (solvers.config)
without importing the diagnosis (which imports the schema): one definition for the solver,
the API's OpenAPI document and the browser."""
from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

#: The catalogue of causes, with the exact identifiers of issue 6.
CAUSES = ("wheel_flat", "rail_joint", "corrugation", "unmodelled_resonance", "sensor_bandwidth",
          "foundation_stiffness", "layer_damping", "hanging_sleeper", "speed_error")
NONE = "none"
#: Reported when the final model does not explain the measurement (no catalogue name fits)
UNEXPLAINED = "unexplained"

#: Which misfit each cause is judged on: 'time' = RMSD of paper 000 eq 24 on the band-passed
#: records; 'spectrum' = RMS difference of 1/6-octave band levels [dB] after the roughness fit;
#: 'envelope' = RMS difference of the 50 ms power envelopes [dB] (the axles' passage pattern);
#: 'impact' = RMS difference of the 10 ms power envelopes above 150 Hz [dB] (impacts in time).
PRIMARY_METRIC = {
    "wheel_flat": "impact", "rail_joint": "impact", "speed_error": "envelope",
    "hanging_sleeper": "spectrum", "corrugation": "spectrum", "unmodelled_resonance": "spectrum", "sensor_bandwidth": "spectrum",
    "foundation_stiffness": "spectrum", "layer_damping": "spectrum",
}

#: Smallest validated gain [%] for a cause to be claimed (see docs/diagnosis.md, measured on
#: the control passages of the truth world: the largest spurious validated gain there).
MIN_GAIN_PCT = {
    "wheel_flat": 5.0, "rail_joint": 5.0, "speed_error": 5.0, "hanging_sleeper": 10.0,
    "corrugation": 10.0, "unmodelled_resonance": 10.0, "sensor_bandwidth": 10.0,
    "foundation_stiffness": 10.0, "layer_damping": 10.0,
}


class DiagnosisOptions(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    f_min: float = Field(20.0, gt=0, description="Lowest frequency compared [Hz]")
    f_max: float = Field(1000.0, gt=0, description="Highest frequency compared [Hz] (the surrogate has no pinned–pinned mode)")
    causes: list[str] = Field(default_factory=lambda: list(CAUSES), description="Causes to consider [-]")
    max_causes: int = Field(2, ge=1, le=4, description="Most causes combined in the extended model [-]")
    min_gain_pct: dict[str, float] = Field(default_factory=lambda: dict(MIN_GAIN_PCT), description="Smallest validated gain per cause [%]")
    agreement_all_causes: bool = Field(False, description="Also fit the causes that may not be claimed on agreement (Cause.agreement_claims false: stiffness, damping, void, resonance) a second time on the validation data and record whether the two fits agree [-]: for the claim rule's calibration (benchmarks/calibrate_claims.py --agreement); off, those causes skip the second fit, which cannot change their claim")
    rail_beam: Literal["euler", "timoshenko"] = Field("euler", description="Rail beam theory of the surrogate [-]: 'euler' (Euler–Bernoulli, the default) or 'timoshenko' (shear and rotary inertia of the scenario's rail: its shear coefficient, G and area); see docs/diagnosis.md, 'Timoshenko rail'")

    @field_validator("min_gain_pct", mode="before")
    @classmethod
    def _merge_thresholds(cls, v):
        """A partial table changes only the causes it names (the rest keep their measured
        thresholds); an unknown cause is an error, not a silently unused entry."""
        if v is None:
            return dict(MIN_GAIN_PCT)
        if not isinstance(v, dict):
            return v
        bad = sorted(set(v) - set(CAUSES))
        if bad:
            raise ValueError(f"unknown cause(s) {bad}; known: {list(CAUSES)}")
        return {**MIN_GAIN_PCT, **v}

    @model_validator(mode="after")
    def _check(self):
        if self.f_min >= self.f_max:
            raise ValueError(f"options.f_min ({self.f_min} Hz) must be below options.f_max ({self.f_max} Hz)")
        bad = sorted(set(self.causes) - set(CAUSES))
        if bad:
            raise ValueError(f"options.causes: unknown cause(s) {bad}; known: {list(CAUSES)}")
        return self


