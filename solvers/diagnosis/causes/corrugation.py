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

from solvers.diagnosis.causes.base import Cause, Fit, Resolution, energy_matched_amplitude, inside
from solvers.diagnosis.context import Ctx, misfit, misfit_vectors, sosfiltfilt
from solvers.diagnosis.model import Extension

#: Longest corrugation wavelength fitted [m] (long-pitch corrugation, Grassie & Kalousek 1993).
CORRUGATION_MAX_M = 0.3
#: Smallest relative wavelength difference two independent corrugation fits can resolve [-]:
#: the half-width of the fit's fine scan on the time record (_refine_corrugation).
CORRUGATION_SCAN_REL = 0.005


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
        f_lo, f_hi = ctx.recs[0].bands[0][0], ctx.recs[0].bands[1][-1]
        # wavelengths whose passing frequency lies in the compared band (at this speed), within
        # the range rail corrugation has (short-pitch 25–80 mm, long-pitch 100–300 mm; Grassie
        # & Kalousek 1993)
        lam_lo = max(ctx.speed / f_hi, 0.01)
        lam_hi = max(min(ctx.speed / f_lo, CORRUGATION_MAX_M), 1.5 * lam_lo)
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
        of the fit's fine scan (_refine_corrugation: ±0.5 % around the coarse scan's best;
        a fit in another coarse valley differs by more)."""
        la, lb = a.parameters["wavelength_m"], b.parameters["wavelength_m"]
        fc = 0.5 * (a.parameters["frequency_at_speed_hz"] + b.parameters["frequency_at_speed_hz"])
        tol = CORRUGATION_SCAN_REL
        if res is not None and res.duration_s > 0 and fc > 0:
            tol = max(2.0 / (fc * res.duration_s), tol)
        d = abs(la - lb) / (0.5 * (la + lb))
        return (d <= tol, f"wavelengths {la * 1e3:.2f} and {lb * 1e3:.2f} mm, {100 * d:.2f} % apart "
                          f"({'<=' if d <= tol else '>'} {100 * tol:.2f} %)")

    def evidence_claim(self, fit: Fit, cal: Ctx, val: Ctx, base: Extension, base_val: Extension,
                       min_gain_pct: float = 0.0) -> dict:
        """The line of the fitted wavelength on both passages (:func:`line_excess`, its
        window placed at the largest excess within ±LINE_SEARCH_REL of v/λ on each): on each
        it stands at least :func:`line_threshold_db` above the model's expected random
        spectrum, and the line moves with the speed — on each passage it stands
        LINE_LEVEL_ALLOWANCE_DB above the same window at the other passage's line frequency
        (a resonance or any feature fixed in frequency stays where it was; a broadband excess
        is at both). The two search ranges must lie more than a window apart (speeds differing
        by more than 2·LINE_SEARCH_REL), else the speeds do not tell a moving line from a fixed
        one and nothing is claimed. The two lines' wavelengths are reported, not compared
        finer than the search: the measured line is spread and split by the moving load's
        Doppler shift (f0 (1 ± v/c) for rail waves of phase speed c), which the surrogate and
        the world's rail model place differently (world 2 tuning: the lines' wavelengths 0.4 to
        2.7 % apart where the corrugation is one)."""
        lam, a, _ = fit.ext.corrugation[0]
        v_c = base.speed if base.speed is not None else cal.speed
        v_v = base_val.speed if base_val.speed is not None else val.speed
        e_c = line_excess(cal, base, lam, a, search_rel=LINE_SEARCH_REL)
        e_v = line_excess(val, base_val, lam, a, search_rel=LINE_SEARCH_REL)
        out = {"basis": "line", "line_excess_db": [e_c["excess_db"], e_v["excess_db"]],
               "frequencies_hz": [e_c["f_hz"], e_v["f_hz"]]}
        if e_c["excess_db"] is None or e_v["excess_db"] is None:
            return {**out, "passed": False, "test": "line: the window leaves the spectrum"}
        x_c = line_excess(cal, base, lam, a, f_at=e_v["f_hz"])
        x_v = line_excess(val, base_val, lam, a, f_at=e_c["f_hz"])
        # a member of a comb that moves with the speed is no corrugation: the wheel's revolution
        # (a flat's impacts: k·v/(2πR)) and the sleeper passing (k·v/s) are fixed wavelengths
        # too; the line's neighbours one comb step away must not be lines as well
        prm = cal.recs[0].fw.p
        steps = {"wheel revolution": 2 * math.pi * prm.R, "sleeper passing": prm.s}
        comb = {}
        for what, L in steps.items():
            lev = []
            for ctx, b_, v_, e_ in ((cal, base, v_c, e_c), (val, base_val, v_v, e_v)):
                for sgn in (-1, 1):
                    n_ = line_excess(ctx, b_, lam, a, f_at=e_["f_hz"] + sgn * v_ / L)["excess_db"]
                    lev.append(-math.inf if n_ is None else n_)
            comb[what] = max(lev)
        lv = [e_c["excess_db"], e_v["excess_db"], x_c["excess_db"], x_v["excess_db"]]
        out["line_fixed_alternative_db"] = lv[2:]
        if any(x is None for x in lv):
            return {**out, "passed": False, "test": "line: the window leaves the spectrum"}
        width = max(e_c["window_hz"], e_v["window_hz"])
        lam_c, lam_v = v_c / e_c["f_hz"], v_v / e_v["f_hz"]
        d_lam = abs(lam_c - lam_v) / (0.5 * (lam_c + lam_v))
        f_c0, f_v0 = v_c / lam, v_v / lam
        sep = abs(f_c0 - f_v0) - LINE_SEARCH_REL * (f_c0 + f_v0)
        thr = line_threshold_db(max(e_c["n_cells"], e_v["n_cells"]))
        ok_l = min(lv[:2]) >= thr
        ok_m = min(lv[0] - lv[2], lv[1] - lv[3]) >= LINE_LEVEL_ALLOWANCE_DB
        ok_s = sep > width
        ok_c = all(x < thr for x in comb.values())
        out.update(threshold_db=thr, window_hz=width, line_wavelengths_m=[lam_c, lam_v], comb_neighbour_db=comb)
        return {**out, "passed": bool(ok_l and ok_m and ok_s and ok_c), "test": (
            f"line {lv[0]:+.1f} and {lv[1]:+.1f} dB over the expected random spectrum at "
            f"{e_c['f_hz']:.1f} and {e_v['f_hz']:.1f} Hz (calibration, validation; {'>=' if ok_l else '<'} {thr:.1f} dB: "
            f"P_fa {LINE_FALSE_ALARM:g} over {max(e_c['n_cells'], e_v['n_cells'])} windows + {LINE_LEVEL_ALLOWANCE_DB:.0f} dB); "
            f"wavelengths {lam_c * 1e3:.2f} and {lam_v * 1e3:.2f} mm ({100 * d_lam:.2f} % apart); "
            f"at the other passage's frequency {lv[2]:+.1f} and {lv[3]:+.1f} dB (moves with the speed: "
            f"{'yes' if ok_m else 'no'}, {LINE_LEVEL_ALLOWANCE_DB:.0f} dB margin); search ranges {sep:.1f} Hz apart "
            f"({'>' if ok_s else '<='} the {width:.1f} Hz window); one comb step away (largest): "
            + ", ".join(f"{k} {x:+.1f} dB" for k, x in comb.items())
            + f" ({'all <' if ok_c else 'not all <'} {thr:.1f} dB: {'an isolated line' if ok_c else 'a comb, not a corrugation'})")}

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
    # coarse (0.5 % steps over ±6 %) then fine (0.05 % over ±0.5 %): the same resolution as a
    # 0.1 % grid at 46 instead of 121 pairs of model runs
    lams = lam0 * (1 + np.linspace(-0.06, 0.06, 25))
    vals = [_corr_lstsq(ctx, base, l, a0) for l in lams]
    i = int(np.argmin([v[0] for v in vals]))
    lams2 = lams[i] * (1 + np.linspace(-0.005, 0.005, 21))
    vals2 = [_corr_lstsq(ctx, base, l, a0) for l in lams2]
    j = int(np.argmin([v[0] for v in vals2]))
    lam, (_, a_ls, ph) = (float(lams2[j]), vals2[j]) if vals2[j][0] <= vals[i][0] else (float(lams[i]), vals[i])
    a = energy_matched_amplitude(ctx, base, lambda x: Extension(corrugation=((lam, x, ph),)), a_ls)
    return lam, a, ph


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


# --------------------------------------------------------------------------- line claim basis
#: False-alarm probability of the line test per passage [-]: the chance that the strongest
#: random-roughness component in the searched range stands as high as the threshold.
LINE_FALSE_ALARM = 0.01
#: Allowance for the level error of the model's expected random spectrum [dB]: the roughness
#: fit matches the 1/6-octave band levels robustly with a Huber scale of this size
#: (context.ROUGH_HUBER_DB), so the expectation at one band may be off by about that much.
LINE_LEVEL_ALLOWANCE_DB = 3.0
#: The line window: the bins where the model's own corrugation response stands within this
#: factor of its peak [-] (−10 dB: the line's main lobe, spread by the axles' passage).
LINE_WINDOW_REL = 0.1
#: Half-width of the search for the line around the fitted v/λ [-]: the band-level fit places
#: λ to a few per cent and the time-record refinement does not always keep it (world 2
#: tuning: t-corrugation-2's calibration fit 1.0 % off, its validation fit 0.1 %), while the
#: line window at high speed is 0.2 % wide. The search stays inside the band the threshold's
#: window count covers, so the threshold holds.
LINE_SEARCH_REL = 0.03


def _expected_random(r, ctx: Ctx, base: Extension, rf: dict):
    """(f, P_measured, P_expected) periodograms of record r over the ctx window: the measured
    one and the model's expectation without the cause, deterministic response² plus the
    response to the fitted random roughness (context.fit_roughness: its spectrum × the
    white-roughness response, which has no phase)."""
    from solvers.diagnosis.context import _chain_gain2, _periodogram, _white_power, shape_from
    w = slice(ctx.i0, ctx.i1)
    f, Pm = _periodogram(r.meas_bp[w], r.fs)
    _, Pd = _periodogram(sosfiltfilt(r.sos, r.fw.run(base))[w], r.fs)
    _, Pw = _white_power(r, ctx, base)
    v = base.speed if base.speed is not None else ctx.speed
    sh = shape_from(rf, r, f, v)
    # _white_power already carries the survey's share (rand_weight); shape_from carries it too
    wgt = r.rand_weight(np.maximum(f, 1e-9) / v)
    Pr = Pw * sh ** 2 / np.where(wgt > 0, wgt, 1.0)
    if base.sensor_fc is not None or base.resonance is not None:
        Pr = Pr * _chain_gain2(f, base, r.fw.pa.location)
    return f, Pm, Pd + Pr


def line_excess(ctx: Ctx, base: Extension, lam: float, a: float, f_at: float | None = None,
                search_rel: float = 0.0) -> dict:
    """Level of the measured line of a corrugation of wavelength ``lam`` above the model's
    expected random spectrum, on one data set (every record: mean in dB).

    The line window is where the model's own response to the corrugation (amplitude ``a``,
    the axles' passage and the rail's decay spread it over a few bins) stands within
    LINE_WINDOW_REL of its peak; centred on ``f_at`` (default the passing frequency v/λ of this
    data set's speed; another frequency gives the same window shifted there, for the test of a
    line fixed in frequency), or, with ``search_rel`` > 0, on the frequency within
    ±search_rel of it where the excess is largest (the fitted λ is known to a per cent or so,
    the window at high speed is a few tenths of a per cent wide). Returns {'excess_db',
    'per_record_db', 'f_hz' (the window's centre), 'window_hz' (width), 'n_cells' (windows of
    that width in the band the fit searches)}.
    """
    from solvers.diagnosis.context import _periodogram, fit_roughness
    v = base.speed if base.speed is not None else ctx.speed
    fc = v / lam
    f_at = fc if f_at is None else f_at
    key = ("ROUGH_FIT", ctx.i0, ctx.i1, repr(base))
    r0 = ctx.recs[0]
    if key not in r0.cache:
        r0.cache[key] = fit_roughness(ctx, base)
    rf = r0.cache[key]
    w = slice(ctx.i0, ctx.i1)
    curves, width, ncell, f = [], 0.0, 1, None
    for r in ctx.recs:
        f, Pm, Pe = _expected_random(r, ctx, base, rf)
        yc = sosfiltfilt(r.sos, r.fw.run(base.merged(Extension(corrugation=((lam, a, 0.0),)))))[w] \
            - sosfiltfilt(r.sos, r.fw.run(base))[w]
        _, Pc = _periodogram(yc, r.fs)
        k = int(np.argmin(np.abs(f - fc)))
        lo_k = max(k - 3, 0)
        k = lo_k + int(np.argmax(Pc[lo_k:k + 4]))     # the line's peak bin near v/λ
        thr = LINE_WINDOW_REL * Pc[k]
        i0 = k
        while i0 > 0 and Pc[i0 - 1] >= thr:
            i0 -= 1
        i1 = k
        while i1 < Pc.size - 1 and Pc[i1 + 1] >= thr:
            i1 += 1
        df = f[1] - f[0]
        # the excess of the window moved so that its peak bin sits at each candidate centre
        c0 = int(round(f_at / df))
        h = int(math.ceil(search_rel * f_at / df))
        cen = np.arange(c0 - h, c0 + h + 1)
        j0, j1 = cen - (k - i0), cen + (i1 - k) + 1
        ok = (j0 >= 0) & (j1 <= f.size)
        cm, ce = np.concatenate([[0.0], np.cumsum(Pm)]), np.concatenate([[0.0], np.cumsum(Pe)])
        j0c, j1c = np.clip(j0, 0, f.size), np.clip(j1, 0, f.size)
        x = 10 * np.log10((cm[j1c] - cm[j0c]) / (ce[j1c] - ce[j0c] + 1e-300) + 1e-300)
        curves.append(np.where(ok, x, np.nan))
        width = (i1 - i0 + 1) * df
        f_lo, f_hi = r.bands[0][0], r.bands[1][-1]
        ncell = max(ncell, int((min(f_hi, v / 0.01) - max(f_lo, v / CORRUGATION_MAX_M)) / width))
    if not curves or f is None:
        return {"excess_db": None, "per_record_db": [], "f_hz": f_at, "window_hz": width, "n_cells": ncell}
    cur = np.array(curves)
    mean = np.mean(cur, axis=0)
    if not np.isfinite(mean).any():
        return {"excess_db": None, "per_record_db": [], "f_hz": f_at, "window_hz": width, "n_cells": ncell}
    i = int(np.nanargmax(mean))
    return {"excess_db": float(mean[i]), "per_record_db": [float(c[i]) for c in cur],
            "f_hz": float(cen[i] * (f[1] - f[0])), "window_hz": float(width), "n_cells": int(ncell)}


def line_threshold_db(n_cells: int) -> float:
    """Smallest line excess [dB] that random roughness reaches with probability
    LINE_FALSE_ALARM over ``n_cells`` independent windows, plus LINE_LEVEL_ALLOWANCE_DB.

    Without the cause, the measured power in a narrow window is the random-roughness response
    of a short stretch of rail (the stretch every wheel runs over near the sensor): a sum of
    many contributions, Gaussian, so its periodogram over its expectation is exponential with
    mean 1 (one complex degree of freedom per independent window; more degrees of freedom in
    a window only narrow the spread, so one is the cautious count). The largest of N such
    ratios exceeds x with probability 1 − (1 − e^−x)^N ≈ N e^−x: x = ln(N/α)."""
    return 10 * math.log10(math.log(max(n_cells, 1) / LINE_FALSE_ALARM)) + LINE_LEVEL_ALLOWANCE_DB
