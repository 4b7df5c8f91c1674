"""The verdict: does the model (nominal or extended) explain the measurement, and if not, why not.

Three physical tests (:func:`assess`): the band-level residual after the roughness fit, the
plausibility of the roughness the fit needs, and events (energy the model has no account of).
Thresholds and their reasons: docs/diagnosis.md "Verdict".
"""
from __future__ import annotations

import math

import numpy as np
from scipy import signal

from solvers.diagnosis.context import MAX_IMPLAUSIBLE_SHARE, expected_power, fit_roughness, plausible_roughness_db


#: Verdict thresholds (docs/diagnosis.md "Verdict"). An event is a 50 ms window whose
#: measured power exceeds the model's expected power (deterministic part + the fitted random
#: roughness's expectation) by EVENT_DB: with ~100 degrees of freedom in a 50 ms window of a
#: ~1 kHz band, a chance excess of 10 dB has probability far below 1e-6 per window.
EVENT_DB = 10.0
MAX_EVENTS = 2                 # more unexplained events than this → "unexplained"
MAX_SPECTRUM_RMS_DB = 5.0      # band-level residual of the final model
MAX_OUTLIER_SHARE = 0.2        # share of bands with |residual| > OUTLIER_DB
OUTLIER_DB = 6.0


def assess(ctxs, exts, labels=None) -> dict:
    """Does the model (``exts``, one per data set) explain the measurement? Why not?

    Three tests, each physical, none a tuned score: (1) the band-level residual after the
    roughness fit (RMS and share of outlying bands); (2) the roughness the fit needs, against
    the plausible range (:func:`plausible_roughness_db`): a model that needs an implausible
    rail to reproduce the levels lacks a mechanism; (3) events: windows whose measured power
    exceeds the expected power by EVENT_DB (energy the model has no account of, as opposed to
    a misfit of something it predicts). Returns the per-data-set figures, the reasons, and
    ``unexplained``.
    """
    per, reasons = [], []
    for i, (ctx, ext) in enumerate(zip(ctxs, exts)):
        lab = labels[i] if labels else ctx.label
        rf = fit_roughness(ctx, ext)
        d = np.concatenate(rf["resid"])[~rf["left_out"]]
        # trimmed RMS (the 10 % largest |residuals| left out): a few odd bands are the
        # outlier test's business, a broad misfit this one's
        dd = np.sort(np.abs(d))[:max(1, int(math.ceil(0.9 * d.size)))] if d.size else d
        rms = float(np.sqrt(np.mean(dd * dd))) if d.size else 0.0
        out_share = float(np.mean(np.abs(d) > OUTLIER_DB)) if d.size else 0.0
        v = ext.speed if ext.speed is not None else ctx.speed
        # roughness level per 1/6-octave band [dB re 1 µm] → 1/3-octave equivalent (+3 dB)
        lev, lam_all = [], []
        for r, S in zip(ctx.recs, rf["S_band"]):
            kap = np.sqrt(r.bands[0] * r.bands[1]) / v
            wgt = r.rand_weight(kap)
            m = wgt > 0.5
            dk = (r.bands[1] - r.bands[0]) / v
            lev.append((10 * np.log10(S * dk / 1e-12) + 10 * math.log10(2))[m])
            lam_all.append(1 / kap[m])
        lev = np.concatenate(lev) if lev else np.zeros(0)
        lam = np.concatenate(lam_all) if lam_all else np.zeros(0)
        if lev.size:
            lo, hi = plausible_roughness_db(lam)
            implaus = float(np.mean((lev < lo) | (lev > hi)))
            too_high = float(np.mean(lev > hi))
        else:
            implaus = too_high = 0.0
        events = []
        for r, (pm, pe) in zip(ctx.recs, expected_power(ctx, ext, rf)):
            # the record's first and last 0.15 s are left out: the model's irregularity is
            # tapered in over 50 ms there and the zero-phase filters ring at the ends
            e0 = int(0.15 * r.fs)
            sl = slice(max(ctx.i0, e0), min(ctx.i1, r.fw.pa.n - e0))
            if sl.stop <= sl.start:
                continue
            ex = 10 * np.log10((pm[sl] + 1e-30) / (pe[sl] + 1e-30))
            hot = ex > EVENT_DB
            # one event per contiguous excess; its time and size
            lab_ev, nev = _runs(hot, gap=int(0.05 * r.fs))
            t0 = r.fw.pa.t0 + sl.start / r.fs
            for j in range(nev):
                idx = np.flatnonzero(lab_ev == j + 1)
                k = idx[np.argmax(ex[idx])]
                events.append({"channel_location": r.fw.pa.location, "t_s": float(t0 + k / r.fs),
                               "excess_db": float(ex[k]), "duration_s": float(idx.size / r.fs)})
        fig = {"data": lab, "spectrum_rms_db": rms, "outlier_band_share": out_share,
               "roughness_level_db": lev.tolist(), "roughness_wavelength_m": lam.tolist(),
               "implausible_roughness_share": implaus, "roughness_too_high_share": too_high,
               "events": events, "n_events": len(events)}
        per.append(fig)
        if rms > MAX_SPECTRUM_RMS_DB:
            reasons.append(f"{lab}: the band levels differ by {rms:.1f} dB RMS (10 % trimmed) after the roughness fit (limit {MAX_SPECTRUM_RMS_DB:g} dB)")
        if out_share > MAX_OUTLIER_SHARE:
            reasons.append(f"{lab}: {out_share:.0%} of the bands are more than {OUTLIER_DB:g} dB off (limit {MAX_OUTLIER_SHARE:.0%})")
        if implaus > MAX_IMPLAUSIBLE_SHARE:
            what = "far rougher" if too_high >= implaus / 2 else "far smoother"
            reasons.append(f"{lab}: to match the levels the model needs a rail {what} than any plausible rail in {implaus:.0%} of the bands: the model lacks the mechanism that makes this vibration")
        if len(events) > MAX_EVENTS:
            ts = ", ".join(f"{e['t_s']:.2f} s" for e in events[:6])
            reasons.append(f"{lab}: {len(events)} events the model has no energy for (> {EVENT_DB:g} dB above its expected level; at {ts}{' …' if len(events) > 6 else ''})")
    return {"per_data_set": per, "reasons": reasons, "unexplained": bool(reasons),
            "n_events": int(sum(p["n_events"] for p in per)),
            "note": (f"events: 50 ms windows with measured power > {EVENT_DB:g} dB above the model's expected power "
                     "(deterministic response + the fitted random roughness's expectation)")}


def _runs(mask, gap: int = 0):
    """Label contiguous True runs of a boolean array (1..n) and return (labels, n); runs
    separated by fewer than ``gap`` False samples are one run (one event that dips)."""
    from scipy import ndimage
    m = np.asarray(mask, bool)
    if gap > 0 and m.any():
        m = ndimage.binary_closing(m, structure=np.ones(gap, bool)) | m
    lab, n = ndimage.label(m)
    return lab, int(n)


def unexplained_residual(ctxs, ext, fs_note="") -> dict:
    """Kept name of :func:`assess` for the result's ``unexplained_residual`` entry."""
    exts = ext if isinstance(ext, (list, tuple)) else [ext] * len(ctxs)
    return assess(ctxs, exts)


#: Clipping (saturation of the recording chain): the record's largest magnitude is held at
#: CLIP_MIN_SAMPLES or more separate times (runs of samples at that value, apart from each
#: other), stands at least CLIP_MIN_STEPS quantisation steps above zero, and piles up: more
#: samples sit at it than in the CLIP_BELOW_STEPS steps just below it. A natural peak is
#: reached once, and on its way up the signal spends more samples just below the top than at it
#: (a smooth peak written with few digits gives one run of equal values, with as many just
#: below); a chain at full scale holds the same value every time the signal exceeds it and
#: passes quickly through the values below. The step is the smallest gap between distinct
#: magnitudes, so a coarse record whose small peak repeats by quantisation alone (a 16-bit
#: channel at 50 LSB) is not "clipped".
CLIP_MIN_SAMPLES = 3
CLIP_MIN_STEPS = 1000
CLIP_BELOW_STEPS = 10


def clipping(x) -> dict | None:
    """{'full_scale', 'samples', 'runs', 'steps'} when the record ``x`` clips (see CLIP_*), else None."""
    a = np.abs(np.asarray(x, float))
    m = float(a.max()) if a.size else 0.0
    if not m > 0:
        return None
    at = np.abs(a - m) <= 1e-9 * m
    n = int(np.count_nonzero(at))
    runs = int(np.count_nonzero(at[1:] & ~at[:-1]) + int(at[0]))
    if runs < CLIP_MIN_SAMPLES:
        return None
    u = np.unique(a)
    gaps = np.diff(u)
    gaps = gaps[gaps > 1e-12 * m]
    q = float(gaps.min()) if gaps.size else m
    steps = m / q
    below = int(np.count_nonzero((a < m - 1e-9 * m) & (a >= m - CLIP_BELOW_STEPS * q)))
    if steps < CLIP_MIN_STEPS or n <= below:
        return None
    return {"full_scale": m, "samples": n, "runs": runs, "steps": steps}


def clipping_reasons(passages) -> list[str]:
    """Reasons for the verdict from clipped input records (``MeasuredPassage`` list): a clipped
    channel is not what its sensor saw, so no model explains it."""
    out = []
    for i, mp in enumerate(passages):
        for r in mp.records:
            c = clipping(r.data)
            if c:
                out.append(f"passages[{i}] channel {r.channel!r}: {c['samples']} samples at the full-scale value "
                           f"±{c['full_scale']:.4g} {r.unit}: the recording chain clips (saturates), the record "
                           "is not what the sensor saw")
    return out


#: Baseline wander (a drifting zero of the recording chain: thermal transients, a cable's
#: triboelectric charge, an amplifier recovering from overload). Below WANDER_FC_HZ (and below a
#: quarter of options.f_min) a track has no dynamics of its own: its lowest resonances lie above
#: 30 Hz, and what a passing train leaves there is the quasi-static deflection of the rail and
#: sleeper, whose acceleration is of order w·(2π f)² (1 mm at 2 Hz: 0.16 m/s²). On the
#: records this was checked on (world 1, the README example, world-2 tuning cases without
#: drift) that content is 0.1–9 % of the in-band RMS (t-drift-0: 1.7 and 2.1). A channel
#: whose content there, after the mean and a straight line are removed (a DC-coupled sensor's gravity, a linear thermal
#: zero shift: both harmless to the band analysis), exceeds WANDER_RATIO of its in-band RMS
#: carries a signal that is not the track's; the verdict says so (docs/diagnosis.md "Verdict").
WANDER_FC_HZ = 5.0
WANDER_RATIO = 0.3


def baseline_wander(x, fs: float, f_min: float, f_max: float) -> dict | None:
    """{'ratio', 'fc_hz', 'low_rms', 'band_rms'} when ``x`` (sampled at ``fs``) wanders (see
    WANDER_*), else None; None also when the record is too short to tell (< 2 periods of fc)."""
    fc = min(WANDER_FC_HZ, f_min / 4.0)
    a = np.asarray(x, float)
    if a.size / fs < 2.0 / fc or a.size < 64:
        return None
    a = signal.detrend(a, type="linear")
    lo = signal.sosfiltfilt(signal.butter(4, fc, "lowpass", fs=fs, output="sos"), a)
    hi = min(f_max, 0.45 * fs)
    if not hi > f_min:
        return None
    bp = signal.sosfiltfilt(signal.butter(4, [f_min, hi], "bandpass", fs=fs, output="sos"), a)
    low_rms, band_rms = float(np.sqrt(np.mean(lo * lo))), float(np.sqrt(np.mean(bp * bp)))
    if not band_rms > 0:
        return None
    r = low_rms / band_rms
    return {"ratio": r, "fc_hz": fc, "low_rms": low_rms, "band_rms": band_rms} if r > WANDER_RATIO else None


def wander_reasons(passages, f_min: float, f_max: float) -> list[str]:
    """Reasons for the verdict from input records whose baseline wanders (:func:`baseline_wander`)."""
    out = []
    for i, mp in enumerate(passages):
        for r in mp.records:
            w = baseline_wander(r.data, r.fs, f_min, f_max)
            if w:
                out.append(f"passages[{i}] channel {r.channel!r}: the baseline wanders: below {w['fc_hz']:g} Hz "
                           f"the record holds {w['low_rms']:.3g} {r.unit} RMS, {w['ratio']:.2f} times its "
                           f"{f_min:g}–{f_max:g} Hz content (on records without drift it measured 0.1–9 % of that content): "
                           "the recording chain's zero drifts, so the record is not only what the sensor saw")
    return out
