"""Damping of pad, ballast and layers off nominal: the rail seat's transfer peak, height and width.

Evidence: the level difference at the model's peak against the median difference. Fit: one
factor on every damping (pad, ballast, layer μ*, λ*), 0.1–10: on the sleeper/rail transfer where
the records hold both channels (with the ballast stiffness as a nuisance, :func:`transfer_fit`),
else on the band levels. Claim: factor outside [1/1.3, 1.3], on its band-level gain, or on the
transfer (:meth:`LayerDamping.evidence_claim`): the factor fitted on the calibration data's
transfer lowers the validation data's transfer misfit by DAMPING_TRANSFER_GAIN_PCT beyond what
the stiffness alone does there.

Why the transfer: the sleeper's acceleration over the rail's is the transfer of the rail seat
(rail → pad → sleeper → ballast), the same under every roughness, so it needs no roughness phase
and no survey. For a sleeper of mass M_s on a pad (k_p, c_p) and ballast (k_b, c_b),
s/r = (k_p + iωc_p)/(k_p + k_b − ω²M_s + iω(c_p + c_b)): a peak at ω² = (k_p + k_b)/M_s whose
height is ∝ 1/(c_p + c_b) and whose half-power width is (c_p + c_b)/M_s. The damping factor
scales c_p and c_b together, so it sets the peak's height and width; the stiffness moves its
frequency. The 1/6-octave band levels cannot see either: world 2's nominal peak is 0.21–0.30 of
its frequency wide, about a band and a half, and the band-level fit scattered 0.27–1.9 on
nominal track (agreement_note). On the world-2 tuning cases the transfer fit gives 0.40, 3.47,
0.58 for true factors 0.33, 3.40, 0.38 and 1.00–1.01 on the controls (docs/diagnosis_world2.md
"Layer damping on the sleeper/rail transfer").
"""
from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from solvers.diagnosis.causes.base import FactorCause, Fit
from solvers.diagnosis.context import TRANSFER_MIN_COHERENCE, Ctx, channel_pair, measured_transfer, model_transfer_db
from solvers.diagnosis.model import Extension
from solvers.diagnosis.nuisance import fit_unsprung
from solvers.diagnosis.search import minimize_scalar

#: The sleeper/rail transfer is compared over [f_m / TRANSFER_SPAN, f_m · TRANSFER_SPAN] around
#: the nominal model's transfer peak f_m [-]: one octave each side holds the peak and the flanks
#: that fix its height (the half-power width at nominal damping is 0.2–0.3 f_m in world 2).
TRANSFER_SPAN = 2.0
#: Range of the ballast-stiffness nuisance of the transfer fit [-] (foundation_stiffness's own).
STIFFNESS_NUISANCE = (0.2, 5.0)
#: Least gain of the validation data's transfer misfit [%], the model with the damping and
#: stiffness factors fitted on the calibration data's transfer against the model with the
#: stiffness alone fitted there, for a claim on the transfer. Set on the world-2 TUNING cases,
#: round 0 (docs/diagnosis_world2.md "Layer damping on the sleeper/rail transfer"): 28.6, 83.7
#: and 92.1 % where the damping is off nominal; without it at most 20.6 % (t-unmodelled_resonance-2,
#: a mount resonance at 385 Hz on one channel, which the transfer sees too; 43.4 % on
#: t-unmodelled_resonance-1 with the factor at its bound of 10, which core's bound rule refuses),
#: the rest at most 15.1 %. 25 % lies between the largest gain without the cause and the
#: smallest with it; checked on the seen sets x- and y- (same section).
DAMPING_TRANSFER_GAIN_PCT = 25.0


class LayerDamping(FactorCause):
    name = "layer_damping"
    field = "damping_factor"
    param = "damping_factor"
    bounds = (0.1, 10.0)
    effect = 1.3
    effect_rule = "damping factor outside [1/1.3, 1.3]"
    impact = False
    bias_dominated = ()
    uses = ("the sleeper/rail transfer's peak height and width (fit and claim, where both channels are "
            "recorded); band levels after the roughness fit (peak height against off-peak levels)")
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

    def fit(self, ctx: Ctx, base: Extension, ev: dict) -> Fit:
        """The factor on the sleeper/rail transfer (:func:`transfer_fit`, the stiffness a
        nuisance there) where the records have both channels, then the passage's unsprung mass
        at that factor on the band levels; else the band-level fit (FactorCause.fit)."""
        tf = transfer_fit(ctx, base)
        if tf is None:
            return super().fit(ctx, base, ev)
        f = tf["damping_factor"]
        u = fit_unsprung(ctx, base.merged(self._ext(base, f, base.unsprung_factor)), self.metric)
        return Fit(self.name, self._ext(base, f, u), {self.param: f},
                   nuisance="unsprung-mass factor (the passing consist's wheels) refitted on the validation data; "
                            f"the factor fitted on the sleeper/rail transfer with the ballast stiffness a nuisance "
                            f"({tf['stiffness_factor']:.3g} there)")

    def evidence_claim(self, fit: Fit, cal: Ctx, val: Ctx, base: Extension, base_val: Extension,
                       min_gain_pct: float = 10.0) -> dict | None:
        """The claim basis on the sleeper/rail transfer (module docstring): the damping and
        stiffness factors fitted on the calibration data's transfer lower the validation
        data's transfer misfit by DAMPING_TRANSFER_GAIN_PCT against the stiffness alone fitted
        there. None without both channels."""
        tf = transfer_fit(cal, base)
        Jv = transfer_objective(val, base_val)
        if tf is None or Jv is None:
            return None
        ks, k2, d2 = tf["stiffness_only"], tf["stiffness_factor"], tf["damping_factor"]
        before, after = Jv((ks, 1.0)), Jv((k2, d2))
        gain = 100.0 * (1 - after / before) if before > 0 else 0.0
        ok = bool(gain >= DAMPING_TRANSFER_GAIN_PCT)
        why = (f"sleeper/rail transfer on the validation data: misfit {before:.2f} dB with the stiffness alone "
               f"fitted on the calibration data (factor {ks:.3g}), {after:.2f} dB with damping {d2:.3g} and stiffness "
               f"{k2:.3g}: gain {gain:.1f} % ({'>=' if ok else '<'} {DAMPING_TRANSFER_GAIN_PCT:.0f} %)")
        return {"basis": "transfer", "stiffness_only_factor": ks, "stiffness_factor": k2, "damping_factor": d2,
                "misfit_before_db": before, "misfit_after_db": after, "gain_pct": gain,
                "threshold_pct": DAMPING_TRANSFER_GAIN_PCT, "passed": ok, "test": why}

    def scenario_changes(self, nominal, P: dict) -> tuple[dict, list[str]]:
        tr, f = nominal.track, P["damping_factor"]
        ch = {"track.pad.damping": tr.pad.damping * f, "track.ballast.damping": tr.ballast.damping * f}
        for i, L in enumerate(tr.layers):
            ch[f"track.layers.{i}.mu_star"] = L.mu_star * f
            ch[f"track.layers.{i}.lam_star"] = L.lam_star * f
        return ch, []


CAUSE = LayerDamping()


# --------------------------------------------------------------------------- the rail seat's transfer
def transfer_levels(ctx: Ctx, ext: Extension):
    """(f [Hz], measured dB, model dB, coherence) of the sleeper/rail transfer over ``ctx``'s
    window: the measured H1 (context.measured_transfer) and the model's expected power ratio
    of the two channels under a white roughness with their chain factors (as
    evidence.transfer_evidence does for whole records); None without a sleeper and a rail channel."""
    pair = channel_pair(ctx.recs)
    if pair is None:
        return None
    rs, rr = ctx.recs[pair[0]], ctx.recs[pair[1]]
    key = ("H1", ctx.i0, ctx.i1)
    if key not in rs.cache:
        w = slice(ctx.i0, ctx.i1)
        rs.cache[key] = measured_transfer(rs.meas_bp[w], rr.meas_bp[w], rs.fs)
    f, d_meas, coh = rs.cache[key]
    return f, d_meas, model_transfer_db(rs, rr, ctx, ext, f), coh


def _factors(base: Extension, z) -> Extension:
    """``base`` with its ballast stiffness and damping factors multiplied by z = (k, d)."""
    return base.merged(Extension(ballast_factor=z[0] * base.ballast_factor, damping_factor=z[1] * base.damping_factor,
                                 unsprung_factor=base.unsprung_factor))


def transfer_objective(ctx: Ctx, base: Extension):
    """(k, d) ↦ RMS [dB] of measured minus modelled sleeper/rail transfer, its mean removed (a
    channel's sensitivity is no track property), over the coherent bins
    (context.TRANSFER_MIN_COHERENCE) within TRANSFER_SPAN of the model's own transfer peak,
    the model ``base`` with its stiffness and damping factors times k and d; None without a
    channel pair or with fewer than 5 such bins."""
    t0 = transfer_levels(ctx, base)
    if t0 is None:
        return None
    f, d_meas, d_nom, coh = t0
    lo, hi = ctx.recs[0].bands[0][0], ctx.recs[0].bands[1][-1]
    inband = (f >= lo) & (f <= hi)
    if not inband.any():
        return None
    fm = float(f[inband][np.argmax(d_nom[inband])])
    m = inband & (f >= fm / TRANSFER_SPAN) & (f <= fm * TRANSFER_SPAN) & (coh >= TRANSFER_MIN_COHERENCE)
    if m.sum() < 5:
        return None

    def J(z) -> float:
        d_mod = d_nom if tuple(z) == (1.0, 1.0) else transfer_levels(ctx, _factors(base, z))[2]
        d = (d_meas - d_mod)[m]
        return float(np.sqrt(np.mean((d - d.mean()) ** 2)))
    return J


def transfer_fit(ctx: Ctx, base: Extension) -> dict | None:
    """The damping factor fitted on ``ctx``'s sleeper/rail transfer with the ballast stiffness
    a nuisance: the stiffness alone first (grid and Brent in log over STIFFNESS_NUISANCE), then
    both from there (Nelder–Mead in log, 1 % steps). {'stiffness_only', 'stiffness_factor',
    'damping_factor', 'misfit_db'}, factors relative to ``base``'s; None where
    :func:`transfer_objective` is None. Cached per window and model on the sleeper record."""
    J = transfer_objective(ctx, base)
    if J is None:
        return None
    pair = channel_pair(ctx.recs)
    cache = ctx.recs[pair[0]].cache
    key = ("damping_transfer_fit", ctx.i0, ctx.i1, repr(base))
    if key in cache:
        return cache[key]
    klo, khi = math.log(STIFFNESS_NUISANCE[0]), math.log(STIFFNESS_NUISANCE[1])
    dlo, dhi = math.log(CAUSE.bounds[0]), math.log(CAUSE.bounds[1])
    jl = lambda z: J((math.exp(z[0]), math.exp(z[1])))  # noqa: E731
    lk, _ = minimize_scalar(lambda x: jl((x, 0.0)), klo, khi)
    r = optimize.minimize(jl, [lk, 0.0], method="Nelder-Mead", bounds=[(klo, khi), (dlo, dhi)],
                          options={"xatol": 0.01, "fatol": 1e-4,
                                   "initial_simplex": [[lk, 0.0], [min(lk + 0.3, khi), 0.0], [lk, 0.5]]})
    z = r.x if r.fun <= jl((lk, 0.0)) else np.array([lk, 0.0])
    out = {"stiffness_only": math.exp(lk), "stiffness_factor": float(math.exp(z[0])),
           "damping_factor": float(math.exp(z[1])), "misfit_db": float(min(r.fun, jl((lk, 0.0))))}
    cache[key] = out
    return out
