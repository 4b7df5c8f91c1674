"""A hanging (voided) sleeper: the ballast acts only after a gap closes under the wheel.

Evidence: the *load contrast* of the sleeper/rail transfer (:func:`load_contrast`, measured
channels only), with the skewness of the low-passed sleeper channel and the amplification at
each axle's passage. Fit: the gap at the reference sleeper where the transfer turns from
hanging to supported (:func:`closure_gap`: the voided seat's static deflection there), else on
the band levels over 0.05–4 mm.
Claim: with every axle away the transfer stands half a hanging sleeper's excess over the
supported seat (:data:`HANGING_EXCESS_SHARE`) and the load contrast reaches
:data:`MIN_LOAD_CONTRAST_DB` (the specific evidence: a linear seat's transfer does not depend on
where the wheels are) — or, without the contrast, the unloaded excess reaches that of a seat on
the stiffness search's softest ballast (:data:`SOFTEST_SEAT_FACTOR`: a gap that hardly closes
under the loads hangs at every wheel position) — and the gain rules.

Physics of the load contrast. The sleeper under the sensor is driven only through its pad by
the rail above it (both sensors at x = 0). Supported, its transfer is that of the seat,
S/R = K_p / (K_p + K_b − ω² m_s), whatever excites the rail: a linear track has one transfer
with a wheel on the sleeper and with every wheel metres away. A voided sleeper is supported
only while the wheel load holds the gap closed; with the wheels away it hangs from the rail on
its pad, S/R = K_p / (K_p − ω² m_s). Below the hanging sleeper's pad resonance
f_p = √(K_p/m_s)/2π the hanging transfer is the larger one (nominal world-2 track, K_p = 90
MN/m, K_b = 85 MN/m, m_s = 149 kg per seat: f_p = 124 Hz; 20 log10 of the ratio of the two is
+6.6 dB at 50 Hz, +8.3 dB at 80 Hz). So the ratio of |S/R| with every axle far from the sensor
(gap open) to |S/R| with an axle over it (gap closed), in the 1/3-octave bands below 0.8 f_p,
is ≈ 0 dB on a linear track and positive with a void; and the unloaded |S/R| itself stands
above the model's supported seat by up to the full hanging/supported ratio. It needs no model level and no phase of
the roughness (issue 10: the transfer between the channels shows track-side causes).
"""
from __future__ import annotations

import math

import numpy as np
from scipy import signal

from solvers.diagnosis.causes.base import Cause, Fit, Resolution, SearchBound
from solvers.diagnosis.causes.foundation_stiffness import FoundationStiffness
from solvers.diagnosis.search import minimize_scalar

#: Largest ratio of two gaps fitted on independent data that counts as the same void [-]: half
#: the step of the fit's log grid (13 points over 0.05–4 mm, a factor 80^(1/12) = 1.44 apart;
#: the gap misfit is many-valued, so the grid picks the valley and the bounded search refines
#: it): two fits in one valley lie within half a step, 1.44^(1/2) = 1.20.
GAP_RATIO = 80 ** (1 / 24)
#: Range of gaps searched [m] (13 log points, then Brent; the closure's gap is used only inside it).
GAP_SEARCH = (5e-5, 4e-3)

#: Load contrast windows [m]: "loaded" while an axle is within LOADED_M of the sensor sleeper
#: (the voided seat's influence line is near its peak there, so a gap of 0.3–0.7 of the voided
#: static deflection is closed), "unloaded" while every axle is farther than UNLOADED_M (about
#: 4.6 sleeper spacings: the rail's static deflection there is a few per cent of its peak, so
#: the gap is open) and the train is within 30 m (the rail still vibrates under its wheels)
LOADED_M = 0.3
UNLOADED_M = 3.0
#: Lowest band edge of the load contrast [Hz] (below it the channels are the quasi-static
#: bowl and the trolley-survey roughness, not the seat's dynamic transfer); the highest is
#: 0.8 f_p, below the hanging sleeper's pad resonance (:func:`load_contrast`)
CONTRAST_F_LO = 40.0
#: Share of the hanging sleeper's full transfer excess (hanging over supported seat, in dB)
#: that the unloaded transfer must show over the model's supported seat to claim a void [-]:
#: half, the midpoint between a supported seat (0 dB) and a freely hanging one. World 2's
#: tuning cases (benchmarks/void_contrast.py; full excess +7.44 dB on their nominal seat, so the
#: test is 3.72 dB): without a void (31 cases) the unloaded excess is at most +1.64 dB
#: (t-foundation_stiffness-2), with one +5.60, +6.05, +6.90 dB
HANGING_EXCESS_SHARE = 0.5
#: Smallest load contrast, mean over the passages, that claims a void [dB]: the excess above
#: must depend on the load in the void's sense (lower with a wheel over the sleeper), which a
#: uniformly different seat (a soft ballast: K_b 0.2× gives +5 dB unloaded *and* loaded) does
#: not. World 2's tuning cases: without a void at most +0.05 dB (t-layer_damping-0), with one
#: +4.35, +2.18, +0.42 dB (t-hanging_sleeper-2 fails: at 26-32 m/s the band filters' response,
#: ~20 ms, smears the 20 ms closed-gap window into the open one; +1.34/-0.49 dB per passage)
MIN_LOAD_CONTRAST_DB = 0.5
#: Lowest ballast factor a uniformly different seat may have before a void is the only reading
#: of an unloaded excess without load contrast [-]: the foundation stiffness's own search bound
#: (FoundationStiffness.bounds[0], 0.2). A void whose gap hardly closes
#: under the passing loads hangs at every wheel position, so it has no load contrast
#: (world 2's SEEN set z-: z-hanging_sleeper-0/-1, contrasts +0.13 and −2.08 dB, unloaded
#: excesses +6.20 and +5.86 dB of a hanging sleeper's +7.44; the fitted gaps within −9 … +1 %,
#: not claimed); a linear seat that soft in the unloaded bands would need a ballast below 0.2
#: of nominal, a track the diagnosis' stiffness search does not consider. So where the unloaded
#: excess reaches the excess of the model's seat on a ballast SOFTEST_SEAT_FACTOR × nominal
#: (:func:`load_contrast`'s 'softest_seat_excess_db': +5.2 dB on world 2's seat), the load
#: contrast is not required: the sleeper has (almost) no ballast support, hanging or not
#: (measured on the tuning and seen sets, docs/diagnosis_world2.md "Right fits that are not
#: claimed, helper i12v").
SOFTEST_SEAT_FACTOR = FoundationStiffness.bounds[0]
from solvers.diagnosis.context import Ctx, channel_pair, misfit, sosfiltfilt


def third_octave_bands(f_lo: float, f_hi: float) -> list:
    """The 1/3-octave bands (base-10 centres 10^(n/10) Hz, edges × 10^(±1/20)) lying wholly
    inside [f_lo, f_hi] [Hz], as (lower, upper) edges."""
    out = []
    for n in range(0, 50):
        fc = 10 ** (n / 10)
        lo, hi = fc * 10 ** -0.05, fc * 10 ** 0.05
        if lo >= f_lo and hi <= f_hi:
            out.append((lo, hi))
    return out


def seat_transfers(p, w, ext: Extension | None = None):
    """(supported, hanging) sleeper/rail transfer of the seat under the sensor at ω [rad/s]:
    K_p/(K_p + K_b − ω² m_s) and K_p/(K_p − ω² m_s), K_p = k_p + iωc_p, K_b = k_b + iωc_b with
    the model's ballast and damping factors (model._support: the same seat)."""
    ext = ext or Extension()
    w = np.asarray(w, float)
    Kp = p.k_p + 1j * w * p.c_p * ext.damping_factor
    Kb = p.k_b * ext.ballast_factor + 1j * w * p.c_b * ext.damping_factor
    return Kp / (Kp + Kb - w ** 2 * p.m_s), Kp / (Kp - w ** 2 * p.m_s)


def sleeper_rail(recs):
    """One passage's sleeper and rail records, its window, sampling rate and sample times [s]:
    ``(rs, rr, pa, fs, t)``; None when it lacks either channel."""
    pair = channel_pair(recs)
    if pair is None:
        return None
    rs, rr = recs[pair[0]], recs[pair[1]]
    pa, fs = rs.fw.pa, rs.fs
    return rs, rr, pa, fs, pa.t0 + np.arange(pa.n) / fs


def load_contrast(per_passage, p, loaded_m: float = LOADED_M, unloaded_m: float = UNLOADED_M,
                  f_lo: float = CONTRAST_F_LO, ext: Extension | None = None):
    """Load contrast of the measured sleeper/rail transfer, per passage (see the module doc).

    For each passage with a sleeper and a rail channel: the axle times t_k = t_first + d_k/v
    (the diagnosis' first-axle time and reported speed, the consist's axle offsets d_k), the
    samples with an axle within ``loaded_m`` of the sensor and those with every axle farther
    than ``unloaded_m`` (while the train is within 30 m); in each 1/3-octave band of
    [f_lo, 0.8 f_p], f_p = √(k_p/m_s)/2π, the RMS ratio sleeper/rail in each set; the contrast
    is 20 log10 (unloaded ratio / loaded ratio), its mean over the bands. The *unloaded excess*
    is the unloaded ratio over the model's supported seat (:func:`seat_transfers`, band mean of
    |ρ|², the two channels' chain gains), in dB, mean over the bands; the *hanging excess* the
    same for a freely hanging sleeper (what a void with its gap open shows). The RMS ratio is
    the |H| estimate √(G_ss/G_rr), which sensor noise pulls towards the two noises' ratio —
    down here, where the rail channel's noise is the larger: it can hide a void, not invent
    one. Returns None without a channel pair, else {'contrast_db', 'unloaded_excess_db'
    (means over passages), 'per_passage_db', 'unloaded_excess_per_passage_db', 'bands_db'
    (per passage), 'hanging_excess_db', 'pad_resonance_hz'}.
    """
    from solvers.diagnosis.context import _chain_gain2
    ext = ext or Extension()
    if not p.m_s > 0 or not p.k_p > 0:
        raise ValueError(f"load contrast: sleeper mass ({p.m_s} kg) and pad stiffness ({p.k_p} N/m) must be positive")
    f_p = math.sqrt(p.k_p / p.m_s) / (2 * math.pi)
    per, bands_db, unl = [], [], []
    hang_db = soft_db = None
    for recs, v, tf in per_passage:
        opened = sleeper_rail(recs)
        if opened is None:
            return None
        rs, rr, pa, fs, t = opened
        ta = tf + np.asarray(rs.fw.p.axles, float) / v
        dist = v * np.min(np.abs(t[:, None] - ta[None, :]), axis=1)
        near = (t > ta.min() - 30.0 / v) & (t < ta.max() + 30.0 / v)
        L, U = dist < loaded_m, (dist > unloaded_m) & near
        bands = [b for b in third_octave_bands(f_lo, 0.8 * f_p) if b[1] < 0.45 * fs]
        if not bands or L.sum() < 8 or U.sum() < 8:
            continue
        vals, exc, hang, softest = [], [], [], []
        for lo, hi in bands:
            sos = signal.butter(4, [lo, hi], "bandpass", fs=fs, output="sos")
            s, r = sosfiltfilt(sos, rs.meas), sosfiltfilt(sos, rr.meas)
            pl, pu = np.mean(r[L] ** 2), np.mean(r[U] ** 2)
            if not (pl > 0 and pu > 0):
                continue
            ratio_u = np.mean(s[U] ** 2) / pu
            vals.append(10 * math.log10(ratio_u / (np.mean(s[L] ** 2) / pl + 1e-300) + 1e-300))
            fb = np.linspace(lo, hi, 64)
            sup, hng = seat_transfers(p, 2 * np.pi * fb, ext)
            chain = np.mean(_chain_gain2(fb, ext, "sleeper") / _chain_gain2(fb, ext, "rail"))
            m_sup = np.mean(np.abs(sup) ** 2) * chain
            exc.append(10 * math.log10(ratio_u / m_sup + 1e-300))
            hang.append(10 * math.log10(np.mean(np.abs(hng) ** 2) / np.mean(np.abs(sup) ** 2)))
            soft, _ = seat_transfers(p, 2 * np.pi * fb, Extension(ballast_factor=SOFTEST_SEAT_FACTOR * ext.ballast_factor,
                                                                  damping_factor=ext.damping_factor))
            softest.append(10 * math.log10(np.mean(np.abs(soft) ** 2) / np.mean(np.abs(sup) ** 2)))
        if vals:
            per.append(float(np.mean(vals)))
            unl.append(float(np.mean(exc)))
            bands_db.append([float(x) for x in vals])
            hang_db = float(np.mean(hang))
            soft_db = float(np.mean(softest))
    if not per:
        return None
    return {"contrast_db": float(np.mean(per)), "per_passage_db": per, "bands_db": bands_db,
            "unloaded_excess_db": float(np.mean(unl)), "unloaded_excess_per_passage_db": unl,
            "hanging_excess_db": hang_db, "softest_seat_excess_db": soft_db, "pad_resonance_hz": f_p}
from solvers.diagnosis.model import Extension


#: Clear transition for a closure estimate [dB]: the open-gap ratio must stand this much above
#: the closed-gap one (half the +7.4 dB of world 2's seat; the non-void tuning cases' contrasts
#: are at most +0.05 dB), else no estimate
CLOSURE_MIN_STEP_DB = 3.0


def closure_gap(per_passage, p, ext: Extension | None = None, n_bins: int = 10):
    """The gap [m] at which the measured sleeper/rail transfer turns from hanging to supported.

    The gap closes where the voided seat's static deflection under the train, u_v(t) = Q Σ_k
    w_void(x_k(t)) (the FE influence line :func:`solvers.diagnosis.model.void_influence`, the
    model's static wheel load Q, the axles at x_k = v (t − t_k)), reaches the gap. Per passage:
    the samples with an axle within 2 m, in n_bins bins of equal count in u_v; in each the RMS
    ratio sleeper/rail over the load contrast's bands (one band, 40 Hz … 0.8 f_p); the level
    of the lowest bin (open) and of the highest (closed) must differ by CLOSURE_MIN_STEP_DB;
    the estimate is u_v where the ratio first falls below their midpoint (linear between bin
    centres). Returns None without a channel pair or a clear step, else {'gap_m' (geometric
    mean over the passages), 'per_passage_m'}.
    """
    from solvers.diagnosis.model import void_influence
    ext = ext or Extension()
    f_p = math.sqrt(p.k_p / p.m_s) / (2 * math.pi)
    bands = third_octave_bands(CONTRAST_F_LO, 0.8 * f_p)
    if not bands:
        return None
    x, wv, _ = void_influence(p, ext.ballast_factor)
    est = []
    for recs, v, tf in per_passage:
        opened = sleeper_rail(recs)
        if opened is None:
            return None
        rs, rr, pa, fs, t = opened
        if bands[-1][1] >= 0.45 * fs:
            continue
        xs = v * (t[:, None] - (tf + np.asarray(rs.fw.p.axles, float) / v)[None, :])
        sel = np.min(np.abs(xs), axis=1) < 2.0
        if sel.sum() < 20 * n_bins:
            continue
        uv = p.Q * np.interp(xs, x, wv, left=0.0, right=0.0).sum(axis=1)
        sos = signal.butter(4, [bands[0][0], bands[-1][1]], "bandpass", fs=fs, output="sos")
        s2, r2 = sosfiltfilt(sos, rs.meas) ** 2, sosfiltfilt(sos, rr.meas) ** 2
        q = np.quantile(uv[sel], np.linspace(0, 1, n_bins + 1))
        cen, lev = [], []
        for a, b in zip(q[:-1], q[1:]):
            m = sel & (uv >= a) & (uv <= b)
            if m.sum() < 10 or not np.mean(r2[m]) > 0:
                continue
            cen.append(float(np.mean(uv[m])))
            lev.append(10 * math.log10(np.mean(s2[m]) / np.mean(r2[m]) + 1e-300))
        if len(lev) < 3 or lev[0] - lev[-1] < CLOSURE_MIN_STEP_DB:
            continue
        mid = 0.5 * (lev[0] + lev[-1])
        k = next(i for i in range(1, len(lev)) if lev[i] < mid)
        u = cen[k - 1] + (mid - lev[k - 1]) * (cen[k] - cen[k - 1]) / (lev[k] - lev[k - 1])
        if u > 0:
            est.append(float(u))
    if not est:
        return None
    return {"gap_m": float(np.exp(np.mean(np.log(est)))), "per_passage_m": est}


def contrast_evidence(lc: dict | None) -> dict:
    """The evidence entries of a :func:`load_contrast` result (None: no channel pair)."""
    lc = lc or {}
    return {"load_contrast_db": lc.get("contrast_db"),
            "load_contrast_per_passage_db": lc.get("per_passage_db", []),
            "load_contrast_bands_db": lc.get("bands_db", []),
            "unloaded_excess_db": lc.get("unloaded_excess_db"),
            "unloaded_excess_per_passage_db": lc.get("unloaded_excess_per_passage_db", []),
            "hanging_excess_db": lc.get("hanging_excess_db"),
            "softest_seat_excess_db": lc.get("softest_seat_excess_db")}


class HangingSleeper(Cause):
    name = "hanging_sleeper"
    impact = False
    bias_dominated = ("gap_m",)
    uses = ("sleeper/rail transfer with the gap open and closed (claim; its closure gives the gap), band "
            "levels (fit without a closure), skewness and axle-passage amplification of the sleeper channel")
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
                **contrast_evidence(load_contrast(obs.per_passage, p, ext=obs.ext)),
                "closure_gap_m": (lambda c: None if c is None else c["gap_m"])(closure_gap(obs.per_passage, p, obs.ext)),
                "score": abs(skm - sks) + max(0.0, (np.median(amp) if amp else 1) - 1)}

    def fit(self, ctx: Ctx, base: Extension, ev: dict) -> Fit:
        kind = "time" if self.metric == "impact" else self.metric
        J = lambda e: misfit(ctx, base.merged(e), kind)  # noqa: E731
        cause = self.name
        g0 = ((ev or {}).get(cause) or {}).get("closure_gap_m")
        if g0 is not None and GAP_SEARCH[0] < g0 < GAP_SEARCH[1]:
            # the transfer's closure places the gap (closure_gap); the band levels are flat or
            # many-valued in the gap where the survey does not resolve the rail (the model's
            # random-roughness response has no void): on world 2's tuning voids a search of one
            # grid step around the closure ran to its edge (t-hanging_sleeper-0: 0.89 mm for
            # 0.50, the closure 0.62) and is not made
            x = math.log(g0)
        else:
            x, _ = minimize_scalar(lambda lg: J(Extension(hanging=(0, math.exp(lg), 1.0))), math.log(GAP_SEARCH[0]), math.log(GAP_SEARCH[1]), 13)
        g = math.exp(x)
        return Fit(cause, Extension(hanging=(0, g, 1.0)), {"sleeper": 0, "gap_m": g})

    def significant(self, fit: Fit, opt, ev: dict | None = None, bands=None, ctx: Ctx | None = None) -> tuple[bool, str]:
        """The void's own evidence, from the two channels (a spectral gain alone any flexible
        extension can win): with every axle away the sleeper/rail transfer stands at least
        HANGING_EXCESS_SHARE of a hanging sleeper's excess over the model's supported seat, and
        lower with an axle over the sleeper (load contrast >= MIN_LOAD_CONTRAST_DB)."""
        e = (ev or {}).get(self.name) or {}
        c, x, h = e.get("load_contrast_db"), e.get("unloaded_excess_db"), e.get("hanging_excess_db")
        if c is None or x is None or h is None:
            return False, ("no load contrast: the void is claimed only from the sleeper/rail transfer, "
                           "which needs a sleeper and a rail channel")
        need = HANGING_EXCESS_SHARE * h
        ok_x, ok_c = x >= need, c >= MIN_LOAD_CONTRAST_DB
        soft = e.get("softest_seat_excess_db")
        ok_s = soft is not None and x >= soft
        why = (f"sleeper/rail transfer with every axle away {x:+.2f} dB over the supported seat "
               f"({'>=' if ok_x else '<'} {need:.2f} dB, {HANGING_EXCESS_SHARE:.0%} of a hanging sleeper's {h:+.2f} dB), "
               f"load contrast {c:+.2f} dB ({'>=' if ok_c else '<'} {MIN_LOAD_CONTRAST_DB:.1f} dB; unloaded against loaded, "
               f"below the hanging sleeper's pad resonance)")
        if soft is not None:
            why += (f"; or without the contrast an unloaded excess at least a seat on {SOFTEST_SEAT_FACTOR:g} × the "
                    f"ballast's {soft:+.2f} dB ({'>=' if ok_s else '<'}: "
                    + ("no linear seat the stiffness search considers is that soft: the sleeper hangs, its gap "
                       "hardly closing under the loads)" if ok_s else "a uniformly softer seat could explain it)"))
        return ok_x and (ok_c or ok_s), why

    def evidence_claim(self, fit: Fit, cal: Ctx, val: Ctx, base: Extension, base_val: Extension,
                       min_gain_pct: float = 10.0) -> dict:
        """The gain on the evidence the void is claimed from: the sleeper/rail transfer's
        misfit over the seat's load states on the validation data, with the gap from the
        closure on the calibration data (:func:`transfer_gain`), at least the cause's gain
        threshold (``min_gain_pct``, options.min_gain_pct: MIN_GAIN_PCT). The band levels cannot show the void without a survey: the
        model's void acts on its deterministic response, not on its random-roughness one."""
        p = cal.recs[0].fw.p
        tg = transfer_gain(cal, val, p, fit.parameters["gap_m"], base_val)
        need = min_gain_pct
        g = tg["gain_pct"]
        if g is None:
            return {"basis": "transfer", **tg, "passed": False, "test": "transfer: no channel pair or too few samples"}
        return {"basis": "transfer", **tg, "threshold_pct": need, "passed": bool(g >= need), "test": (
            f"sleeper/rail transfer on the validation data: misfit {tg['misfit_before_db']:.2f} dB supported, "
            f"{tg['misfit_after_db']:.2f} dB with a {tg['gap_m'] * 1e3:.3f} mm gap ({tg['gap_from']}): gain "
            f"{g:.1f} % ({'>=' if g >= need else '<'} {need:.0f} %)")}

    def agree(self, a: Fit, b: Fit, res: Resolution | None = None) -> tuple[bool, str]:
        """The same sleeper and gaps within GAP_RATIO."""
        sa, sb = int(a.parameters["sleeper"]), int(b.parameters["sleeper"])
        if sa != sb:
            return False, f"different sleepers ({sa} and {sb})"
        ga, gb = a.parameters["gap_m"], b.parameters["gap_m"]
        r = max(ga / gb, gb / ga)
        return r <= GAP_RATIO, (f"sleeper {sa}; gaps {ga * 1e3:.3f} and {gb * 1e3:.3f} mm, ratio {r:.3f} "
                                f"({'<=' if r <= GAP_RATIO else '>'} {GAP_RATIO:.2f})")

    def search_bounds(self, fit: Fit, ctx: Ctx) -> dict[str, SearchBound]:
        """The gap over GAP_SEARCH (log), at GAP_RATIO (half the grid's step, :meth:`agree`)."""
        return {"gap_m": SearchBound(GAP_SEARCH[0], GAP_SEARCH[1], GAP_RATIO, True, f"half the gap grid's step, {GAP_RATIO:.2f} (GAP_RATIO)")}

    def param_space(self, fit: Fit, ctx: Ctx, base: Extension):
        P = fit.parameters
        return (np.array([math.log(P["gap_m"])]), lambda z: Extension(hanging=(0, math.exp(z[0]), 1.0)),
                [0.03], "spectrum", lambda z: {"gap_m": math.exp(z[0])})

    def scenario_changes(self, nominal, P: dict) -> tuple[dict, list[str]]:
        return {"defects.hanging_sleepers": [{"sleeper": 0, "gap": P["gap_m"]}]}, []


CAUSE = HangingSleeper()


# --------------------------------------------------------------------------- transfer claim basis
def ctx_passages(ctx):
    """[(recs, speed, first-axle time, (i0, i1))] of a data set: the per-passage tuples the
    transfer functions read, with the data set's sample window (a single passage's halves)."""
    return [(ctx.recs, ctx.speed, ctx.t_first, (ctx.i0, ctx.i1))]


def transfer_misfit(passages, p, gap: float, ext: Extension | None = None, n_bins: int = 10) -> dict | None:
    """RMS difference [dB] between the measured sleeper/rail transfer and the one a void of
    ``gap`` [m] predicts, over the states of the seat's load (``gap`` 0: the supported seat).

    Per passage (``passages``: (recs, v, t_first, (i0, i1)) as :func:`ctx_passages`), in each
    1/3-octave band of [CONTRAST_F_LO, 0.8 f_p] (the load contrast's bands): the samples with
    every axle farther than UNLOADED_M (gap open) and those with an axle within 2 m, these in
    n_bins bins of equal count in the voided seat's static deflection u_v (as
    :func:`closure_gap`); per bin the measured level 10 log10(Σ s²/Σ r²) against the predicted
    10 log10(φ |H_hang|² + (1 − φ) |H_sup|²) times the channels' chain gains, φ the share of
    the bin's samples with u_v below the gap (open: the sleeper hangs from the rail). The
    seat's transfer does not depend on the rail roughness (nor on its phase): it is what a
    void changes. Returns None without a channel pair or samples, else {'misfit_db',
    'n_points'}.
    """
    from solvers.diagnosis.context import _chain_gain2
    from solvers.diagnosis.model import void_influence
    ext = ext or Extension()
    f_p = math.sqrt(p.k_p / p.m_s) / (2 * math.pi)
    x, wv, _ = void_influence(p, ext.ballast_factor)
    res = []
    for recs, v, tf, (j0, j1) in passages:
        opened = sleeper_rail(recs)
        if opened is None:
            return None
        rs, rr, pa, fs, t = opened
        bands = [b for b in third_octave_bands(CONTRAST_F_LO, 0.8 * f_p) if b[1] < 0.45 * fs]
        if not bands:
            continue
        inwin = (np.arange(pa.n) >= j0) & (np.arange(pa.n) < j1)
        ta = tf + np.asarray(rs.fw.p.axles, float) / v
        xs = v * (t[:, None] - ta[None, :])
        dist = np.min(np.abs(xs), axis=1)
        near = (t > ta.min() - 30.0 / v) & (t < ta.max() + 30.0 / v)
        sel = inwin & (dist < 2.0)
        unl = inwin & near & (dist > UNLOADED_M)
        if sel.sum() < 20 * n_bins or unl.sum() < 8:
            continue
        uv = p.Q * np.interp(xs, x, wv, left=0.0, right=0.0).sum(axis=1)
        q = np.quantile(uv[sel], np.linspace(0, 1, n_bins + 1))
        groups = [unl] + [sel & (uv >= a) & (uv <= b) for a, b in zip(q[:-1], q[1:])]
        for lo, hi in bands:
            sos = signal.butter(4, [lo, hi], "bandpass", fs=fs, output="sos")
            s2, r2 = sosfiltfilt(sos, rs.meas) ** 2, sosfiltfilt(sos, rr.meas) ** 2
            fb = np.linspace(lo, hi, 64)
            sup, hng = seat_transfers(p, 2 * np.pi * fb, ext)
            chain = np.mean(_chain_gain2(fb, ext, "sleeper") / _chain_gain2(fb, ext, "rail"))
            hs, hh = np.mean(np.abs(sup) ** 2) * chain, np.mean(np.abs(hng) ** 2) * chain
            for m in groups:
                if m.sum() < 8 or not np.sum(r2[m]) > 0:
                    continue
                phi = float(np.mean(uv[m] < gap)) if gap > 0 else 0.0
                meas = 10 * math.log10(np.sum(s2[m]) / np.sum(r2[m]) + 1e-300)
                res.append(meas - 10 * math.log10(phi * hh + (1 - phi) * hs))
    if not res:
        return None
    return {"misfit_db": float(np.sqrt(np.mean(np.square(res)))), "n_points": len(res)}


def transfer_gain(cal, val, p, fit_gap: float, ext: Extension | None = None) -> dict:
    """Validated gain [%] of a void on the sleeper/rail transfer: the gap from the closure on
    the calibration data alone (:func:`closure_gap`; the fit's gap where it finds no closure),
    the gain 100 (1 − misfit(gap)/misfit(0)) of :func:`transfer_misfit` on the validation
    data, which did not place the gap."""
    cl = closure_gap([(r, v, tf) for r, v, tf, _ in ctx_passages(cal)], p, ext) if (cal.i0, cal.i1) == (0, cal.recs[0].fw.pa.n) else None
    gap = cl["gap_m"] if cl is not None else fit_gap
    m0 = transfer_misfit(ctx_passages(val), p, 0.0, ext)
    m1 = transfer_misfit(ctx_passages(val), p, gap, ext)
    if m0 is None or m1 is None or not m0["misfit_db"] > 0:
        return {"gain_pct": None, "gap_m": gap, "gap_from": "closure" if cl is not None else "fit",
                "misfit_before_db": None, "misfit_after_db": None}
    return {"gain_pct": 100.0 * (1 - m1["misfit_db"] / m0["misfit_db"]), "gap_m": gap,
            "gap_from": "closure on the calibration data" if cl is not None else "the fit",
            "misfit_before_db": m0["misfit_db"], "misfit_after_db": m1["misfit_db"]}
