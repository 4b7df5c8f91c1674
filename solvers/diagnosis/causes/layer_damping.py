"""Damping of pad, ballast and layers off nominal: the resonance peak's height against its flanks.

Evidence: the level difference at the model's peak against the median difference. Fit: one
factor on every damping (pad, ballast, layer μ*, λ*), 0.1–10, on the band levels. Claim: factor
outside [1/1.3, 1.3].
"""
from __future__ import annotations


import numpy as np

from solvers.diagnosis.causes.base import FactorCause


class LayerDamping(FactorCause):
    name = "layer_damping"
    field = "damping_factor"
    param = "damping_factor"
    bounds = (0.1, 10.0)
    effect = 1.3
    effect_rule = "damping factor outside [1/1.3, 1.3]"
    impact = False
    bias_dominated = ()
    uses = "band levels after the roughness fit (peak height against off-peak levels)"
    # Still not claimed on agreement (world 2 TUNING cases, round 0, benchmarks/claim_repeat.py,
    # 2026-12-18, helper i10c): where the damping is low (t-layer_damping-0/2, truth 0.33 / 0.38)
    # the two fits are 0.82 / 0.57 and 0.14 / 0.10 (not the truth: 2.5× and 2.7–3.8× off, and not
    # agreeing: ratios 1.44, 1.41 > 1.3), validated gains 1.1 and 5.4 %; where it is nominal the
    # fits scatter 0.27–1.55 with a 1-σ of 0.18–0.70 in the factor (the band levels hardly fix it)
    # and agree on 4 of 10 cases (t-drift-0 1.21/1.20, t-none-0 1.16/1.34, t-speed_error-1/2).
    # No agreement rule claims a right low damping on these data; t-layer_damping-1 (3.4) is
    # claimed on its gain (21.8 %).
    agreement_claims = False
    agreement_note = ("not claimed on agreement: on nominal world-2 track the factor fits 1.4–1.9 "
                      "on every case, alike on both data sets (a model-form bias of the surrogate's "
                      "track agrees with itself); benchmarks/calibrate_claims.py")

    def evidence(self, obs) -> dict:
        diffs, fpk = obs.diffs, obs.fpk
        pk_db = float(np.mean([d[np.argmin(np.abs(ff - b))] for (ff, d, _, _, _), (_, b) in zip(diffs, fpk)]))
        off = float(np.mean([np.median(d[(ff >= 40) & (ff <= 900)]) for (ff, d, _, _, _) in diffs]))
        return {"difference_at_model_peak_db": pk_db, "median_difference_db": off,
                "peak_minus_median_db": pk_db - off, "score": abs(pk_db - off) / 10}

    def scenario_changes(self, nominal, P: dict) -> tuple[dict, list[str]]:
        tr, f = nominal.track, P["damping_factor"]
        ch = {"track.pad.damping": tr.pad.damping * f, "track.ballast.damping": tr.ballast.damping * f}
        for i, L in enumerate(tr.layers):
            ch[f"track.layers.{i}.mu_star"] = L.mu_star * f
            ch[f"track.layers.{i}.lam_star"] = L.lam_star * f
        return ch, []


CAUSE = LayerDamping()
