"""An analysis plug-in for the tests (docs/plugins.md): the step response of a single-degree-of-
freedom oscillator in closed form.

``m·ẍ + c·ẋ + k·x = F0·H(t)`` from rest, ``ωn = √(k/m)``, ``ζ = c/(2√(k·m)) < 1``,
``ωd = ωn·√(1−ζ²)``:

    x(t) = F0/k · [1 − e^(−ζωn·t) · (cos ωd·t + ζ/√(1−ζ²) · sin ωd·t)]

with the first (largest) peak at ``t_p = π/ωd``, ``x_max = F0/k · (1 + e^(−ζπ/√(1−ζ²)))``
(Clough & Penzien, Dynamics of Structures, 2nd ed. 1993, §3-3 and §4-4; any vibration text).

It is what a third party would write: a config model, a pure run function, a metric list, and
one ``register_analysis`` call at import. The service imports it through
``TRACKVIB_ANALYSIS_MODULES=tests.plugin_sdof`` or a ``trackvib.analyses`` entry point.
"""
from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from solvers.results import Provenance, Result
from solvers.run import register_analysis

KIND = "sdof_step"
MODEL = "single-DOF oscillator, step force, closed form (Clough & Penzien 1993 §4-4)"


class SdofStepAnalysis(BaseModel):
    """Step response of one mass on a spring and a viscous damper (closed form)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    kind: Literal["sdof_step"] = "sdof_step"
    mass: float = Field(250.0, gt=0, description="Mass m [kg]")
    stiffness: float = Field(1.0e8, gt=0, description="Spring stiffness k [N/m]")
    damping_ratio: float = Field(0.05, ge=0, lt=1, description="Damping ratio ζ = c/(2√(km)) [-] (under-damped: < 1)")
    force: float = Field(50e3, description="Step force F0, applied at t = 0 [N]")
    duration: float = Field(0.2, gt=0, le=60, description="Length of the response computed [s]")
    fs: float = Field(20_000.0, gt=0, le=1e6, description="Sample rate of the response [Hz]")

    @model_validator(mode="after")
    def _resolved(self):
        fn = math.sqrt(self.stiffness / self.mass) / (2 * math.pi)
        if self.fs < 20 * fn:
            raise ValueError(f"fs: {self.fs:g} Hz samples the natural frequency {fn:.4g} Hz fewer than 20 times "
                             "per period; raise fs")
        if self.duration * self.fs > 2_000_000:
            raise ValueError(f"duration: {self.duration:g} s at {self.fs:g} Hz is more than 2 000 000 samples")
        return self


METRICS = (
    ("natural_frequency [Hz]", "undamped natural frequency √(k/m)/2π"),
    ("damped_frequency [Hz]", "damped natural frequency ωd/2π = fn·√(1−ζ²)"),
    ("static_deflection [m]", "static displacement F0/k"),
    ("peak_displacement [m]", "largest displacement, F0/k·(1 + exp(−ζπ/√(1−ζ²))), at t = π/ωd"),
    ("peak_time [s]", "time of the largest displacement, π/ωd"),
    ("dynamic_amplification [-]", "peak over static displacement, 1 + exp(−ζπ/√(1−ζ²))"),
)


def step_response(t, m: float, k: float, zeta: float, F0: float) -> np.ndarray:
    """Displacement x(t) [m] of the oscillator after a step force F0 [N] at t = 0 (module docstring)."""
    t = np.asarray(t, float)
    wn = math.sqrt(k / m)
    s = math.sqrt(1 - zeta * zeta)
    wd = wn * s
    return F0 / k * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / s * np.sin(wd * t)))


def run(scenario, progress=None) -> Result:
    a: SdofStepAnalysis = scenario.analysis
    if progress is not None:
        progress(0.0, "closed-form step response")
    wn = math.sqrt(a.stiffness / a.mass)
    s = math.sqrt(1 - a.damping_ratio ** 2)
    wd = wn * s
    t = np.arange(int(round(a.duration * a.fs)) + 1) / a.fs
    x = step_response(t, a.mass, a.stiffness, a.damping_ratio, a.force)
    static = a.force / a.stiffness
    amp = 1 + math.exp(-a.damping_ratio * math.pi / s)
    res = Result(kind=KIND, scenario=scenario.model_dump(mode="json"),
                 provenance=Provenance(model=MODEL, scenario_hash=scenario.scenario_hash()),
                 metrics={"natural_frequency [Hz]": wn / (2 * math.pi), "damped_frequency [Hz]": wd / (2 * math.pi),
                          "static_deflection [m]": static, "peak_displacement [m]": static * amp,
                          "peak_time [s]": math.pi / wd, "dynamic_amplification [-]": amp})
    res.add("t", t, quantity="time", unit="s", group="response")
    res.add("x", x, quantity="displacement", unit="m", axis="t", label="mass displacement", group="response")
    if progress is not None:
        progress(1.0, "done")
    return res


register_analysis(SdofStepAnalysis, run, metrics=METRICS)
