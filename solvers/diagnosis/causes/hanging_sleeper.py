"""A hanging (voided) sleeper: the ballast acts only after a gap closes under the wheel.

Evidence: skewness of the low-passed sleeper channel and the amplification at each axle's
passage. Fit: the gap (0.05–4 mm) at the reference sleeper, on the band levels. Claim: none of
its own beyond the gain rules (the void reshapes the spectrum; see docs/diagnosis.md).
"""
from __future__ import annotations

import math

import numpy as np
from scipy import signal

from solvers.diagnosis.causes.base import Cause, Fit, Resolution, minimize_scalar

#: Largest ratio of two gaps fitted on independent data that counts as the same void [-]: half
#: the step of the fit's log grid (13 points over 0.05–4 mm, a factor 80^(1/12) = 1.44 apart;
#: the gap misfit is many-valued, so the grid picks the valley and the bounded search refines
#: it): two fits in one valley lie within half a step, 1.44^(1/2) = 1.20.
GAP_RATIO = 80 ** (1 / 24)
from solvers.diagnosis.context import Ctx, misfit, sosfiltfilt
from solvers.diagnosis.model import Extension


class HangingSleeper(Cause):
    name = "hanging_sleeper"
    impact = False
    bias_dominated = ("gap_m",)
    uses = "band levels, skewness and axle-passage amplification of the sleeper channel"
    # world 2 tuning, round 0 (benchmarks/calibrate_claims.py --agreement): where the void is
    # absent its two fits agreed on t-drift-0 (0.50 and 0.44 mm, gain 8.8 %) and the spurious
    # gaps cluster at 0.4-0.65 mm (t-corrugation-0 0.46/0.65, t-drift-0); where it is present
    # they disagreed (t-hanging_sleeper-0: 0.91 and 0.62 mm, ratio 1.48) — and in world 1 too
    # (0.42 and 0.16 mm, truth 0.41). No tolerance separates the two: not a claim basis
    agreement_claims = False
    agreement_note = ("not claimed on agreement: the void's spurious fits agree with each other "
                      "(world 2 tuning t-drift-0: 0.50 and 0.44 mm) while a present void's need not "
                      "(t-hanging_sleeper-0: 0.91 and 0.62 mm); benchmarks/calibrate_claims.py")

    def evidence(self, obs) -> dict:
        fs, r0, p, cal, v, t, ext = obs.fs, obs.r0, obs.p, obs.cal, obs.v, obs.t, obs.ext
        sos_lo = signal.butter(4, 300 / (fs / 2), output="sos")
        ml, sl = sosfiltfilt(sos_lo, r0.meas), sosfiltfilt(sos_lo, r0.fw.run(ext))
        amp = []
        for d in p.axles:
            tk = cal.t_first + d / v
            w = (t > tk - 0.03) & (t < tk + 0.03)
            if w.any():
                amp.append(float(np.max(np.abs(ml[w])) / (np.max(np.abs(sl[w])) + 1e-30)))
        skm = float(np.mean(ml ** 3) / (np.mean(ml ** 2) ** 1.5 + 1e-30))
        sks = float(np.mean(sl ** 3) / (np.mean(sl ** 2) ** 1.5 + 1e-30))
        return {"skewness_measured": skm, "skewness_model": sks,
                "axle_passage_amplification": amp,
                "score": abs(skm - sks) + max(0.0, (np.median(amp) if amp else 1) - 1)}

    def fit(self, ctx: Ctx, base: Extension, ev: dict) -> Fit:
        kind = "time" if self.metric == "impact" else self.metric
        J = lambda e: misfit(ctx, base.merged(e), kind)  # noqa: E731
        cause = self.name
        x, _ = minimize_scalar(lambda lg: J(Extension(hanging=(0, math.exp(lg), 1.0))), math.log(5e-5), math.log(4e-3), 13)
        g = math.exp(x)
        return Fit(cause, Extension(hanging=(0, g, 1.0)), {"sleeper": 0, "gap_m": g})

    def significant(self, fit: Fit, opt, ev: dict | None = None, bands=None, ctx: Ctx | None = None) -> tuple[bool, str]:
        return True, ""

    def agree(self, a: Fit, b: Fit, res: Resolution | None = None) -> tuple[bool, str]:
        """The same sleeper and gaps within GAP_RATIO."""
        sa, sb = int(a.parameters["sleeper"]), int(b.parameters["sleeper"])
        if sa != sb:
            return False, f"different sleepers ({sa} and {sb})"
        ga, gb = a.parameters["gap_m"], b.parameters["gap_m"]
        r = max(ga / gb, gb / ga)
        return r <= GAP_RATIO, (f"sleeper {sa}; gaps {ga * 1e3:.3f} and {gb * 1e3:.3f} mm, ratio {r:.3f} "
                                f"({'<=' if r <= GAP_RATIO else '>'} {GAP_RATIO:.2f})")

    def param_space(self, fit: Fit, ctx: Ctx, base: Extension):
        P = fit.parameters
        return (np.array([math.log(P["gap_m"])]), lambda z: Extension(hanging=(0, math.exp(z[0]), 1.0)),
                [0.03], "spectrum", lambda z: {"gap_m": math.exp(z[0])})

    def scenario_changes(self, nominal, P: dict) -> tuple[dict, list[str]]:
        return {"defects.hanging_sleepers": [{"sleeper": 0, "gap": P["gap_m"]}]}, []


CAUSE = HangingSleeper()
