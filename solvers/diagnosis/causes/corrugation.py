"""Rail corrugation: a sinusoidal irregularity of one wavelength, whose line moves with the speed.

Evidence: the spectral peak per passage and whether its wavelength v/f stays the same at two
speeds. Fit: wavelength and amplitude on the band levels, then wavelength, amplitude and phase
on the waveform (linear least squares in the phase), the amplitude energy-matched; the crests'
position (phase) is refitted on the validation data (the nuisance). Claim: its passing frequency
a third of an octave inside the band.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from solvers.diagnosis.causes.base import Cause, Fit, Resolution, SearchBound, energy_matched_amplitude, inside
from solvers.diagnosis.context import Ctx, misfit, misfit_vectors, sosfiltfilt
from solvers.diagnosis.model import Extension

#: Longest corrugation wavelength fitted [m] (long-pitch corrugation, Grassie & Kalousek 1993).
CORRUGATION_MAX_M = 0.3
#: Smallest relative wavelength difference two independent corrugation fits can resolve [-]:
#: the half-width of the fit's fine scan on the time record (_refine_corrugation) at its
#: coarsest (since 2026-12-18 the scan steps at half the record's resolution, never coarser;
#: the agreement's floor is kept at this value).
CORRUGATION_SCAN_REL = 0.005
#: Half-width of the time-record scan around the band-level wavelength [-]: half a 1/6-octave
#: band (2^(1/12) − 1 = 5.9 %), within which the band levels cannot place a line.
CORRUGATION_REFINE_HALF = 0.06
#: The time-record scan's step as a fraction of the record's Rayleigh resolution 1/(f_c·T) [-].
#: Half of it (2026-12-18, helper i10r, world 2 TUNING case t-corrugation-1, validation
#: passage, 20.38 m/s, T = 3.22 s, 1/(f_c·T) = 0.10 %): the time residual's valleys there are
#: 0.1–0.3 % wide (local minima 0.30 % apart at 65.14 / 65.44 mm), and the former 0.5 % step
#: picked the valley at 65.44 mm (311.4 Hz, no line in the data) over the one at 67.96 mm
#: (299.9 Hz, the truth's 68.03 mm), which a 0.09 % scan finds deeper (1.00808e6 against
#: 1.00815e6).
CORRUGATION_REFINE_STEP_RAYLEIGH = 0.5
#: Not widened (world 2 TUNING cases, round 0, benchmarks/claim_repeat.py, 2026-12-18, helper
#: i10c): the two passages' wavelengths differ by 0.16 / 5.27 / 1.13 % where a corrugation is
#: (t-corrugation-0/1/2; 1.3 / 22.8 / 42.7 times their combined 1-σ, which is not their error)
#: and by 0.007 % (t-none-0), 0.94 % (t-combined-0), 1.7 % (t-foundation_stiffness-0) … where
#: none is, both fits passing the effect test: a tolerance admitting t-corrugation-2 (1.13 %)
#: admits t-combined-0, one admitting t-corrugation-1 admits four more. Their validated gains
#: (2.2 and 4.9 %) sit among the absent ones' (up to 2.3 %, t-speed_error-2). No tolerance and
#: no gain floor separates them with a margin on these data.


def wavelength_search(ctx: Ctx) -> tuple[float, float]:
    """[lo, hi] of the wavelengths searched [m]: those whose passing frequency lies in the
    compared band at this speed, within the range rail corrugation has (short-pitch 25–80 mm,
    long-pitch 100–300 mm; Grassie & Kalousek 1993)."""
    f_lo, f_hi = ctx.recs[0].bands[0][0], ctx.recs[0].bands[1][-1]
    lam_lo = max(ctx.speed / f_hi, 0.01)
    return lam_lo, max(min(ctx.speed / f_lo, CORRUGATION_MAX_M), 1.5 * lam_lo)


class Corrugation(Cause):
    name = "corrugation"
    impact = False
    bias_dominated = ("amplitude_m",)
    uses = "band levels (a line at v/λ moving with the speed), the waveform"

    def evidence(self, obs) -> dict:
        peaks, moving = obs.peaks, obs.moving
        lam = [pk[2] / pk[0] for pk in peaks]
        same_l = len(peaks) > 1 and abs(lam[0] - lam[1]) / np.mean(lam) < 0.05
        return {"peak_frequency_hz": [pk[0] for pk in peaks], "peak_excess_db": [pk[1] for pk in peaks],
                "wavelength_m": lam, "same_wavelength_at_both_speeds": bool(same_l and moving),
                "score": float(np.mean([pk[1] for pk in peaks])) / 10 * (1.0 if (same_l or not moving) else 0.3)}

    def fit(self, ctx: Ctx, base: Extension, ev: dict) -> Fit:
        kind = "time" if self.metric == "impact" else self.metric
        J = lambda e: misfit(ctx, base.merged(e), kind)  # noqa: E731
        cause = self.name
        f0 = ev["corrugation"]["peak_frequency_hz"][0]
        fun = lambda z: misfit_vectors(ctx, base.merged(Extension(corrugation=((z[0], math.exp(z[1]), 0.0),))), kind)  # noqa: E731
        lam_lo, lam_hi = wavelength_search(ctx)
        lo = np.array([lam_lo, math.log(1e-7)])
        hi = np.array([lam_hi, math.log(3e-4)])
        grid = [(J(Extension(corrugation=((ctx.speed / ff, a0, 0.0),))), ctx.speed / ff, a0)
                for ff in np.geomspace(ctx.speed / lam_hi, ctx.speed / lam_lo, 14) for a0 in (5e-6, 2e-5)]
        starts = sorted(grid)[:2] + [(0, ctx.speed / f0, 1e-5)]
        best = None
        for _, lamg, a0 in starts:
            x0 = inside([lamg, math.log(a0)], lo, hi)
            r = optimize.least_squares(fun, x0, bounds=(lo, hi), max_nfev=60, diff_step=[1e-3, 1e-2])
            if best is None or r.cost < best.cost:
                best = r
        lam, a = float(best.x[0]), math.exp(best.x[1])
        # the spectrum fixes λ to a few per cent; the time record, coherent over metres of
        # travel, fixes it to a fraction of that: scan λ with phase and amplitude by linear LS
        lam, a, ph = _refine_corrugation(ctx, base, lam, a)
        return Fit(cause, Extension(corrugation=((lam, a, ph),)), {"wavelength_m": lam, "amplitude_m": a, "frequency_at_speed_hz": ctx.speed / lam},
                   nuisance="position of the crests along the rail (phase) refitted on the validation data: a spectrum fixes the wavelength to a few per cent, not to the 0.1 % that keeps the phase over metres")

    def transfer(self, fit: Fit, val: Ctx, base: Extension) -> Extension:
        lam, a, _ = fit.ext.corrugation[0]
        return Extension(corrugation=((lam, a, _fit_phase(val, base, lam, a)),))

    def significant(self, fit: Fit, opt, ev: dict | None = None, bands=None, ctx: Ctx | None = None) -> tuple[bool, str]:
        if bands is None:
            return True, ""
        # its passing frequency a third of an octave inside the band (at the edge it is a level)
        f_lo, f_hi = bands[0][0], bands[1][-1]
        fc = fit.parameters["frequency_at_speed_hz"]
        return (f_lo * 2 ** (1 / 3) < fc < f_hi * 2 ** (-1 / 3),
                "its passing frequency a third of an octave inside the compared band")

    def agree(self, a: Fit, b: Fit, res: Resolution | None = None) -> tuple[bool, str]:
        """The same wavelength within max(2/(f_c·T), CORRUGATION_SCAN_REL): a record of T
        seconds resolves the passing frequency f_c = v/λ to 1/T (Rayleigh), i.e. λ to
        1/(f_c·T) relative, per fit — two fits to twice that; and not finer than the half-width
        of the fit's fine scan at its coarsest (_refine_corrugation: at most ±0.5 % around
        the coarse scan's best; a fit in another coarse valley differs by more)."""
        la, lb = a.parameters["wavelength_m"], b.parameters["wavelength_m"]
        fc = 0.5 * (a.parameters["frequency_at_speed_hz"] + b.parameters["frequency_at_speed_hz"])
        tol = CORRUGATION_SCAN_REL
        if res is not None and res.duration_s > 0 and fc > 0:
            tol = max(2.0 / (fc * res.duration_s), tol)
        d = abs(la - lb) / (0.5 * (la + lb))
        return (d <= tol, f"wavelengths {la * 1e3:.2f} and {lb * 1e3:.2f} mm, {100 * d:.2f} % apart "
                          f"({'<=' if d <= tol else '>'} {100 * tol:.2f} %)")

    def search_bounds(self, fit: Fit, ctx: Ctx) -> dict[str, SearchBound]:
        """The wavelength over wavelength_search (ratio resolution 1 + the agreement's
        tolerance for one record, max(2/(f_c·T), CORRUGATION_SCAN_REL): :meth:`agree`)."""
        lo, hi = wavelength_search(ctx)
        fc, T = fit.parameters["frequency_at_speed_hz"], (ctx.i1 - ctx.i0) / float(ctx.recs[0].fs)
        tol = max(2.0 / (fc * T), CORRUGATION_SCAN_REL) if fc > 0 and T > 0 else CORRUGATION_SCAN_REL
        return {"wavelength_m": SearchBound(lo, hi, 1.0 + tol, True, "the wavelength's resolution max(2/(f_c T), 0.5 %)")}

    def param_space(self, fit: Fit, ctx: Ctx, base: Extension):
        e = fit.ext
        v = ctx.speed
        lam, a, ph = e.corrugation[0]
        # λ, amplitude and phase were last fitted on the time record (_refine_corrugation)
        return (np.array([lam, math.log(a), ph]),
                lambda z: Extension(corrugation=((z[0], math.exp(z[1]), z[2]),)),
                [2e-4 * lam, 0.05, 0.02], "time",
                lambda z: {"wavelength_m": z[0], "amplitude_m": math.exp(z[1]), "frequency_at_speed_hz": v / z[0]})

    def scenario_changes(self, nominal, P: dict) -> tuple[dict, list[str]]:
        return {"defects.corrugation": [{"wavelength": P["wavelength_m"], "amplitude": P["amplitude_m"]}]}, []


def _corr_lstsq(ctx, base, lam, a):
    """(residual norm, amplitude [m], phase [rad]) of the best sinusoid of wavelength lam."""
    r = ctx.recs[0]
    w = slice(ctx.i0, ctx.i1)
    key = ("b0", ctx.i0, ctx.i1, repr(base))
    if key not in r.cache:
        r.cache[key] = sosfiltfilt(r.sos, r.fw.run(base))[w]
    b0 = r.cache[key]
    ys = sosfiltfilt(r.sos, r.fw.run(base.merged(Extension(corrugation=((lam, a, 0.0),)))))[w] - b0
    yc = sosfiltfilt(r.sos, r.fw.run(base.merged(Extension(corrugation=((lam, a, math.pi / 2),)))))[w] - b0
    y = r.meas_bp[w] - b0
    A = np.stack([ys, yc], axis=1)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = float(np.sum((y - A @ coef) ** 2))
    return res, a * math.hypot(coef[0], coef[1]), float(math.atan2(coef[1], coef[0]))


def _refine_corrugation(ctx, base, lam0, a0):
    """Wavelength [m], amplitude [m], phase [rad] refined on the time record."""
    lams = lam0 * (1 + refine_offsets(ctx.speed / lam0, (ctx.i1 - ctx.i0) / float(ctx.recs[0].fs)))
    vals = [_corr_lstsq(ctx, base, l, a0) for l in lams]
    i = int(np.argmin([v[0] for v in vals]))
    step = float(lams[1] / lams[0] - 1) if len(lams) > 1 else CORRUGATION_SCAN_REL
    lams2 = lams[i] * (1 + np.linspace(-step, step, 21))
    vals2 = [_corr_lstsq(ctx, base, l, a0) for l in lams2]
    j = int(np.argmin([v[0] for v in vals2]))
    lam, (_, a_ls, ph) = (float(lams2[j]), vals2[j]) if vals2[j][0] <= vals[i][0] else (float(lams[i]), vals[i])
    a = energy_matched_amplitude(ctx, base, lambda x: Extension(corrugation=((lam, x, ph),)), a_ls)
    return lam, a, ph


def refine_offsets(fc_hz: float, duration_s: float) -> np.ndarray:
    """Relative wavelength offsets of the time-record scan around the band-level fit.

    Over ±CORRUGATION_REFINE_HALF (half a 1/6-octave band: the band levels place the line
    within its band), in steps of at most half the record's Rayleigh resolution 1/(f_c·T) and
    at most CORRUGATION_SCAN_REL: the residual's valley of a line at f_c is about 1/(f_c·T)
    wide, and a coarser step samples each valley at an arbitrary offset from its floor, so the
    scan picks among nearly equal valleys by where the grid happens to fall, not by depth."""
    step = CORRUGATION_SCAN_REL
    if fc_hz > 0 and duration_s > 0:
        step = min(step, CORRUGATION_REFINE_STEP_RAYLEIGH / (fc_hz * duration_s))
    n = int(math.ceil(CORRUGATION_REFINE_HALF / step))
    return step * np.arange(-n, n + 1)


def _fit_phase(ctx, base, lam, a):
    """Corrugation phase [rad] by linear least squares on the time record."""
    e_s = base.merged(Extension(corrugation=((lam, a, 0.0),)))
    e_c = base.merged(Extension(corrugation=((lam, a, math.pi / 2),)))
    r = ctx.recs[0]
    w = slice(ctx.i0, ctx.i1)
    b0 = sosfiltfilt(r.sos, r.fw.run(base))[w]
    ys = sosfiltfilt(r.sos, r.fw.run(e_s))[w] - b0
    yc = sosfiltfilt(r.sos, r.fw.run(e_c))[w] - b0
    y = r.meas_bp[w] - b0
    A = np.stack([ys, yc], axis=1)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    return float(math.atan2(coef[1], coef[0]))


CAUSE = Corrugation()
