"""Foundation (ballast) stiffness off its nominal value: the track resonance moves.

Evidence: the measured and modelled spectral peak between 30 and 400 Hz (their frequency ratio,
squared, estimates the stiffness factor). Fit: one factor on the ballast stiffness, 0.2–5,
jointly with the passage's unsprung mass (:meth:`FoundationStiffness.fit`): on the band levels
after the roughness fit *and* on the sleeper/rail ratio of the same bands (misfit 'transfer')
where both channels are recorded; else on the band levels alone (FactorCause.fit). Claim:
factor outside 1 ± 15 % on its band-level gain, or on the sleeper/rail ratio
(:meth:`FoundationStiffness.evidence_claim`): the factor fitted on the calibration data and the
factor the validation data's transfer gives (the damping a nuisance) both above the scatter of one sleeper's own bed
(SEAT_SCATTER_FACTORS; stiff side only), and the calibration factor lowers the validation data's ratio misfit by
the cause's gain threshold.

Why the ratio (docs/diagnosis_world2.md, "Stiff ballast, traced", helper i13k): the band levels
see the stiffness through the wheel–track (P2) resonance, which the consist's unsprung mass
moves as well — f_P2 ∝ k^0.2 on world 2's nominal track above a factor 1 (the pad, 90 MN/m,
in series with the ballast saturates the support: 43.7 MN/m per seat at 1, 56.7 at 1.8), and ∝
m^−0.5 — so a ±25 % mass (the nuisance's range) stands in for a factor 1 → 1.7 and the band-level
misfit is a flat ridge along (k, m). The mass fitted first and the factor then (one round of
coordinate descent) stopped on that ridge near its start: 1.24 for 1.84. The sleeper/rail ratio
is the rail seat's transfer (k_p / (k_p + k_b − ω²M_s)), the same under any wheel: the mass
cannot move it, and it pins the factor where the band levels cannot.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from solvers.diagnosis.causes.base import FactorCause, Fit
from solvers.diagnosis.causes.layer_damping import transfer_fit
from solvers.diagnosis.context import Ctx, channel_pair, misfit
from solvers.diagnosis.model import Extension
from solvers.diagnosis.nuisance import UNSPRUNG_BOUNDS
from solvers.diagnosis.search import minimize_scalar

#: Per-sleeper scatter of the rail seat [-]: coefficients of variation of one sleeper's ballast
#: and pad stiffness about the track's (assumed: the order of measured sleeper-to-sleeper
#: scatter, as world 2 states it for its own per-sleeper draw, docs/diagnosis_world2.md
#: "Parameters and their sources"), and the nominal pad/ballast ratio of the seat (paper 002
#: table 1: 90 and 85 MN/m).
SEAT_COV_BALLAST, SEAT_COV_PAD, PAD_OVER_BALLAST = 0.2, 0.1, 90.0 / 85.0
#: The sleeper/rail ratio sees the instrumented sleeper's own seat: its peak, ω² = (k_p + k_b)/M_s,
#: reads k_p ε_p + K k_b ε_b, so the factor it gives on a nominal track (K = 1) scatters about 1
#: with σ = √(cov_b² + (k_p/k_b · cov_p)²) = 0.226. A factor is told from one sleeper's scatter
#: beyond SEAT_SIGMAS σ: the ratio-based claim needs the factor above 1 + 2.5σ = 1.57 (the soft
#: side is left to the band levels, FoundationStiffness.fit). 2σ (1.45) was measured first on
#: the seen nulls (controls, joints, corrugations, resonances, bandwidths, dampings, voids of h-,
#: z-, a-; docs/diagnosis_world2.md "Stiff ballast, traced"): the 12 controls' seats read 1.09 ±
#: 0.23 (the σ above), and one of 48 cases passed 2σ on both views (a-rail_joint-2, 1.48 and
#: 1.48; h-none-4 1.43 and 1.46) — the 2σ tail one sleeper's bed gives (2.3 %) — so the claim
#: stands at 2.5σ (0.6 %; none of the 48).
SEAT_SIGMA = math.hypot(SEAT_COV_BALLAST, PAD_OVER_BALLAST * SEAT_COV_PAD)
SEAT_SIGMAS = 2.5
SEAT_SCATTER_FACTORS = (1 - SEAT_SIGMAS * SEAT_SIGMA, 1 + SEAT_SIGMAS * SEAT_SIGMA)


def joint_misfit(ctx: Ctx, ext: Extension) -> float:
    """√(spectrum² + transfer²) [dB] of ``ext`` on ``ctx``: the band levels after the roughness
    fit and their sleeper/rail ratio (context.misfit), the two views the stiffness fit weighs
    alike (both RMS dB over the same bands)."""
    return math.hypot(misfit(ctx, ext, "spectrum"), misfit(ctx, ext, "transfer"))


class FoundationStiffness(FactorCause):
    name = "foundation_stiffness"
    field = "ballast_factor"
    param = "ballast_stiffness_factor"
    bounds = (0.2, 5.0)
    effect = 1.15
    effect_rule = "stiffness factor outside 1 ± 15 %"
    impact = False
    bias_dominated = ()
    uses = ("band levels after the roughness fit and their sleeper/rail ratio (the track resonance; "
            "the rail seat's transfer, which the wheels' mass cannot move)")
    agreement_claims = False
    agreement_note = ("not claimed on agreement: on nominal world-2 track the factor fits 0.40–0.86 "
                      "on every case, alike on both data sets (a model-form bias of the surrogate's "
                      "track agrees with itself); benchmarks/calibrate_claims.py")

    def evidence(self, obs) -> dict:
        fpk, ratio = obs.fpk, float(np.mean([a / b for a, b in obs.fpk]))
        return {"measured_peak_hz": [a for a, _ in fpk], "model_peak_hz": [b for _, b in fpk],
                "frequency_ratio": ratio, "stiffness_factor_estimate": ratio ** 2,
                "score": abs(math.log(ratio)) * 5}

    def fit(self, ctx: Ctx, base: Extension, ev: dict) -> Fit:
        """Where the records hold a sleeper and a rail channel, the factor alone on the sleeper/rail
        ratio first (:meth:`ratio_factor`; the mass does not enter it). Where that reads a
        stiffer seat than the model's (≥ 1), factor and mass jointly on both views
        (:func:`joint_misfit`, Nelder–Mead in log from there, the mass over
        nuisance.UNSPRUNG_BOUNDS); else, and without the two channels, the band-level fit of
        FactorCause.fit.

        Why the side decides (docs/diagnosis_world2.md, "Stiff ballast, traced"): each view is
        the better instrument where it is the more sensitive. On world 2's nominal seat
        d ln f / d ln K is 0.30 for P2 and 0.19 for the ratio's peak at K = 0.6 (the pad, in
        series, dominates the seat), 0.23 and 0.26 at 1, 0.17 and 0.32 at 1.8 (the ballast
        dominates the seat's peak, the pad saturates the track under the wheel): below 1 the
        band levels fix the factor better (z-foundation_stiffness-0, true 0.65: 0.69 on the band
        levels, 0.44 with the ratio, which carries one sleeper's bed), above 1 the ratio fixes it where the band levels leave a ridge along the mass."""
        if channel_pair(ctx.recs) is None:
            return super().fit(ctx, base, ev)
        lo, hi = (math.log(b) for b in self.bounds)
        ulo, uhi = (math.log(b) for b in UNSPRUNG_BOUNDS)
        u0 = min(max(math.log(base.unsprung_factor), ulo), uhi)
        lk = math.log(self.ratio_factor(ctx, base))
        if lk < 0:
            return super().fit(ctx, base, ev)

        def J(z) -> float:
            return joint_misfit(ctx, base.merged(self._ext(base, math.exp(z[0]), math.exp(z[1]))))
        z0 = np.array([lk, u0])
        r = optimize.minimize(J, z0, method="Nelder-Mead", bounds=[(lo, hi), (ulo, uhi)],
                              options={"xatol": 0.01, "fatol": 1e-4,
                                       "initial_simplex": [z0, [lk + (0.1 if lk + 0.1 <= hi else -0.1), u0],
                                                           [lk, u0 + (0.1 if u0 + 0.1 <= uhi else -0.1)]]})
        z = r.x if r.fun <= J(z0) else z0
        f, u = math.exp(z[0]), math.exp(z[1])
        return Fit(self.name, self._ext(base, f, u), {self.param: f},
                   nuisance=("unsprung-mass factor (the passing consist's wheels) refitted on the validation data; "
                             f"the factor fitted with the mass on the band levels and their sleeper/rail ratio "
                             f"({math.exp(lk):.3g} on the ratio alone)"))

    def ratio_factor(self, ctx: Ctx, base: Extension) -> float:
        """The factor the sleeper/rail ratio alone gives on ``ctx`` (misfit 'transfer'; grid and
        Brent in log over ``bounds``; the unsprung mass does not enter it) [-]."""
        lo, hi = (math.log(b) for b in self.bounds)
        x, _ = minimize_scalar(lambda lx: misfit(ctx, base.merged(self._ext(base, math.exp(lx))), "transfer"), lo, hi)
        return math.exp(x)

    def evidence_claim(self, fit: Fit, cal: Ctx, val: Ctx, base: Extension, base_val: Extension,
                       min_gain_pct: float = 10.0) -> dict | None:
        """The claim basis on the sleeper/rail ratio (module docstring), where the band levels
        gain too little (the roughness fit absorbs a smooth level change; the mass the P2 shift):
        the calibration fit's factor and the validation data's own seat factor (the sleeper/rail
        transfer with the damping a nuisance, layer_damping.transfer_fit) both above SEAT_SCATTER_FACTORS (the stiff side only: below 1 the
        ratio is not the instrument, :meth:`fit`), and the
        calibration factor (the mass refitted on the validation data) lowering the validation
        data's ratio misfit by ``min_gain_pct``. None without a channel pair."""
        f = fit.parameters[self.param]
        lo, hi = SEAT_SCATTER_FACTORS
        if f < hi:
            # nothing to measure: the ratio basis is the stiff side's, above one sleeper's scatter
            return {"basis": "transfer", "factor": f, "scatter_factors": [lo, hi], "passed": False,
                    "test": f"sleeper/rail ratio: factor {f:.3g} (calibration fit) not above one sleeper's scatter {hi:.2f}"}
        if channel_pair(val.recs) is None or channel_pair(cal.recs) is None:
            return None
        # the validation data's own seat factor with the seat's damping a nuisance: a damping
        # 4x nominal flattens the ratio's peak as a stiffer seat would in the band-level ratio
        # (z-layer_damping-2: 1.64 on the ratio alone, 1.03 with the damping free)
        tf = transfer_fit(val, base_val)
        if tf is None:
            return None
        fv = tf["stiffness_factor"]
        before = misfit(val, base_val, "transfer")
        after = misfit(val, base_val.merged(self.transfer(fit, val, base_val)), "transfer")
        gain = 100.0 * (1 - after / before) if before > 0 else 0.0
        beyond = f >= hi and fv >= hi
        ok = bool(beyond and gain >= min_gain_pct)
        why = (f"sleeper/rail ratio: factor {f:.3g} (calibration fit) and {fv:.3g} (the validation data's transfer, damping free) "
               f"{'both' if beyond else 'not both'} above one sleeper's scatter [{lo:.2f}, {hi:.2f}]; validation "
               f"ratio misfit {before:.2f} dB nominal, {after:.2f} dB at {f:.3g}: gain {gain:.1f} % "
               f"({'>=' if gain >= min_gain_pct else '<'} {min_gain_pct:.0f} %)")
        return {"basis": "transfer", "factor": f, "validation_ratio_factor": fv, "misfit_before_db": before,
                "misfit_after_db": after, "gain_pct": gain, "threshold_pct": min_gain_pct,
                "scatter_factors": [lo, hi], "passed": ok, "test": why}

    def scenario_changes(self, nominal, P: dict) -> tuple[dict, list[str]]:
        return {"track.ballast.stiffness": nominal.track.ballast.stiffness * P["ballast_stiffness_factor"]}, []


CAUSE = FoundationStiffness()
