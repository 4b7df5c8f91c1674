"""A resonance the model lacks (fastening, baseplate, sensor mount): a peak fixed in frequency.

Evidence: with a sleeper and a rail channel, the residual sleeper/rail transfer (measured H1
against the model's, :func:`solvers.diagnosis.evidence.transfer_evidence`): the rail roughness
cancels in it, and a resonance on one channel's sensor (a mount: base-excited SDOF) is a
narrow peak at one frequency at every speed, then a dip above; the sign says which channel.
With one channel, the largest narrow excess of the measured over the modelled spectrum
(60 Hz – band top) per passage. Fit: frequency, damping ratio and gain of a base-excited SDOF
factor on the named channel (one channel: on it), started at the evidence's peak, on the
log-ratio of the two channels' band levels against the model's (misfit 'transfer'; one
channel: the band levels). Claim: a peak a third of an octave inside the band, amplification
> 2, damping ratio < 0.1; with two channels also a transfer peak at the fitted frequency
standing 6 dB over its local baseline at every speed, with a dip above where the band shows it.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from solvers.diagnosis.causes.base import HALF_BAND, Cause, Fit, Resolution, SearchBound, inside
from solvers.diagnosis.context import Ctx, channel_pair, misfit, misfit_vectors
from solvers.diagnosis.model import Extension

#: Lowest frequency of an unmodelled (component) resonance searched [Hz].
RESONANCE_MIN_HZ = 80.0
#: Smallest excess of the transfer peak over its local baseline that is a resonance [dB]:
#: an amplification of 2, the same as the fitted effect's test (a mount of ζ ≤ 0.1 amplifies
#: by 1/(2ζ) ≥ 5; world-2 tuning mounts stood 10.6–14.8 dB, controls at most 6.8 dB).
TRANSFER_PEAK_DB = 6.0
#: Largest mean level over [1.5, 2] × the peak frequency, against the peak's baseline, that a
#: base-excited mount leaves [dB]: its transmissibility falls as 1/(r² − 1) above the
#: resonance (−2 dB at r = 1.5, −9.5 dB at r = 2 for small ζ); a void or stiffness change
#: that lifts a band has no dip above it.
TRANSFER_DIP_DB = -3.0
#: The fitted frequency and the transfer peak agree within this share [-] (the peak is read on
#: a ~5 Hz Welch grid, 3-bin smoothed; a mount's ±ζ half-power width is wider).
TRANSFER_AGREE = 0.1


def resonance_search_band(bands):
    """[lo, hi] of a resonance's frequency [Hz] for the compared ``bands`` (the fit's bounds and
    the transfer evidence's search band)."""
    f_lo, f_hi = bands[0][0], bands[1][-1]
    # searched a third of an octave inside the compared band (a peak at its edge is a
    # level) and above RESONANCE_MIN_HZ: below it the track's own modes, which the model
    # has, and the stiffness and damping causes act (component resonances — fastening,
    # baseplate, sensor mount — lie above; world 1's low bands drew the fit to 42 Hz)
    r_lo = max(f_lo * 2 ** (1 / 3), RESONANCE_MIN_HZ)
    return r_lo, max(f_hi * 2 ** (-1 / 3), 1.5 * r_lo)


def _resonance(z, loc):
    fr, ze, g = math.exp(z[0]), math.exp(z[1]), float(z[2])
    return (fr, ze, g) if loc is None else (fr, ze, g, loc)


class UnmodelledResonance(Cause):
    name = "unmodelled_resonance"
    impact = False
    bias_dominated = ()
    uses = ("the sleeper/rail transfer against the model's (H1 with coherence, and the log-ratio of the two "
            "channels' band levels): a narrow peak fixed in frequency at both speeds on one channel, then a dip; "
            "one channel: band levels after the roughness fit")
    # world 2 tuning, round 0 (benchmarks/calibrate_claims.py --agreement): on data without a
    # resonance both fits land at one frequency, 430-457 Hz (t-none-0 450.8/456.8 Hz at a
    # 7.4 % gain, t-layer_damping-0 430.5/439.2 Hz): a feature of the nominal model's chain
    # that agrees with itself, as the factors' bias does; no present case was tested. (Measured
    # before the transfer evidence of the one-channel mount; its claim now also needs the
    # transfer peak on the fitted channel.)
    agreement_claims = False
    agreement_note = ("not claimed on agreement: on nominal world-2 track both fits find one "
                      "frequency, 430-457 Hz (t-none-0: 450.8 and 456.8 Hz), a model-form feature "
                      "agreeing with itself; benchmarks/calibrate_claims.py")

    def evidence(self, obs) -> dict:
        peaks, moving = obs.peaks, obs.moving
        f_peaks = [pk[0] for pk in peaks]
        same_f = len(peaks) > 1 and abs(f_peaks[0] - f_peaks[1]) / np.mean(f_peaks) < 0.05
        out = {"peak_frequency_hz": f_peaks, "peak_excess_db": [pk[1] for pk in peaks],
               "same_frequency_at_both_speeds": bool(same_f and moving),
               "score": float(np.mean([pk[1] for pk in peaks])) / 10 * (1.0 if (same_f or not moving) else 0.3)}
        tr = getattr(obs, "transfer", None)
        if tr is not None and tr.get("frequency_hz") is not None:
            # the transfer does not depend on the roughness: where there is one, it decides
            out.update({"transfer_channel": tr["channel"], "transfer_frequency_hz": tr["frequency_hz"],
                        "transfer_excess_db": tr["excess_db"],
                        "transfer_excess_db_per_passage": tr["excess_db_per_passage"],
                        "transfer_dip_above_db": tr["dip_above_db"],
                        "score": max(tr["excess_db"], 0.0) / 10})
        return out

    def fit(self, ctx: Ctx, base: Extension, ev: dict) -> Fit:
        E = ev["unmodelled_resonance"]
        r_lo, r_hi = resonance_search_band(ctx.recs[0].bands)
        lo = np.array([math.log(r_lo), math.log(0.005), -0.95])
        hi = np.array([math.log(r_hi), math.log(0.5), 5.0])
        if E.get("transfer_channel") is not None and channel_pair(ctx.recs) is not None:
            # on the named channel, from the transfer's peak, on the channel ratio (a mount is a
            # base-excited SDOF: g = 1; g = 0.3 for a resonance partly in the track)
            loc, kind = E["transfer_channel"], "transfer"
            starts = [(E["transfer_frequency_hz"], g0) for g0 in (1.0, 0.3)]
        else:
            loc, kind = None, ("time" if self.metric == "impact" else self.metric)
            J = lambda e: misfit(ctx, base.merged(e), kind)  # noqa: E731
            grid = [(J(Extension(resonance=(f0, 0.05, g0))), f0, g0)
                    for f0 in np.geomspace(r_lo, r_hi, 16) for g0 in (0.3, 1.0)]
            starts = [(f0, g0) for _, f0, g0 in sorted(grid)[:3]] + [(f0, 0.3) for f0 in E["peak_frequency_hz"] if r_lo <= f0 <= r_hi]
        fun = lambda z: misfit_vectors(ctx, base.merged(Extension(resonance=_resonance(z, loc))), kind)  # noqa: E731
        best = None
        for f0, g0 in starts:
            x0 = inside([math.log(f0), math.log(0.05), g0], lo, hi)
            r = optimize.least_squares(fun, x0, bounds=(lo, hi), max_nfev=60, diff_step=1e-3)
            if best is None or r.cost < best.cost:
                best = r
        fr, ze, g = math.exp(best.x[0]), math.exp(best.x[1]), float(best.x[2])
        return Fit(self.name, Extension(resonance=_resonance(best.x, loc)),
                   {"frequency_hz": fr, "damping_ratio": ze, "gain": g, "peak_amplification": abs(1 + g / (2j * ze))},
                   channel=loc)

    def significant(self, fit: Fit, opt, ev: dict | None = None, bands=None, ctx: Ctx | None = None) -> tuple[bool, str]:
        P = fit.parameters
        # a peak at the edge of the compared band is indistinguishable from a level or a
        # slope there: its frequency must lie a third of an octave inside the band
        f_lo, f_hi = (bands[0][0], bands[1][-1]) if bands is not None else (0.0, math.inf)
        ok = max(f_lo * 2 ** (1 / 3), RESONANCE_MIN_HZ) * 0.999 < P["frequency_hz"] < f_hi * 2 ** (-1 / 3) * 1.001
        passes = P["peak_amplification"] > 2.0 and P["damping_ratio"] < 0.1 and ok
        rule = "a peak inside the band (1/3 octave from its edges): amplification above 2 (6 dB) and damping ratio below 0.1"
        E = (ev or {}).get("unmodelled_resonance", {})
        if fit.channel is not None and E.get("transfer_channel") is not None:
            # the channel ratio must show it: a peak at the fitted frequency on the fitted
            # channel, standing TRANSFER_PEAK_DB over its baseline at every speed, and the
            # base-excited dip above it where the band reaches 1.5 × the frequency
            dips = [d for d in E.get("transfer_dip_above_db") or [] if d is not None]
            passes = bool(passes and E["transfer_channel"] == fit.channel
                          and abs(E["transfer_frequency_hz"] / P["frequency_hz"] - 1) < TRANSFER_AGREE
                          and E["transfer_excess_db"] >= TRANSFER_PEAK_DB
                          and all(d <= TRANSFER_DIP_DB for d in dips))
            rule += (f"; on the {fit.channel} channel: the sleeper/rail transfer peaks there (within "
                     f"{TRANSFER_AGREE:.0%}) {TRANSFER_PEAK_DB:.0f} dB over its baseline at every speed, "
                     f"with a dip of {-TRANSFER_DIP_DB:.0f} dB or more above it")
        return passes, rule

    def agree(self, a: Fit, b: Fit, res: Resolution | None = None) -> tuple[bool, str]:
        """The same frequency within half a 1/6-octave band (HALF_BAND: the fit places a peak
        by the levels of the bands it straddles)."""
        fa, fb = a.parameters["frequency_hz"], b.parameters["frequency_hz"]
        r = max(fa / fb, fb / fa)
        return r <= HALF_BAND, (f"frequencies {fa:.1f} and {fb:.1f} Hz, ratio {r:.3f} "
                                f"({'<=' if r <= HALF_BAND else '>'} {HALF_BAND:.3f}, half a 1/6-octave band)")

    def search_bounds(self, fit: Fit, ctx: Ctx) -> dict[str, SearchBound]:
        """The frequency over resonance_search_band (searched in log), at half a 1/6-octave
        band (HALF_BAND, the resolution of :meth:`agree`)."""
        lo, hi = resonance_search_band(ctx.recs[0].bands)
        return {"frequency_hz": SearchBound(lo, hi, HALF_BAND, True, "half a 1/6-octave band (HALF_BAND)")}

    def param_space(self, fit: Fit, ctx: Ctx, base: Extension):
        P = fit.parameters
        loc = fit.channel
        def rep(z):
            ze, g = math.exp(z[1]), z[2]
            return {"frequency_hz": math.exp(z[0]), "damping_ratio": ze, "gain": g,
                    "peak_amplification": abs(1 + g / (2j * ze))}
        kind = "transfer" if loc is not None and channel_pair(ctx.recs) is not None else "spectrum"
        return (np.array([math.log(P["frequency_hz"]), math.log(P["damping_ratio"]), P["gain"]]),
                lambda z: Extension(resonance=_resonance(z, loc)),
                [0.005, 0.05, 0.02], kind, rep)

    def scenario_changes(self, nominal, P: dict, channel: str | None = None) -> tuple[dict, list[str]]:
        where = f" on the {channel} channel's sensor (mount)" if channel else ""
        return {}, [f"unmodelled resonance{where} f = {P['frequency_hz']:.1f} Hz, zeta = {P['damping_ratio']:.3f}, gain = {P['gain']:.3f}"]


CAUSE = UnmodelledResonance()
