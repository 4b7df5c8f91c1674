"""The reported train speed is wrong: the axles' passage pattern is stretched in time.

Evidence: correlation of the measured and modelled power envelopes over speed factors 0.85–1.15.
Fit: the speed factor (0.8–1.25) on the power envelope, refined on the waveform where the model
predicts it; the first-axle time re-aligned unless a wheel detector measured it (the nuisance).
Claim: speed off by more than 3.5 % (SPEED_EFFECT_MIN: the stated axle geometry's resolution).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from solvers.diagnosis.causes.base import Cause, Fit, Resolution, SearchBound
from solvers.diagnosis.search import minimize_scalar
from solvers.diagnosis.context import WAVEFORM_KNOWN_RMSD, Ctx, envelope, envelope_terms, misfit, sosfiltfilt
from solvers.diagnosis.model import Extension

#: Largest difference of two speed factors fitted on independent data that counts as the same
#: [-]: the repeatability of the envelope fit (world 1: 1.7 % bias, well under 1 % scatter
#: between passages); two factors closer than that are one value at its resolution.
SPEED_FACTOR_TOL = 0.01
#: Range of speed factors the envelope fit searches [-] (19 points, then Brent).
SPEED_SEARCH = (0.8, 1.25)
#: Smallest speed error the diagnosis tells from none, |factor − 1| [-]. The axle passage
#: pattern the factor is fitted on is the STATED vehicle's, and a fleet's cars differ from the
#: stated geometry by a few per cent (world 2's car types: wheelbases 2.45 and 2.6 m, bogie
#: centres 13.9 and 14.2 m, against 2.5 and 14 m stated), which the factor absorbs. Measured on
#: 22 world-2 TUNING cases without a speed error (round 0, every run of this session's helpers):
#: fitted factors 0.968–1.018; three of them (0.968 t-layer_damping-2, 0.978
#: t-unmodelled_resonance-1, 0.980 t-rattle-0) were claimed under the former 1 % threshold, two
#: as the top cause. 3.5 % clears the largest (3.2 %); world 2's speed errors are 5–15 %, world
#: 1's 4–8 %. A smaller speed error needs the vehicle's own axle geometry (or a detector pair).
SPEED_EFFECT_MIN = 0.035
#: Why the band levels (the speed's other view) do not refuse a speed claim
#: (Cause.other_view_judges), measured on world 2's TUNING cases (round 0,
#: benchmarks/claim_repeat.py, 2026-12-18, helper i10c). Validated band-level gain of the speed
#: fit where the speed is off: −11.7 / +15.3 / +17.0 % (t-speed_error-0/1/2, true factors
#: 1.054 / 1.055 / 1.069, fitted 1.062 / 1.058 / 1.081); where it is not: −11.0 … +9.9 % on
#: the 10 cases run (t-none-0 −11.0, t-drift-0 −9.5, t-layer_damping-1 −7.7, t-layer_damping-2
#: +9.9; t-combined-0, t-corrugation-0/1/2, t-foundation_stiffness-0, t-layer_damping-0 within
#: ±4 %), the fitted factors 0.968–1.019. The band levels after the roughness fit swing by
#: ±10 % under a speed change of 1–3 % (the band-level misfit is rough in the parameters,
#: docs/diagnosis_world2.md), so a loss there says nothing against a speed error; the former 2 %
#: veto refused t-speed_error-0's 60 % envelope gain (its whole diagnosis: sensor_bandwidth, now
#: speed_error). What tells a speed error apart is the effect test (|factor − 1| >
#: SPEED_EFFECT_MIN): none of the 10 absent cases passes it (largest 3.2 %, t-layer_damping-2),
#: though their envelope gains reach 16.4 % (t-foundation_stiffness-0), 13.4 % (t-drift-0) and
#: 12.8 % (t-layer_damping-2), above the 5 % gain threshold; every present one does (5.4–8.1 %).
#: The two passages' factors differ by 0.002 / 0.002 / 0.027 where the speed is off and by up
#: to 0.041 where it is not (t-corrugation-2): the agreement tolerance (SPEED_FACTOR_TOL) is
#: no separator either and is left as it was (no tuning case is claimed or lost by it).
SPEED_OTHER_VIEW_NOTE = "band levels not a veto: they move as much under a 1–2 % speed change where no speed error is"


class SpeedError(Cause):
    name = "speed_error"
    impact = False
    bias_dominated = ()
    uses = "power envelope (axle passage pattern); the waveform where a survey resolves it"
    other_view_judges = False     # SPEED_OTHER_VIEW_NOTE

    def evidence(self, obs) -> dict:
        r0, fs, cal, ext = obs.r0, obs.fs, obs.cal, obs.ext
        em = envelope(r0.meas_bp, fs)
        best = (1.0, -np.inf)
        for fct in np.linspace(0.85, 1.15, 13):
            es = envelope(sosfiltfilt(r0.sos, r0.fw.run(replace(ext, speed=cal.speed * fct))), fs)
            c = float(np.corrcoef(em, es)[0, 1])
            if c > best[1]:
                best = (float(fct), c)
        e1 = float(np.corrcoef(em, envelope(sosfiltfilt(r0.sos, r0.fw.run(ext)), fs))[0, 1])
        return {"speed_factor_estimate": best[0], "envelope_correlation_best": best[1],
                "envelope_correlation_reported": e1, "score": (best[1] - e1) * 10}

    def fit(self, ctx: Ctx, base: Extension, ev: dict) -> Fit:
        kind = "time" if self.metric == "impact" else self.metric
        J = lambda e: misfit(ctx, base.merged(e), kind)  # noqa: E731
        cause = self.name
        # the axles' passage pattern in the power envelope (spacing / speed), with the first-
        # axle time re-aligned at each trial speed unless a wheel detector measured it
        x, _ = minimize_scalar(lambda fc: J(Extension(speed=ctx.speed * fc)), SPEED_SEARCH[0], SPEED_SEARCH[1], 19)
        # where the model predicts the waveform (a fine survey), the waveform pins the speed
        # far better than the envelope (whose shape the surrogate gets only roughly: 1.7 %
        # bias in world 1): refine within ±3 % of the envelope's estimate
        if misfit(ctx, base.merged(Extension(speed=ctx.speed * x)), "time") < WAVEFORM_KNOWN_RMSD:
            x, _ = minimize_scalar(lambda fc: misfit(ctx, base.merged(Extension(speed=ctx.speed * fc)), "time"),
                                    x - 0.03, x + 0.03, 13)
        lag, _ = envelope_terms(ctx, base.merged(Extension(speed=ctx.speed * x)))
        return Fit(cause, Extension(speed=ctx.speed * x, t_first=ctx.t_first - lag if lag else None),
                   {"speed_factor": x, "true_speed_m_s": ctx.speed * x},
                   nuisance="" if ctx.recs[0].t_known else "first-axle time re-aligned on the validation data")

    def transfer(self, fit: Fit, val: Ctx, base: Extension) -> Extension:
        e = Extension(speed=val.speed * fit.parameters["speed_factor"])
        lag, _ = envelope_terms(val, base.merged(e))
        return replace(e, t_first=val.t_first - lag) if lag else e

    def significant(self, fit: Fit, opt, ev: dict | None = None, bands=None, ctx: Ctx | None = None) -> tuple[bool, str]:
        return (abs(fit.parameters["speed_factor"] - 1) > SPEED_EFFECT_MIN,
                f"speed off by more than {100 * SPEED_EFFECT_MIN:g} % (below, the stated vehicle's axle geometry is not told apart)")

    def agree(self, a: Fit, b: Fit, res: Resolution | None = None) -> tuple[bool, str]:
        """Speed factors on the same side of 1 and within SPEED_FACTOR_TOL of each other."""
        fa, fb = a.parameters["speed_factor"], b.parameters["speed_factor"]
        side = (fa > 1) == (fb > 1)
        ok = side and abs(fa - fb) <= SPEED_FACTOR_TOL
        return ok, (f"speed factors {fa:.4f} and {fb:.4f}" + ("" if side else ", on either side of 1")
                    + f", {abs(fa - fb):.4f} apart ({'<=' if abs(fa - fb) <= SPEED_FACTOR_TOL else '>'} {SPEED_FACTOR_TOL})")

    def search_bounds(self, fit: Fit, ctx: Ctx) -> dict[str, SearchBound]:
        """The envelope fit's SPEED_SEARCH, at the agreement tolerance SPEED_FACTOR_TOL (the
        envelope fit's repeatability); the waveform refinement searches ±3 % around the
        envelope's estimate, so a refined factor can pass the bound: it counts as at it."""
        return {"speed_factor": SearchBound(SPEED_SEARCH[0], SPEED_SEARCH[1], SPEED_FACTOR_TOL, False,
                                            f"the envelope fit's repeatability {SPEED_FACTOR_TOL:g} (SPEED_FACTOR_TOL)")}

    def param_space(self, fit: Fit, ctx: Ctx, base: Extension):
        P = fit.parameters
        v = ctx.speed
        tf = fit.ext.t_first
        return (np.array([P["speed_factor"]]), lambda z: Extension(speed=v * z[0], t_first=tf), [1e-3], "envelope",
                lambda z: {"speed_factor": z[0], "true_speed_m_s": v * z[0]})

    def scenario_changes(self, nominal, P: dict) -> tuple[dict, list[str]]:
        return {"speed": nominal.speed * P["speed_factor"]}, []


CAUSE = SpeedError()
