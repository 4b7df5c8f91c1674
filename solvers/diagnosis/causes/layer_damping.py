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
