"""Foundation (ballast) stiffness off its nominal value: the track resonance moves.

Evidence: the measured and modelled spectral peak between 30 and 400 Hz (their frequency ratio,
squared, estimates the stiffness factor). Fit: one factor on the ballast stiffness, 0.2–5, on
the band levels after the roughness fit (a shifted track resonance lands at another wavenumber
at another speed, so a smooth roughness cannot absorb it). Claim: factor outside 1 ± 15 %.
"""
from __future__ import annotations

import math

import numpy as np

from solvers.diagnosis.causes.base import FactorCause


class FoundationStiffness(FactorCause):
    name = "foundation_stiffness"
    field = "ballast_factor"
    param = "ballast_stiffness_factor"
    bounds = (0.2, 5.0)
    effect = 1.15
    effect_rule = "stiffness factor outside 1 ± 15 %"
    impact = False
    bias_dominated = ()
    uses = "band levels after the roughness fit (spectral peak of the track resonance; the sleeper/rail ratio)"
    agreement_claims = False
    agreement_note = ("not claimed on agreement: on nominal world-2 track the factor fits 0.40–0.86 "
                      "on every case, alike on both data sets (a model-form bias of the surrogate's "
                      "track agrees with itself); benchmarks/calibrate_claims.py")

    def evidence(self, obs) -> dict:
        fpk, ratio = obs.fpk, float(np.mean([a / b for a, b in obs.fpk]))
        return {"measured_peak_hz": [a for a, _ in fpk], "model_peak_hz": [b for _, b in fpk],
                "frequency_ratio": ratio, "stiffness_factor_estimate": ratio ** 2,
                "score": abs(math.log(ratio)) * 5}

    def scenario_changes(self, nominal, P: dict) -> tuple[dict, list[str]]:
        return {"track.ballast.stiffness": nominal.track.ballast.stiffness * P["ballast_stiffness_factor"]}, []


CAUSE = FoundationStiffness()
