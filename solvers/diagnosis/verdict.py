"""The verdict: does the model (nominal or extended) explain the measurement, and if not, why not.

Three physical tests (:func:`assess`): the band-level residual after the roughness fit, the
plausibility of the roughness the fit needs, and events (energy the model has no account of);
and the sensor-side tests (:func:`sensor_side`: bursts one sensor recorded and the other at the
same sleeper did not, a rail channel's one-sided response), whose reasons name no catalogue cause.
Thresholds and their reasons: docs/diagnosis.md "Verdict", docs/diagnosis_world2.md "Sensor-side events".
"""
from __future__ import annotations

import math

import numpy as np
from scipy import ndimage, signal
from scipy.signal import sosfiltfilt

from solvers.diagnosis.context import (
    IMPACT_HP_HZ,
    MAX_IMPLAUSIBLE_SHARE,
    Ctx,
    expected_power,
    fit_roughness,
    high_passed_model,
    plausible_roughness_db,
)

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
    side, side_reasons = sensor_side(ctxs, exts)
    reasons += side_reasons
    return {"per_data_set": per, "reasons": reasons, "unexplained": bool(reasons),
            "n_events": int(sum(p["n_events"] for p in per)),
            "sensor_side": side, "sensor_artefacts": side_reasons,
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


#: Sensor-side events (issue 10, "never mislabel"): what one sensor recorded and the track did not
#: make. The two sensors of a section (the sleeper's end and the rail foot above it) both see
#: every event of the track — a wheel's impact at a flat or a joint, a wheel passing, the rail's
#: ringing — through the track's transfer between them, which is linear and changes only as the
#: wheels move; a mount resonance or a chain's hidden low-pass (catalogue causes, which keep their
#: names) is a fixed linear filter on its channel and changes that transfer by the same factor at
#: all times. A rattling cable or connector, or a sensor chattering on a loose seat, makes short
#: bursts on its own channel only. A *one-channel burst* is a local peak (≥ 30 ms apart) of a
#: channel's BURST_WINDOW_S power above IMPACT_HP_HZ that
#:   (a) exceeds the final model's expected power there (deterministic response + the fitted
#:       random roughness's expectation + the record's quiet floor, as context.impulses) by
#:       BURST_EXCESS_DB — energy the model has no account of; a 4 ms window of a > 150 Hz band
#:       has ~7 degrees of freedom or more: a 10 dB chance excess has a probability far below
#:       1e-6 per window (context.IMPULSE_DB: 8 dB ~ 1e-6); and
#:   (b) stands BURST_CHANNEL_DB above the running median (over BURST_BASELINE_S) of that
#:       channel's power over the other channel's: the other sensor, at the same sleeper, did not
#:       see it. 10 dB: on the 31 single-cause and control tuning cases (t-, nominal model),
#:       3 bursts at most per case passed (a) and (b) with no axle within BURST_QUIET_M
#:       (t-unmodelled_resonance-2; t-wheel_flat-0, a 5.8 m/s passage aligned without detector, 2);
#:       on t-rattle-0's rail channel 13 (docs/diagnosis_world2.md "Sensor-side events").
#: Counted where no axle is within BURST_QUIET_M of the sensor: the track's transfer between the
#: two sensors changes as a wheel crosses the instrumented sleeper, within a sleeper spacing / v,
#: faster than the ratio's median follows (at the axles the sleeper channel alone rose > 10 dB
#: on controls: the surrogate's support is smeared, the world's discrete), and without a wheel
#: detector the axle times come from an envelope alignment that missed by ~2 m on
#: y-unmodelled_resonance-0 (8.7 m/s). 3 m: 4.6 sleeper spacings. 2 m had been chosen on the
#: tuning set (the same counts there); on the seen sets it let y-unmodelled_resonance-0's
#: misaligned at-axle bursts through (5 on the nominal model, 4 with its resonance), 3 m none.
#: More than MAX_SENSOR_BURSTS over the data (all passages) → "unexplained", named as a sensor-side
#: event; no catalogue cause is ranked above it (api.verdict_of). 4: above the tuning set's
#: largest count without a rattle (3), below its rattle's (13).
BURST_WINDOW_S = 0.004
BURST_EXCESS_DB = 10.0
BURST_CHANNEL_DB = 10.0
BURST_BASELINE_S = 0.25
BURST_QUIET_M = 3.0
MAX_SENSOR_BURSTS = 4


#: A loose mount (a magnet or clip that lost its grip; issue 10): the sensor follows the rail only
#: while the rail's downward acceleration stays below what the hold and gravity give it; beyond,
#: the sensor flies free (it reads the hold's constant deceleration, not the rail) and strikes
#: its seat upward when it lands. Its record's downward peaks are capped and its upward peaks are
#: landings: the largest upward peaks exceed the largest downward ones. A linear track's rail
#: response to a passing train (random roughness, a passing wheel) has peaks of either sign alike,
#: and the catalogue's impacts (a flat, a joint) push the rail down: their largest peaks are
#: downward (t-rail_joint-1: 0.39 and 0.46). The figure: the mean of the UPDOWN_PEAKS largest
#: upward peaks (≥ 10 ms apart) of the band-passed record over that of its downward ones, its
#: geometric mean over the passages (a mount's looseness lasts; one passage's five peaks are a
#: random extreme: on cases without a loose mount one passage's ratio ranged 0.39–1.45, the
#: mean 0.42–1.37). Above MAX_UPDOWN_RATIO on a rail channel → "unexplained", a sensor-side
#: event. 1.4 was set on the tuning set (t-, 31 single-cause and control cases, one passage's
#: ratio 0.39–1.26; t-loose_sensor-0: 1.07 and 1.47) for "any passage"; on the seen sets that
#: rule called y-combined-0 (a joint behind a 120–400 Hz low-pass: 1.30 and 1.45) unexplained,
#: so the mean over passages is taken (docs/diagnosis_world2.md "Sensor-side events"; alone it
#: misses t-loose_sensor-0, 1.25, and y-loose_sensor-0, 1.13: the landings rule below finds both).
#: Only on the rail: a voided sleeper slaps its ballast upward the same way (the sleeper channel's
#: ratio reached 1.64 on t-hanging_sleeper-1 and 1.77 on t-combined-1), so on a sleeper channel
#: the ratio is no sensor-side evidence. Sign: as the input states it (``--sign``); a channel given
#: with the wrong sign turns a joint's downward impacts into upward ones.
#: Or, in one passage, a ratio above MAX_UPDOWN_RATIO with at least LOOSE_MIN_LANDINGS one-channel
#: bursts on the rail channel within BURST_QUIET_M of an axle: the landings, rail-only impacts
#: at the loudest moments (a looseness that lets go in one passage only, its hold above the
#: other's peaks). 3: on the tuning set's cases without a loose mount a passage held at most 1
#: such burst on its rail channel, t-loose_sensor-0 4 and 3; on the seen sets at most 2
#: (y-unmodelled_resonance-0, ratio 1.06).
UPDOWN_PEAKS = 5
MAX_UPDOWN_RATIO = 1.4
LOOSE_MIN_LANDINGS = 3


def up_down_ratio(x, fs: float) -> float | None:
    """Mean of the UPDOWN_PEAKS largest upward peaks (≥ 10 ms apart) of ``x`` over that of its
    downward ones; None when either side has fewer peaks."""
    x = np.asarray(x, float)
    d = max(int(0.01 * fs), 1)
    up, _ = signal.find_peaks(x, distance=d)
    dn, _ = signal.find_peaks(-x, distance=d)
    if up.size < UPDOWN_PEAKS or dn.size < UPDOWN_PEAKS:
        return None
    hi = float(np.mean(np.sort(x[up])[::-1][:UPDOWN_PEAKS]))
    lo = float(np.mean(np.sort(-x[dn])[::-1][:UPDOWN_PEAKS]))
    return hi / lo if lo > 0 else None


def loose_mount(ud: list[tuple[str, float]], landings: dict) -> str:
    """The loose-mount reason ("" when none holds) from the rail channel's up/down ratio per data
    set ``ud`` [(label, ratio)] and its rail-only bursts at the axles per data set ``landings``
    {label: count}: the geometric mean of the ratios above MAX_UPDOWN_RATIO, or one data set's
    ratio above it with at least LOOSE_MIN_LANDINGS landings."""
    if not ud:
        return ""
    gm = math.exp(float(np.mean([math.log(q) for _, q in ud])))
    one = [(lab, q, landings.get(lab, 0)) for lab, q in ud if q > MAX_UPDOWN_RATIO and landings.get(lab, 0) >= LOOSE_MIN_LANDINGS]
    if not (gm > MAX_UPDOWN_RATIO or one):
        return ""
    why = (f"{gm:.2f} times its largest downward ones (geometric mean over the passages: "
           + ", ".join(f"{lab} {q:.2f}" for lab, q in ud) + f"; limit {MAX_UPDOWN_RATIO:g})") if gm > MAX_UPDOWN_RATIO else (
        "; ".join(f"{q:.2f} times its largest downward ones in {lab}, with {n} rail-only bursts at the axles there "
                  f"(limits {MAX_UPDOWN_RATIO:g} and {LOOSE_MIN_LANDINGS})" for lab, q, n in one))
    return (f"the rail channel's response is one-sided: its {UPDOWN_PEAKS} largest upward peaks are {why} "
            "— a linear track's are alike, a flat's or a joint's impacts are downward: the downward peaks are capped "
            "and the upward ones are landings, a sensor that lets go of the rail (a loose mount), not the track")


def _hp_powers(ctx: Ctx, ext) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per record of ``ctx`` (whole records): (measured, expected) power above IMPACT_HP_HZ over
    BURST_WINDOW_S windows; the expectation as :func:`solvers.diagnosis.context.impulses` forms
    it (deterministic² + the random roughness's expectation over 5 windows + the quiet floor:
    the IMPULSE_FLOOR_PCT percentile of the measured power)."""
    from solvers.diagnosis.context import IMPULSE_FLOOR_PCT
    r0 = ctx.recs[0]
    full = Ctx(ctx.recs, 0, r0.fw.pa.n, ctx.speed, ctx.t_first, ctx.label)
    rf = fit_roughness(full, ext)
    v = ext.speed if ext.speed is not None else ctx.speed
    out = []
    for r in ctx.recs:
        fs = r.fs
        n = max(int(BURST_WINDOW_S * fs), 1)
        box = np.ones(n) / n
        hp, det, rnd = high_passed_model(r, ext, rf, v)
        mhp = sosfiltfilt(hp, r.meas_bp)
        pm = np.convolve(mhp ** 2, box, mode="same")
        edge = int(0.1 * fs)
        pq = np.convolve(mhp ** 2, np.ones(5 * n) / (5 * n), mode="same")[edge:pm.size - edge]
        floor = float(np.percentile(pq, IMPULSE_FLOOR_PCT)) if pq.size else 0.0
        pe = np.convolve(det * det, box, mode="same") + np.convolve(rnd, np.ones(5 * n) / (5 * n), mode="same") + floor
        out.append((pm, pe))
    return out


def one_channel_bursts(ctx: Ctx, ext) -> list[dict]:
    """One-channel bursts (see BURST_*) of the records of ``ctx`` over their whole length, against
    the model ``ext``: per burst the channel, time, its excess over the model, over the other
    channel, and the distance of the nearest axle from the sensor. Empty when ``ctx`` has not one
    sleeper and one rail record at one rate."""
    locs = [r.fw.pa.location for r in ctx.recs]
    if len(ctx.recs) < 2 or "sleeper" not in locs or "rail" not in locs:
        return []
    i, j = locs.index("sleeper"), locs.index("rail")
    ri, rj = ctx.recs[i], ctx.recs[j]
    if ri.fs != rj.fs or ri.fw.pa.n != rj.fw.pa.n:
        return []
    P = _hp_powers(ctx, ext)
    fs, n = ri.fs, ri.fw.pa.n
    v = ext.speed if ext.speed is not None else ctx.speed
    t = ri.fw.pa.t0 + np.arange(n) / fs
    axles = np.asarray(ri.fw.p.axles, float)
    # distance of the nearest axle from the sensor [m] (the first axle passes it at t_first)
    dmin = np.min(np.abs(v * (t[:, None] - ctx.t_first) - axles[None, :]), axis=1) if axles.size else np.full(n, np.inf)
    return bursts_of({"sleeper": P[i], "rail": P[j]}, t, dmin, fs)


def bursts_of(powers: dict, t, dmin, fs: float) -> list[dict]:
    """One-channel bursts (BURST_*) from two channels' (measured, expected) BURST_WINDOW_S power
    series ``powers`` {location: (pm, pe)} on the sample times ``t`` [s], with ``dmin`` the
    nearest axle's distance from the sensor [m] per sample: the detection of
    :func:`one_channel_bursts`, apart from the model."""
    (la, (pa_, ea_)), (lb, (pb_, eb_)) = list(powers.items())[:2]
    n = np.asarray(pa_).size
    edge = int(0.1 * fs)
    out = []
    for loc, (pa, ea), (pb, eb) in ((la, (pa_, ea_), (pb_, eb_)), (lb, (pb_, eb_), (pa_, ea_))):
        pa, ea, pb, eb = (np.asarray(q, float) for q in (pa, ea, pb, eb))
        ratio = 10 * np.log10((pa + 1e-30) / (pb + 1e-30))
        over = ratio - ndimage.median_filter(ratio, size=max(int(BURST_BASELINE_S * fs), 1), mode="nearest")
        ex = 10 * np.log10((pa + 1e-30) / (ea + 1e-30))
        z = ex.copy()
        z[:edge] = -np.inf
        z[max(n - edge, 0):] = -np.inf
        pk, _ = signal.find_peaks(z, distance=max(int(0.03 * fs), 1))
        for k in pk[(ex[pk] > BURST_EXCESS_DB) & (over[pk] > BURST_CHANNEL_DB)]:
            out.append({"channel_location": loc, "t_s": float(t[k]), "excess_db": float(ex[k]),
                        "over_other_channel_db": float(over[k]), "other_excess_db": float(10 * np.log10((pb[k] + 1e-30) / (eb[k] + 1e-30))),
                        "nearest_axle_m": float(dmin[k])})
    return out


def sensor_side(ctxs, exts) -> tuple[list[dict], list[str]]:
    """(per data set: its one-channel bursts, the reasons): the sensor-side tests (BURST_*) over
    the records of ``ctxs`` (each record once: a single passage split in two is one record)
    against the final models ``exts``."""
    seen, figs, quiet = set(), [], []
    for ctx, ext in zip(ctxs, exts):
        if id(ctx.recs) in seen:
            continue
        seen.add(id(ctx.recs))
        bursts = one_channel_bursts(ctx, ext)
        ud = {r.fw.pa.location: up_down_ratio(r.meas_bp, r.fs) for r in ctx.recs}
        figs.append({"data": ctx.label, "bursts": bursts, "up_down_ratio": ud})
        quiet += [dict(b, data=ctx.label) for b in bursts if b["nearest_axle_m"] > BURST_QUIET_M]
    reasons = []
    ud = [(f["data"], f["up_down_ratio"]["rail"]) for f in figs if f["up_down_ratio"].get("rail")]
    landings = {f["data"]: sum(1 for b in f["bursts"] if b["channel_location"] == "rail" and b["nearest_axle_m"] <= BURST_QUIET_M)
                for f in figs}
    for f in figs:
        f["rail_landings"] = landings[f["data"]]
    why = loose_mount(ud, landings)
    if why:
        reasons.append(why)
    # one-channel bursts away from the axles (BURST_*): this reason was lost in 7ac6513 (the
    # loose-mount rule replaced the block that held both), so no rattle made the verdict
    # unexplained any more (z-rattle-0: 14 such bursts on its sleeper channel at round 0, reported
    # hanging_sleeper; docs/diagnosis_world2.md, helper i12j)
    if len(quiet) > MAX_SENSOR_BURSTS:
        by = {}
        for b in quiet:
            by.setdefault(b["channel_location"], []).append(b)
        for loc, bs in sorted(by.items(), key=lambda kv: -len(kv[1])):
            ts = ", ".join(f"{b['data']} {b['t_s']:.2f} s" for b in bs[:5])
            reasons.append(
                f"the {loc} channel holds {len(bs)} short bursts (of {len(quiet)} over the data; limit {MAX_SENSOR_BURSTS}) "
                f"with no axle within {BURST_QUIET_M:g} m of the sensor, each > {BURST_EXCESS_DB:g} dB above the model's "
                f"expected power above {IMPACT_HP_HZ:g} Hz and > {BURST_CHANNEL_DB:g} dB above the other channel's usual "
                f"share (at {ts}{' …' if len(bs) > 5 else ''}): the other sensor at the same sleeper did not see them, so "
                "the track did not make them — a sensor-side event (a rattling cable or connector, a loose mount)")
    return figs, reasons
