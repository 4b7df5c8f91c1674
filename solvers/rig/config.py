"""Configuration of the ``rig`` analysis (TRADYS fixed-point exciter, paper 004).

Part of the scenario contract: ``solvers.config.Analysis`` includes :class:`RigAnalysis`.
"""
from __future__ import annotations

from typing import Annotated, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, model_validator

from solvers.timeseries import RailProfile, TimeSeries
from solvers.track.config import TimeDomainOptions

Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class IrregularitySpectrum(_Model):
    """Synthetic vertical track irregularity: the German spectrum, band-limited, random phases."""

    rms: Pos = Field(1.5e-3, description="RMS of the vertical irregularity over the band [m] (assumed 1.5 mm: a well-kept high-speed line over 0.5–150 m)")
    wavelength_min: Pos = Field(0.5, description="Shortest wavelength [m] (paper 004 §5: inspection-car records hold 0.5–150 m)")
    wavelength_max: Pos = Field(150.0, description="Longest wavelength [m]")
    seed: int = Field(0, description="Random seed of the phases [-]")
    kind: Literal["psd", "butterworth"] = Field("psd", description="'psd': German spectrum A·Ωc²/((Ω²+Ωr²)(Ω²+Ωc²)); 'butterworth': filtered white noise (solvers.track.roughness) [-]")

    @model_validator(mode="after")
    def _band(self):
        if self.wavelength_max <= self.wavelength_min:
            raise ValueError(f"spectrum.wavelength_max ({self.wavelength_max} m) must exceed spectrum.wavelength_min ({self.wavelength_min} m)")
        return self


class LoadSensor(_Model):
    """The rig's load sensor as a second-order low-pass: H(s) = ωn²/(s² + 2ζωn·s + ωn²).

    Paper 004 §6: the measured actuator force falls short of the simulation above about 60 Hz
    because "the response of load sensor comes short in higher frequency"; the defaults put the
    −3 dB point at 60 Hz with a flat (Butterworth) pass band: −0.2 dB at 30 Hz, −7.7 dB at 90 Hz.
    """

    natural_frequency: Pos = Field(60.0, description="Natural frequency fn of the sensor chain [Hz] (assumed: −3 dB at 60 Hz, paper 004 §6)")
    damping_ratio: Pos = Field(0.7071, le=5.0, description="Damping ratio ζ [-] (1/√2: maximally flat pass band, assumed)")


class RigAnalysis(_Model):
    """TRADYS fixed-point exciter (paper 004): the axle is replaced by actuators that impose the
    relative wheel–rail displacement r(t) at x_w; Newmark-β with the constraint stabilised by
    Baumgarte (eq 7)."""

    kind: Literal["rig"] = "rig"
    position: float = Field(0.0, allow_inf_nan=False, description="Excitation point x_w along the track relative to the reference sleeper [m] (0: above a sleeper; half the spacing: mid-span)")
    input: Literal["synthetic", "profile", "record"] = Field("synthetic", description="r(t) from a synthetic irregularity spectrum, an irregularity profile e(x) read at the scenario speed (r = −e(v·t)), or a recorded relative displacement r(t) [-]")
    spectrum: IrregularitySpectrum = Field(default_factory=IrregularitySpectrum, description="Synthetic irregularity (input 'synthetic') [-]")
    profile: Optional[RailProfile] = Field(None, description="Irregularity profile: position [m] and elevation (up positive) [m] (input 'profile') [-]")
    profile_id: Optional[str] = Field(None, description="Id of an uploaded rail-profile CSV; the service resolves it into 'profile' [-]")
    record: Optional[TimeSeries] = Field(None, description="Recorded relative displacement r(t), wheel down relative to the rail positive [m] (input 'record') [-]")
    measurement_id: Optional[str] = Field(None, description="Id of an uploaded displacement record ('ID' or 'ID:channel'); the service resolves it into 'record' [-]")
    wavelength_min: Pos = Field(0.5, description="Band limit applied to a profile or record: shortest wavelength kept, at the scenario speed [m]")
    wavelength_max: Pos = Field(150.0, description="Longest wavelength kept, at the scenario speed [m]")
    duration: Pos = Field(4.0, le=600.0, description="Simulated time [s]")
    taper: NonNeg = Field(0.25, description="Raised-cosine fade-in of r(t) from rest [s]")
    alpha: Pos = Field(1.0, description="Baumgarte constant α of eq 7, 2α·ġ + β²·g = 0 [1/s] (paper 004 §4: α = 1)")
    beta: NonNeg = Field(1.0, description="Baumgarte constant β of eq 7 [1/s] (paper 004 §4: β = 1); the constraint drift g decays as exp(−β²t/(2α))")
    half_length: Pos = Field(30.0, description="Modelled track on each side of x_w, absorbing zone included [m]")
    sensor: LoadSensor = Field(default_factory=LoadSensor, description="Load-sensor channel [-]")
    segment: Pos = Field(1.0, description="Welch segment length of the PSDs and the transfer estimate [s] (frequency resolution 1/segment)")
    options: TimeDomainOptions = Field(default_factory=lambda: TimeDomainOptions(dt=1e-4, f_max=200.0, integrator="newmark", beam="euler"),
                                       description="Track model and integrator options (Newmark-β; run_in, duration and track_length are not used) [-]")

    @model_validator(mode="after")
    def _need_input(self):
        if self.input == "profile" and self.profile is None and self.profile_id is None:
            raise ValueError("analysis: input 'profile' needs 'profile' (positions and elevations) or 'profile_id' (an upload)")
        if self.input == "record" and self.record is None and self.measurement_id is None:
            raise ValueError("analysis: input 'record' needs 'record' (a displacement time series) or 'measurement_id' (an upload)")
        if self.record is not None and self.record.quantity != "displacement":
            raise ValueError(f"analysis.record: the imposed relative displacement must be a displacement record, got {self.record.quantity}")
        if self.wavelength_max <= self.wavelength_min:
            raise ValueError(f"analysis.wavelength_max ({self.wavelength_max} m) must exceed analysis.wavelength_min ({self.wavelength_min} m)")
        if self.options.integrator != "newmark":
            raise ValueError("analysis.options.integrator: the rig's constraint is integrated with 'newmark' (paper 004 §4)")
        return self
