"""Evidence: what the residual of the model under test shows, per cause of the catalogue.

:func:`observe` computes what several causes read (the residual impulses and their travel,
the measured/model spectra of every passage, their peaks, the track-resonance peaks);
:func:`evidence` hands those to every cause's :meth:`~solvers.diagnosis.causes.base.Cause.evidence`
and returns the numbers per cause with the arrays the result shows.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import signal

from solvers.diagnosis.causes import REGISTRY
from solvers.diagnosis.context import Ctx, impulses, sosfiltfilt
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
    obs = Observations(cal, val, ext, per_passage, r0, fs, pa, p, t, v, ti, travel, diffs, f, peaks,
                       bool(moving), dsm, fpk)
    return obs, arrays


def evidence(cal: Ctx, val: Ctx, ext: Extension, per_passage) -> tuple[dict, dict]:
    """Evidence numbers per cause and the arrays, from the residuals of ``ext``."""
    obs, arrays = observe(cal, val, ext, per_passage)
    return {name: c.evidence(obs) for name, c in REGISTRY.items()}, arrays


__all__ = ["Observations", "observe", "evidence"]
