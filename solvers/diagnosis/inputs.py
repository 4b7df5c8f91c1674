"""Inputs of a diagnosis: measured passages, the nominal scenario and the options."""
from __future__ import annotations

from typing import Optional

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from solvers.config import Scenario
from solvers.timeseries import RailProfile, TimeSeries

from solvers.diagnosis_schema import (CAUSES, MIN_GAIN_PCT, NONE, PRIMARY_METRIC,  # noqa: F401  (re-exported)
                                       UNEXPLAINED, DiagnosisOptions)


class MeasuredPassage(BaseModel):
    """One measured train passage as a user uploads it."""

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)
    records: list[TimeSeries] = Field(..., min_length=1, description="Accelerograms; each channel name must equal a scenario sensor name [-]")
    reported_speed: float = Field(..., gt=0, allow_inf_nan=False, description="Train speed as reported [m/s]")
    first_axle_time: Optional[float] = Field(None, allow_inf_nan=False, description="Time the first axle passed the sensor, from a wheel detector [s] (same clock as the records' t0); None: found by alignment")
    rail_profile: Optional[RailProfile] = Field(None, description="Surveyed vertical rail profile, positions relative to the reference sleeper [m]")

    @field_validator("records")
    @classmethod
    def _acc(cls, v):
        for r in v:
            if r.quantity != "acceleration":
                raise ValueError(f"records: channel {r.channel!r} holds {r.quantity}; the diagnosis compares accelerations [m/s^2]")
        return v


class DiagnosisInput(BaseModel):
    """Everything a diagnosis needs: the nominal scenario and one or more measured passages."""

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)
    nominal: Scenario = Field(..., description="The scenario the user believes describes the site [-]")
    passages: list[MeasuredPassage] = Field(..., min_length=1, description="Measured passages [-]")
    options: DiagnosisOptions = Field(default_factory=DiagnosisOptions, description="Options [-]")

    @model_validator(mode="after")
    def _channels(self):
        names = {s.name for s in self.nominal.sensors}
        for i, p in enumerate(self.passages):
            for r in p.records:
                if r.channel not in names:
                    raise ValueError(f"passages[{i}].records: channel {r.channel!r} is not a sensor of the nominal scenario ({sorted(names)})")
                sens = next(s for s in self.nominal.sensors if s.name == r.channel)
                if sens.location == "ground":
                    raise ValueError(f"passages[{i}].records: sensor {r.channel!r} is in the ground; the diagnosis surrogate models sleeper and rail sensors only")
                if r.fs / 2 <= self.options.f_max:
                    raise ValueError(f"passages[{i}].records: channel {r.channel!r} fs = {r.fs} Hz; options.f_max must be below fs/2")
        return self
