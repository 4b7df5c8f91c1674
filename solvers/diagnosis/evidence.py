"""Evidence: what the residual of the model under test shows, per cause of the catalogue.

:func:`observe` computes what several causes read (the residual impulses and their travel,
the measured/model spectra of every passage, their peaks, the track-resonance peaks, the
sleeper/rail transfer against the model's);
:func:`evidence` hands those to every cause's :meth:`~solvers.diagnosis.causes.base.Cause.evidence`
and returns the numbers per cause with the arrays the result shows.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import signal

from solvers.diagnosis.causes import REGISTRY
from solvers.diagnosis.causes.unmodelled_resonance import resonance_search_band
from solvers.diagnosis.context import (TRANSFER_DF_HZ, TRANSFER_MIN_COHERENCE, Ctx, channel_pair,  # noqa: F401  (re-exported)
                                      impulses, measured_transfer, model_transfer_db, sosfiltfilt)
from solvers.diagnosis.model import Extension


@dataclass
class Observations:
    """Shared observations of the residual of ``ext`` on the calibration data ``cal``."""

    cal: Ctx
    val: Ctx
    ext: Extension
    per_passage: list
    r0: object               # the calibration data's first record
    fs: float
    pa: object               # its Passage
    p: object                # the vehicle/track parameters
    t: np.ndarray            # its time axis [s]
    v: float                 # reported speed of the calibration data [m/s]
    ti: np.ndarray           # residual impulses [s, absolute]
    travel: np.ndarray       # the first axle's travel at each impulse [m]
    diffs: list              # per passage: (f, measured − model [dB], speed, P_meas, P_model)
    f: np.ndarray            # frequencies of the spectra [Hz]
    peaks: list              # per passage: (f_peak [Hz], excess [dB], speed [m/s])
    moving: bool             # the passages' speeds differ by more than 10 %
    dsm: np.ndarray          # mean over passages of the median-smoothed difference [dB]
    fpk: list                # per passage: (measured, model) peak frequency 30–400 Hz [Hz]
    transfer: dict | None = field(default=None)   # transfer_peak of the channel pair (None: one channel)


def observe(cal: Ctx, val: Ctx, ext: Extension, per_passage):
    """(Observations, arrays) of the residual of ``ext``."""
    arrays: dict = {}
    r0 = cal.recs[0]
    fs, pa = r0.fs, r0.fw.pa
    p = r0.fw.p
    t = pa.t0 + np.arange(pa.n) / fs
    ti, _, env, _ = impulses(cal, ext)
    ti = ti + pa.t0
    v = cal.speed
    travel = v * (ti - cal.t_first)
    arrays["impulse_envelope"] = env
    # spectra of every passage: difference measured - model [dB]
    diffs = []
    for recs, vv, tf in per_passage:
        rr = recs[0]
        sim_p = sosfiltfilt(rr.sos, rr.fw.run(replace(ext, speed=ext.speed if ext.speed else None)))
        f, Pm = signal.welch(rr.meas_bp, fs, nperseg=1024)
        _, Ps = signal.welch(sim_p, fs, nperseg=1024)
        d = 10 * np.log10((Pm + 1e-30) / (Ps + 1e-30))
        diffs.append((f, d, vv, Pm, Ps))
    f = diffs[0][0]
    peaks = []
    for (recs_, _, _), (ff, d, vv, Pm, Ps) in zip(per_passage, diffs):
        d5 = np.convolve(d, np.ones(5) / 5, mode="same")
        ds = d5 - signal.medfilt(d5, 31)
        bnd = (ff >= 60) & (ff <= recs_[0].bands[1][-1])
        k = np.flatnonzero(bnd)[np.argmax(ds[bnd])]
        peaks.append((float(ff[k]), float(ds[k]), vv))
    moving = len(peaks) > 1 and abs(peaks[0][2] - peaks[1][2]) / np.mean([pk[2] for pk in peaks]) > 0.1
    arrays["spectrum_frequency"] = f
    arrays["spectrum_difference_db"] = diffs[0][1]
    dsm = np.mean([signal.medfilt(d, 31) for (_, d, _, _, _) in diffs], axis=0)
    arrays["smoothed_difference_db"] = dsm
    fpk = []
    for (ff, d, vv, Pm, Ps) in diffs:
        m = (ff >= 30) & (ff <= 400)
        sm = signal.medfilt(10 * np.log10(Pm + 1e-30), 9)
        ss = signal.medfilt(10 * np.log10(Ps + 1e-30), 9)
        fpk.append((float(ff[m][np.argmax(sm[m])]), float(ff[m][np.argmax(ss[m])])))
    tr = transfer_evidence(per_passage, ext)
    if tr is not None:
        # the arrays stay out of the result (its evidence arrays share the spectrum's axis)
        tr.pop("f"), tr.pop("d_db")
    obs = Observations(cal, val, ext, per_passage, r0, fs, pa, p, t, v, ti, travel, diffs, f, peaks,
                       bool(moving), dsm, fpk, tr)
    return obs, arrays


# --------------------------------------------------------------------------- channel transfer
#: Channel transfer (docs/diagnosis.md "Channel transfer"): the half-width of the local
#: baseline the peak's excess is measured from [octaves]: wider than a mount's peak (a factor
#: 1 ± ζ), narrower than the broad changes a stiffness, damping or void make to the transfer.
#: The Welch resolution and the coherence floor live with :func:`measured_transfer` in context.
TRANSFER_BASELINE_OCT = 0.5


def transfer_peak(f, d_db, coh, f_lo, f_hi, names=("sleeper", "rail"), f_band=None):
    """The narrow peak fixed in frequency of a residual channel transfer, and its channel.

    ``d_db``: per passage, 20 log10 of the measured |H| of channel names[0] over names[1]
    minus the model's [dB] on the frequencies ``f``; ``coh``: per passage, the coherence. A
    resonance on channel names[0] (a sensor mount: base-excited SDOF) is a peak of d (then a
    dip above √2 f_r), one on names[1] a peak of −d. Per sign: d smoothed over 3 bins, its
    excess over the median of the coherent bins within ±TRANSFER_BASELINE_OCT octave (the
    local baseline: broad changes of the transfer — stiffness, damping, a void — are not a
    peak), the *smaller* excess of the passages at each frequency (a mount's peak stays at one
    frequency at every speed; a feature of the excitation moves), its maximum over
    [f_lo, f_hi] refined by a parabola through the three bins around it.

    Returns {'channel', 'frequency_hz', 'excess_db' (the smaller of the passages'),
    'excess_db_per_passage', 'dip_above_db' (per passage, the mean of d over the coherent bins
    of [1.5, 2] × the peak frequency inside ``f_band``, against the peak's baseline: < 0 for a
    base-excited mount; None where no such bin)}; frequency None where no bin is coherent.
    ``f_band``: (lo, hi) of the bins the baseline may use (default: f_lo/√2 … f_hi·√2).
    """
    f = np.asarray(f, float)
    bl, bh = f_band if f_band is not None else (f_lo / math.sqrt(2), f_hi * math.sqrt(2))
    best = None
    for sign, ch in ((1.0, names[0]), (-1.0, names[1])):
        ex, sm = [], []
        for d, c in zip(d_db, coh):
            dd = np.convolve(sign * np.asarray(d, float), np.ones(3) / 3, mode="same")
            ok = (np.asarray(c) >= TRANSFER_MIN_COHERENCE) & (f >= bl) & (f <= bh)
            e = np.full(f.size, -np.inf)
            for k in np.flatnonzero(ok & (f >= f_lo) & (f <= f_hi)):
                w = ok & (f >= f[k] * 2 ** -TRANSFER_BASELINE_OCT) & (f <= f[k] * 2 ** TRANSFER_BASELINE_OCT)
                e[k] = dd[k] - float(np.median(dd[w]))
            ex.append(e)
            sm.append((dd, ok))
        common = np.min(ex, axis=0)
        if not np.isfinite(common).any():
            continue
        k = int(np.argmax(common))
        fk = float(f[k])
        if 0 < k < f.size - 1 and np.isfinite(common[k - 1]) and np.isfinite(common[k + 1]):
            y0, y1, y2 = common[k - 1], common[k], common[k + 1]
            den = y0 - 2 * y1 + y2
            if den < 0:
                fk += float(np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5)) * float(f[1] - f[0])
        dip = []
        for e, (dd, ok) in zip(ex, sm):
            m = (f >= 1.5 * fk) & (f <= 2.0 * fk) & ok
            dip.append(float(np.mean(dd[m]) - (dd[k] - e[k])) if m.any() else None)
        cand = {"channel": ch, "frequency_hz": fk, "excess_db": float(common[k]),
                "excess_db_per_passage": [float(e[k]) for e in ex], "dip_above_db": dip}
        if best is None or cand["excess_db"] > best["excess_db"]:
            best = cand
    if best is None:
        return {"channel": None, "frequency_hz": None, "excess_db": 0.0, "excess_db_per_passage": [],
                "dip_above_db": []}
    return best


def transfer_evidence(per_passage, ext: Extension):
    """The sleeper/rail transfer of every passage against the model's (``ext``, its chain and
    resonance factors per channel), and its narrow peak (:func:`transfer_peak`); None when the
    passages have no sleeper and rail channel pair.

    The model's |H|² is the ratio of the two channels' expected powers under one white
    roughness (context._white_power, averaged into the Welch bins) times their chain factors:
    the transfer of the surrogate, which depends on the track, not on the roughness."""
    d_all, coh_all, f = [], [], None
    v0 = per_passage[0][1]
    for ip, (recs, vv, tf) in enumerate(per_passage):
        # ``ext`` is the calibration passage's model: another passage's true speed scales with
        # its reported one, and its first-axle time is its own (as in context.fit_roughness)
        e_p = ext if ip == 0 else replace(ext, speed=None if ext.speed is None else vv * ext.speed / v0, t_first=None)
        pair = channel_pair(recs)
        if pair is None:
            return None
        rs, rr = recs[pair[0]], recs[pair[1]]
        f, d_meas, coh = measured_transfer(rs.meas_bp, rr.meas_bp, rs.fs)
        d_model = model_transfer_db(rs, rr, Ctx(recs, 0, rs.fw.pa.n, vv, tf, "transfer"), e_p, f)
        d_all.append(d_meas - d_model)
        coh_all.append(coh)
    bands = per_passage[0][0][0].bands
    r_lo, r_hi = resonance_search_band(bands)
    out = transfer_peak(f, d_all, coh_all, r_lo, r_hi, ("sleeper", "rail"), (bands[0][0], bands[1][-1]))
    out["f"], out["d_db"] = f, d_all
    return out


def evidence(cal: Ctx, val: Ctx, ext: Extension, per_passage) -> tuple[dict, dict]:
    """Evidence numbers per cause and the arrays, from the residuals of ``ext``."""
    obs, arrays = observe(cal, val, ext, per_passage)
    return {name: c.evidence(obs) for name, c in REGISTRY.items()}, arrays


__all__ = ["Observations", "observe", "evidence", "measured_transfer", "transfer_peak", "transfer_evidence"]
