"""A resonance the model lacks (fastening, baseplate, sensor mount): a peak fixed in frequency.

Evidence: the largest narrow excess of the measured over the modelled spectrum (60 Hz – band top)
per passage, and whether it stays at one frequency at both speeds. Fit: frequency, damping ratio
and gain of a base-excited SDOF factor on the sleeper channel's chain, on the band levels.
Claim: a peak a third of an octave inside the band, amplification > 2, damping ratio < 0.1.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from solvers.diagnosis.causes.base import HALF_BAND, Cause, Fit, Resolution, inside
from solvers.diagnosis.context import Ctx, misfit, misfit_vectors
from solvers.diagnosis.model import Extension

#: Lowest frequency of an unmodelled (component) resonance searched [Hz].
RESONANCE_MIN_HZ = 80.0


class UnmodelledResonance(Cause):
    name = "unmodelled_resonance"
    impact = False
    bias_dominated = ()
    uses = "band levels after the roughness fit (a narrow peak fixed in frequency at both speeds)"
    # world 2 tuning, round 0 (benchmarks/calibrate_claims.py --agreement): on data without a
    # resonance both fits land at one frequency, 430-457 Hz (t-none-0 450.8/456.8 Hz at a
    # 7.4 % gain, t-layer_damping-0 430.5/439.2 Hz): a feature of the nominal model's chain
    # that agrees with itself, as the factors' bias does; no present case was tested
    agreement_claims = False
    agreement_note = ("not claimed on agreement: on nominal world-2 track both fits find one "
                      "frequency, 430-457 Hz (t-none-0: 450.8 and 456.8 Hz), a model-form feature "
                      "agreeing with itself; benchmarks/calibrate_claims.py")

    def evidence(self, obs) -> dict:
        peaks, moving = obs.peaks, obs.moving
        f_peaks = [pk[0] for pk in peaks]
        same_f = len(peaks) > 1 and abs(f_peaks[0] - f_peaks[1]) / np.mean(f_peaks) < 0.05
        return {"peak_frequency_hz": f_peaks, "peak_excess_db": [pk[1] for pk in peaks],
                "same_frequency_at_both_speeds": bool(same_f and moving),
                "score": float(np.mean([pk[1] for pk in peaks])) / 10 * (1.0 if (same_f or not moving) else 0.3)}

    def fit(self, ctx: Ctx, base: Extension, ev: dict) -> Fit:
        kind = "time" if self.metric == "impact" else self.metric
        J = lambda e: misfit(ctx, base.merged(e), kind)  # noqa: E731
        cause = self.name
        f0s = ev["unmodelled_resonance"]["peak_frequency_hz"]
        fun = lambda z: misfit_vectors(ctx, base.merged(Extension(resonance=(math.exp(z[0]), math.exp(z[1]), z[2]))), kind)  # noqa: E731
        f_lo, f_hi = ctx.recs[0].bands[0][0], ctx.recs[0].bands[1][-1]
        # searched a third of an octave inside the compared band (a peak at its edge is a
        # level) and above RESONANCE_MIN_HZ: below it the track's own modes, which the model
        # has, and the stiffness and damping causes act (component resonances — fastening,
        # baseplate, sensor mount — lie above; world 1's low bands drew the fit to 42 Hz)
        r_lo = max(f_lo * 2 ** (1 / 3), RESONANCE_MIN_HZ)
        r_hi = max(f_hi * 2 ** (-1 / 3), 1.5 * r_lo)
        lo = np.array([math.log(r_lo), math.log(0.005), -0.95])
        hi = np.array([math.log(r_hi), math.log(0.5), 5.0])
        grid = [(J(Extension(resonance=(f0, 0.05, g0))), f0, g0)
                for f0 in np.geomspace(r_lo, r_hi, 16) for g0 in (0.3, 1.0)]
        starts = sorted(grid)[:3] + [(0, f0, 0.3) for f0 in f0s if r_lo <= f0 <= r_hi]
        best = None
        for _, f0, g0 in starts:
            x0 = inside([math.log(f0), math.log(0.05), g0], lo, hi)
            r = optimize.least_squares(fun, x0, bounds=(lo, hi), max_nfev=60, diff_step=1e-3)
            if best is None or r.cost < best.cost:
                best = r
        fr, ze, g = math.exp(best.x[0]), math.exp(best.x[1]), float(best.x[2])
        return Fit(cause, Extension(resonance=(fr, ze, g)), {"frequency_hz": fr, "damping_ratio": ze, "gain": g, "peak_amplification": abs(1 + g / (2j * ze))})

    def significant(self, fit: Fit, opt, ev: dict | None = None, bands=None, ctx: Ctx | None = None) -> tuple[bool, str]:
        P = fit.parameters
        # a peak at the edge of the compared band is indistinguishable from a level or a
        # slope there: its frequency must lie a third of an octave inside the band
        f_lo, f_hi = (bands[0][0], bands[1][-1]) if bands is not None else (0.0, math.inf)
        ok = max(f_lo * 2 ** (1 / 3), RESONANCE_MIN_HZ) * 0.999 < P["frequency_hz"] < f_hi * 2 ** (-1 / 3) * 1.001
        return (P["peak_amplification"] > 2.0 and P["damping_ratio"] < 0.1 and ok,
                "a peak inside the band (1/3 octave from its edges): amplification above 2 (6 dB) and damping ratio below 0.1")

    def agree(self, a: Fit, b: Fit, res: Resolution | None = None) -> tuple[bool, str]:
        """The same frequency within half a 1/6-octave band (HALF_BAND: the fit places a peak
        by the levels of the bands it straddles)."""
        fa, fb = a.parameters["frequency_hz"], b.parameters["frequency_hz"]
        r = max(fa / fb, fb / fa)
        return r <= HALF_BAND, (f"frequencies {fa:.1f} and {fb:.1f} Hz, ratio {r:.3f} "
                                f"({'<=' if r <= HALF_BAND else '>'} {HALF_BAND:.3f}, half a 1/6-octave band)")

    def param_space(self, fit: Fit, ctx: Ctx, base: Extension):
        P = fit.parameters
        def rep(z):
            ze, g = math.exp(z[1]), z[2]
            return {"frequency_hz": math.exp(z[0]), "damping_ratio": ze, "gain": g,
                    "peak_amplification": abs(1 + g / (2j * ze))}
        return (np.array([math.log(P["frequency_hz"]), math.log(P["damping_ratio"]), P["gain"]]),
                lambda z: Extension(resonance=(math.exp(z[0]), math.exp(z[1]), z[2])),
                [0.005, 0.05, 0.02], "spectrum", rep)

    def scenario_changes(self, nominal, P: dict) -> tuple[dict, list[str]]:
        return {}, [f"unmodelled resonance f = {P['frequency_hz']:.1f} Hz, zeta = {P['damping_ratio']:.3f}, gain = {P['gain']:.3f}"]


CAUSE = UnmodelledResonance()
