"""Rail corrugation: a sinusoidal irregularity of one wavelength, whose line moves with the speed.

Evidence: the spectral peak per passage and whether its wavelength v/f stays the same at two
speeds. Fit: wavelength and amplitude on the band levels, then wavelength, amplitude and phase
on the waveform (linear least squares in the phase), the amplitude energy-matched; the crests'
position (phase) is refitted on the validation data (the nuisance). Claim: its passing frequency
a third of an octave inside the band; below its gain threshold, on its own evidence
(:meth:`Corrugation.evidence_claim`): a line at v/λ standing out of the rail channel's spectrum
on BOTH passages at the one wavelength fitted, not at a sleeper-passing harmonic n·v/s
(:func:`line_evidence`).
"""
from __future__ import annotations

import math

import numpy as np
from scipy import optimize, signal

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


#: Whether the line evidence takes, per passage, the largest of the prominences at v/λ and at
#: its two Doppler-shifted images f/(1 ∓ v/c) (:func:`doppler_lines`).
LINE_DOPPLER = True
#: Smallest prominence of the corrugation's line v/λ on the weaker of the two passages for the
#: line to be a claim basis [dB] (:func:`line_evidence`; Doppler images included). Set
#: 2026-12-18 (helper i11c) on world 2 TUNING cases t- and the SEEN set h- (the 63 of them
#: without corrugation then generated: every t- case, h- controls, outside effects, joints,
#: flats, resonances, sensor_bandwidth-0/1; benchmarks/corrugation_lines.py, round 0, flag set
#: ``survey``). Null: on each case, the largest weaker-passage prominence ANY wavelength of
#: the search range reaches (``line_scan``: every λ, so no fit can land higher): median
#: +17.2 dB, 90 % +19.5 dB, max +21.2 dB (h-rail_joint-0), mean 16.9, σ 2.1 dB. Threshold: that
#: maximum + 2.8 dB (a factor 1.9 in power; mean + 3.3 σ: under a normal tail 0.02 spurious
#: claims per 36 cases — the data cannot show the tail's shape, hence a margin beyond the
#: largest value seen, not a quantile). The 9 corrugations' lines at their truth's λ: weaker
#: passage +21.4 (h-corrugation-5), +22.0 (h-corrugation-0), +23.7 (t-corrugation-2),
#: +26.2 … +39.0 dB (the other six). Checked on cases the threshold was not set on:
#: docs/diagnosis_world2.md "A claim basis for the corrugation: its line on both passages".
LINE_MIN_PROMINENCE_DB = 24.0
#: Half-width of the local background around a line [-]: the median of the periodogram's bins
#: within ±10 % of the line's frequency (outside the line's own search window and the Hann main
#: lobe, 2 bins): 0.2·f·T bins (46 at 100 Hz in the shortest window here, T = 2.3 s; at least 10
#: are required, else no prominence), narrow enough that the acceleration spectrum's slope over
#: it (≤ 1.7 dB for a 40 dB/decade roll-off over ±10 %) does not set the median.
LINE_BACKGROUND_REL = 0.10
#: Bins either side of the line's window left out of its background [-]: the Hann window's
#: main-lobe half-width (2 bins), where the line's own leakage sits.
LINE_HANN_LOBE_BINS = 2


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
        scan = _refine_scan(ctx, base, lam, a)
        # and around the record's own strongest line (strongest_line): near the band's top the
        # band levels cannot place a line (a 1/6-octave band there is 100 Hz wide and the
        # roughness response fills it), so their optimum may lie far from it (z-corrugation-2,
        # 32.7 m/s: 144 mm against the truth's 44.3 mm, whose line stands +28.8 dB out of the
        # rail channel); the scan with the lower time residual is kept
        line = strongest_line(ctx, lam_lo, lam_hi)
        if line is not None and abs(line[0] / lam - 1.0) > CORRUGATION_REFINE_HALF:
            alt = _refine_scan(ctx, base, line[0], a)
            if alt[0] < scan[0]:
                scan = alt
        _, lam, a_ls, ph = scan
        a = energy_matched_amplitude(ctx, base, lambda x: Extension(corrugation=((lam, x, ph),)), a_ls)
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
        if f_lo * 2 ** (1 / 3) < fc < f_hi * 2 ** (-1 / 3):
            return True, "its passing frequency a third of an octave inside the compared band"
        # nearer the band's top the band levels see a level, but the record still shows the line
        # itself: a corrugation there is an effect where its line stands out of this data set's
        # rail record as far as the claim basis asks of either passage (LINE_MIN_PROMINENCE_DB,
        # not at a sleeper-passing harmonic). At high speed a short-pitch corrugation's line lies
        # there (world 2 seen cases a-corrugation-2, 865 Hz at 29.5 m/s; x-corrugation-2, 748 Hz)
        if ctx is not None and f_hi * 2 ** (-1 / 3) <= fc <= f_hi:
            pl = passage_line(ctx, fit.parameters["wavelength_m"])
            pr = pl["prominence_db"]
            ok = pr is not None and pr >= LINE_MIN_PROMINENCE_DB and not pl["at_sleeper_line"]
            return ok, ("its passing frequency within a third of an octave of the compared band's top, its line "
                        + (f"{pr:+.1f} dB" if pr is not None else "not measurable")
                        + f" out of this data set's {pl['channel']} record ({'>=' if ok else '<'} {LINE_MIN_PROMINENCE_DB:.1f} dB"
                        + (", at a sleeper-passing harmonic" if pl["at_sleeper_line"] else "") + ")")
        return False, "its passing frequency a third of an octave inside the compared band"

    def evidence_claim(self, fit: Fit, cal: Ctx, val: Ctx, base: Extension, base_val: Extension,
                       min_gain_pct: float = 0.0) -> dict:
        """The corrugation's own line: at the wavelength fitted on the calibration data, a
        line at v/λ at least LINE_MIN_PROMINENCE_DB above its neighbourhood on the rail
        channel of BOTH data sets, at neither a sleeper-passing harmonic, moving with the
        speed (:func:`line_evidence`). What the gain cannot show: the roughness's response
        and the records' noise dwarf one line's energy (a right fit's validated gain 0.9–5 %,
        docs/diagnosis_world2.md "Right fits that are not claimed").

        Where that fails, the fitted line may be a Doppler image of the corrugation's
        (:func:`image_sources`): the surrogate puts a corrugation's response at v/λ, the track
        at the sensor shows it mostly at its images f/(1 ∓ v/c), and the time-record fit locks
        onto the strongest line it sees (world 2 seen case h-corrugation-4: fitted 39.10 mm,
        the truth's 41.27 mm one image away). The same test at each source wavelength within the
        search range (wavelength_search; line_scan, the null of the threshold, covers every
        wavelength there); the row's wavelength stays the fit's, the test names the source."""
        lam = fit.parameters["wavelength_m"]
        e = line_evidence(lam, cal, val)
        if e["passed"]:
            return e
        lo, hi = wavelength_search(cal)
        srcs = [l0 for l0 in image_sources(line_record(cal).fw.p, lam, float(cal.speed)) if lo <= l0 <= hi]
        e["image_sources_m"] = srcs
        ok = [e0 for e0 in (line_evidence(l0, cal, val) for l0 in srcs) if e0["passed"]]
        if not ok:
            return e
        # of two passing sources, the one whose weaker line stands out more (then the stronger)
        e0 = max(ok, key=lambda x: (x["weaker_prominence_db"], max(q["prominence_db"] for q in x["passages"])))
        e0["image_of_fit_m"] = lam
        e0["test"] = (f"the fitted line v/λ ({1e3 * lam:.2f} mm) is a Doppler image of a corrugation of "
                      f"{1e3 * e0['wavelength_m']:.2f} mm: " + e0["test"])
        return e0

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


def _refine_scan(ctx, base, lam0, a0):
    """(time residual, wavelength [m], least-squares amplitude [m], phase [rad]) of the scan
    of the time record around ``lam0`` (refine_offsets, then a 21-point scan of the best step)."""
    lams = lam0 * (1 + refine_offsets(ctx.speed / lam0, (ctx.i1 - ctx.i0) / float(ctx.recs[0].fs)))
    vals = [_corr_lstsq(ctx, base, l, a0) for l in lams]
    i = int(np.argmin([v[0] for v in vals]))
    step = float(lams[1] / lams[0] - 1) if len(lams) > 1 else CORRUGATION_SCAN_REL
    lams2 = lams[i] * (1 + np.linspace(-step, step, 21))
    vals2 = [_corr_lstsq(ctx, base, l, a0) for l in lams2]
    j = int(np.argmin([v[0] for v in vals2]))
    lam, (res, a_ls, ph) = (float(lams2[j]), vals2[j]) if vals2[j][0] <= vals[i][0] else (float(lams[i]), vals[i])
    return res, lam, a_ls, ph


def _refine_corrugation(ctx, base, lam0, a0):
    """Wavelength [m], amplitude [m], phase [rad] refined on the time record."""
    _, lam, a_ls, ph = _refine_scan(ctx, base, lam0, a0)
    a = energy_matched_amplitude(ctx, base, lambda x: Extension(corrugation=((lam, x, ph),)), a_ls)
    return lam, a, ph


def strongest_line(ctx: Ctx, lam_lo: float, lam_hi: float) -> tuple[float, float] | None:
    """(wavelength [m], prominence [dB]) of the strongest line v/λ on this data set's rail
    record over λ in [lam_lo, lam_hi]: the largest prominence (:func:`prominence_db`, the line
    itself, not its Doppler images) on a grid of half the line tolerance, sleeper-passing
    harmonics n·v/s left out (passage_line's test), the wavelength v/f of its largest bin.
    One data set only (the fit's): the other passage's line is the claim test's business.
    None where no wavelength of the range has its line inside the band."""
    r = line_record(ctx)
    f, P = periodogram(ctx, r)
    T = (ctx.i1 - ctx.i0) / float(r.fs)
    df = float(f[1] - f[0])
    v = float(ctx.speed)
    lo, hi = float(r.bands[0][0]), float(r.bands[1][-1])
    s = float(r.fw.p.s)
    best = None
    lam = lam_lo
    while lam <= lam_hi:
        fc = v / lam
        tol = line_tolerance(fc, T)
        if lo <= fc <= hi:
            fn = max(int(round(fc * s / v)), 1) * v / s
            if abs(fc - fn) > max(1.5 * df, tol * fc) + LINE_HANN_LOBE_BINS * df:
                pr, fpk = prominence_db(f, P, fc, tol * fc)
                if pr is not None and (best is None or pr > best[1]):
                    best = (v / fpk, pr)
        lam *= 1.0 + 0.5 * tol
    return best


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


# --------------------------------------------------------------------------- line evidence
def line_record(ctx: Ctx):
    """The record the line evidence reads: the rail channel (the corrugation excites the rail
    at the contact; the sleeper sees it through the pad's low-pass), else the first record."""
    for r in ctx.recs:
        if r.fw.pa.location == "rail":
            return r
    return ctx.recs[0]


def periodogram(ctx: Ctx, rec=None) -> tuple[np.ndarray, np.ndarray]:
    """(f [Hz], P) of the Hann-windowed band-passed measurement on the data set's window (the
    one the misfits use), mean removed, no zero padding: bins 1/T apart (T the window's
    duration), the Rayleigh resolution of a line. Cached on the record per window."""
    r = line_record(ctx) if rec is None else rec
    key = ("LINE_PERIODOGRAM", ctx.i0, ctx.i1)
    if key not in r.cache:
        y = np.asarray(r.meas_bp[ctx.i0:ctx.i1], float)
        w = np.hanning(y.size)
        r.cache[key] = (np.fft.rfftfreq(y.size, 1.0 / r.fs), np.abs(np.fft.rfft((y - y.mean()) * w)) ** 2)
    return r.cache[key]


def wide_periodogram(ctx: Ctx, rec) -> tuple[np.ndarray, np.ndarray]:
    """(f [Hz], P) as :func:`periodogram`, of the conditioned record high-passed at the
    compared band's lowest frequency only (4th-order Butterworth, zero-phase), not low-passed at
    its top: what the recording chain passes (Record.chain_hz), for lines whose neighbourhood
    reaches above the compared band (:func:`line_spectrum`). Cached on the record per window."""
    key = ("LINE_PERIODOGRAM_WIDE", ctx.i0, ctx.i1)
    if key not in rec.cache:
        hp = signal.butter(4, float(rec.bands[0][0]), "highpass", fs=rec.fs, output="sos")
        y = np.asarray(sosfiltfilt(hp, np.asarray(rec.meas, float))[ctx.i0:ctx.i1], float)
        w = np.hanning(y.size)
        rec.cache[key] = (np.fft.rfftfreq(y.size, 1.0 / rec.fs), np.abs(np.fft.rfft((y - y.mean()) * w)) ** 2)
    return rec.cache[key]


def line_top_hz(rec) -> float:
    """Highest frequency at which a line is measured [Hz]: the compared band's top, or, where
    the record states its chain's corner (Record.chain_hz), the frequency whose ±LINE_BACKGROUND_REL
    neighbourhood ends a third of an octave below that corner (an 8th-order anti-alias
    Butterworth's |H|² is within 0.1 dB of 1 there), when that is higher. At high speed a short
    corrugation's line v/λ lies above the compared band (30 mm at 33 m/s: 1.1 kHz; world 2's
    a-corrugation-2, 34.1 mm, its validation line at 968.6 Hz above the 960 Hz band top): the
    surrogate is not compared there (no pinned–pinned mode), but the line needs no model."""
    hi = float(rec.bands[1][-1])
    ch = getattr(rec, "chain_hz", None)
    if not ch:
        return hi
    return max(hi, float(ch) * 2 ** (-1 / 3) / (1.0 + LINE_BACKGROUND_REL))


def line_spectrum(ctx: Ctx, rec, fc: float):
    """(f, P) in which the line at ``fc`` is measured, or None where it cannot be: the band-passed
    record's periodogram (:func:`periodogram`) where the line lies in the compared band and its
    neighbourhood does too (or no chain corner is stated); the chain's (:func:`wide_periodogram`)
    where the neighbourhood reaches above the band and fc ≤ :func:`line_top_hz`; None below the
    band or above that top."""
    lo, hi = float(rec.bands[0][0]), float(rec.bands[1][-1])
    if fc < lo:
        return None
    top = line_top_hz(rec)
    if fc * (1.0 + LINE_BACKGROUND_REL) > hi and top > hi and fc <= top:
        return wide_periodogram(ctx, rec)
    return periodogram(ctx, rec) if fc <= hi else None


def line_tolerance(fc_hz: float, duration_s: float) -> float:
    """Relative half-width within which a line at ``fc_hz`` counts as the same wavelength [-]:
    the agreement's tolerance max(2/(f_c·T), CORRUGATION_SCAN_REL) (:meth:`Corrugation.agree`;
    the fitted λ is known to 1/(f_c·T) from one record, the other record's line to as much)."""
    if fc_hz > 0 and duration_s > 0:
        return max(2.0 / (fc_hz * duration_s), CORRUGATION_SCAN_REL)
    return CORRUGATION_SCAN_REL


def prominence_db(f: np.ndarray, P: np.ndarray, fc: float, half_hz: float) -> tuple[float | None, float | None]:
    """(prominence [dB], frequency of the largest bin [Hz]) of a line near ``fc``: the largest
    periodogram bin within ±max(1.5 bins, ``half_hz``) of ``fc`` over the median of the bins
    within ±LINE_BACKGROUND_REL·fc outside that window and its Hann main lobe
    (LINE_HANN_LOBE_BINS). (None, None) where fewer than 10 background bins exist."""
    df = float(f[1] - f[0])
    hw = max(1.5 * df, half_hz)
    d = np.abs(f - fc)
    near = d <= hw
    bg = (d <= LINE_BACKGROUND_REL * fc) & (d > hw + LINE_HANN_LOBE_BINS * df)
    if not near.any() or bg.sum() < 10:
        return None, None
    i = int(np.flatnonzero(near)[np.argmax(P[near])])
    med = float(np.median(P[bg]))
    if not med > 0:
        return None, None
    return 10.0 * math.log10(max(float(P[i]), 1e-300) / med), float(f[i])


def bending_phase_speed(p, f_hz: float) -> float | None:
    """Phase speed ω/k of the propagating bending wave of the supported rail at ``f_hz`` [m/s]
    (the surrogate's Euler–Bernoulli rail on the discrete-seat support smeared over s,
    solvers/diagnosis/model.py: κ(ω) = K_sup/s − m_r ω², K_sup = K_p (K_b − ω² m_s) /
    (K_p + K_b − ω² m_s), stiffnesses real): k = (−κ/EI)^(1/4) where κ < 0; None below the
    track's cut-on (κ ≥ 0: no propagating wave, the response near-field only)."""
    w = 2 * math.pi * f_hz
    kb = p.k_b - w * w * p.m_s
    ksup = p.k_p * kb / (p.k_p + kb) if (p.k_p + kb) != 0 else math.inf
    kap = ksup / p.s - p.m_r * w * w
    if not (kap < 0 and math.isfinite(kap)):
        return None
    return w / (-kap / p.EI) ** 0.25


def doppler_lines(p, f0: float, v: float) -> list[float]:
    """The frequencies at which a fixed sensor sees a source of frequency ``f0`` moving at
    ``v`` along the rail [Hz]: f0 itself (the near field while the wheel is over the sensor) and,
    above the cut-on, the waves it radiates ahead and behind, Doppler-shifted to
    f0/(1 ∓ v/c) with c the bending wave's phase speed (:func:`bending_phase_speed`; first
    order Δω = k·v). On world 2's nominal track c = 367 m/s at 150 Hz, no wave at 200–290 Hz
    (the support's stop band), 1236 / 984 / 1031 / 1119 / 1370 m/s at 300 / 400 / 500 / 630 /
    1000 Hz: at 10–40 m/s v/c is 1–4 %, more than the line tolerance (0.5 %), so the line at v/λ
    is split (measured on world 2 TUNING/SEEN cases: h-corrugation-4, truth 41.27 mm, +7.4 / +11.3 dB
    at v/λ, +26.2 / +30.2 dB at its image behind, docs/diagnosis_world2.md)."""
    c = bending_phase_speed(p, f0)
    if c is None or not c > v:
        return [f0]
    return [f0, f0 / (1 - v / c), f0 / (1 + v / c)]


def image_sources(p, lam: float, v: float) -> list[float]:
    """The wavelengths λ0 of which a line at f = v/λ is a Doppler image (:func:`doppler_lines`):
    f = f0/(1 ∓ v/c), so λ0 = λ/(1 ∓ v/c), c the bending wave's phase speed at f (first order:
    c at f0 differs by ~v/(2c) relative, 0.05 % of λ0 at v/c = 3 %, a tenth of the line
    tolerance). Empty below the track's cut-on or where c ≤ v."""
    c = bending_phase_speed(p, v / lam)
    if c is None or not c > v:
        return []
    return [lam / (1 - v / c), lam / (1 + v / c)]


def passage_line(ctx: Ctx, lam: float) -> dict:
    """The line a corrugation of wavelength ``lam`` puts on this data set's rail record: at
    f_c = v/λ (v the reported speed), searched within ±line_tolerance·f_c; its prominence
    (:func:`prominence_db`), the wavelength its largest bin implies (v/f_peak), the nearest
    sleeper-passing harmonic n·v/s (s the scenario's spacing) and whether it lies within the
    line's window and the Hann main lobe of f_c (then the line cannot be told from the
    sleeper-passing line), and the prominence at 2·f_c (the corrugation's first harmonic; reported,
    not required: the contact filter and the rail's receptance may leave it below the rest)."""
    r = line_record(ctx)
    f, P = periodogram(ctx, r)
    T = (ctx.i1 - ctx.i0) / float(r.fs)
    df = float(f[1] - f[0])
    v = float(ctx.speed)
    fc = v / lam
    tol = line_tolerance(fc, T)
    s = float(r.fw.p.s)
    n = max(int(round(fc * s / v)), 1)
    fn = n * v / s
    spec = line_spectrum(ctx, r, fc)
    out = {"channel": r.fw.pa.location, "speed_m_s": v, "duration_s": T, "bin_hz": df, "f_hz": fc,
           "half_width_hz": max(1.5 * df, tol * fc), "in_band": spec is not None,
           "above_compared_band": bool(spec is not None and spec is not periodogram(ctx, r)),
           "sleeper_n": n, "sleeper_f_hz": fn,
           "at_sleeper_line": bool(abs(fc - fn) <= max(1.5 * df, tol * fc) + LINE_HANN_LOBE_BINS * df)}
    pr, fpk = prominence_db(*spec, fc, tol * fc) if spec is not None else (None, None)
    # the Doppler-shifted lines ahead/behind (reported; used where LINE_DOPPLER)
    dop = []
    for fd in doppler_lines(r.fw.p, fc, v)[1:]:
        sd = line_spectrum(ctx, r, fd)
        dop.append({"f_hz": fd, "prominence_db": (prominence_db(*sd, fd, tol * fd)[0] if sd is not None else None)})
    out["doppler"] = dop
    out["prominence_line_db"] = pr
    if LINE_DOPPLER and pr is not None:
        best = max([pr] + [d["prominence_db"] for d in dop if d["prominence_db"] is not None])
        pr = best
    out["prominence_db"] = pr
    out["peak_hz"] = fpk
    out["peak_wavelength_m"] = (v / fpk) if fpk else None
    sh = line_spectrum(ctx, r, 2 * fc)
    out["harmonic_prominence_db"] = (prominence_db(*sh, 2 * fc, tol * 2 * fc)[0] if sh is not None else None)
    return out


def line_evidence(lam: float, cal: Ctx, val: Ctx, threshold_db: float = LINE_MIN_PROMINENCE_DB) -> dict:
    """Whether the data show a corrugation of wavelength ``lam``: its line v/λ standing out
    of the rail channel's spectrum on BOTH data sets at that one λ.

    A corrugation excites the rail at v/λ on every passage, so two passages at speeds v1, v2
    give lines at f1/f2 = v1/v2 with one λ. Of the rest of the catalogue, a resonance (mount,
    P2, a sensor's corner) stays at one frequency; the sleeper-passing lines n·v/s also scale
    with v (refused here: at one of them the line cannot be told from the sleepers'); a speed
    error shifts every speed-scaled line together (the corrugation's λ then comes out × the
    speed factor, the cause is still there); a wheel flat's comb k·v/(2πR) scales with v too,
    but its lines are not placed at a known frequency (world 2's wheel radii are 2–12 % off
    the scenario's: at k ≥ 10 the comb's uncertainty exceeds its spacing), so it cannot be
    refused by frequency — the null below is measured on the flat cases too. A line that does
    not move (the two speeds' lines within each other's windows) is no evidence of the motion:
    refused.

    Returns {'passed', 'test' (in words), 'weaker_prominence_db', 'threshold_db',
    'passages': [passage_line(cal), passage_line(val)], ...}."""
    a, b = passage_line(cal, lam), passage_line(val, lam)
    out = {"basis": "line", "wavelength_m": lam, "threshold_db": threshold_db, "passages": [a, b]}
    proms = [p["prominence_db"] for p in (a, b)]
    moves = abs(a["f_hz"] - b["f_hz"]) > (a["half_width_hz"] + b["half_width_hz"]
                                           + LINE_HANN_LOBE_BINS * max(a["bin_hz"], b["bin_hz"]))
    out["moves"] = bool(moves)
    why = []
    if any(p is None for p in proms):
        out.update(passed=False, weaker_prominence_db=None,
                   test=f"line at v/λ ({1e3 * lam:.2f} mm): outside the compared band or too near its edge on a passage")
        return out
    weak = float(min(proms))
    out["weaker_prominence_db"] = weak
    sl = [p for p in (a, b) if p["at_sleeper_line"]]
    if sl:
        why.append(f"at the sleeper-passing harmonic n = {sl[0]['sleeper_n']} (s/n = {1e3 * float(cal.recs[0].fw.p.s) / sl[0]['sleeper_n']:.2f} mm)")
    if not moves:
        why.append("the two passages' lines do not move apart beyond their windows (speeds "
                   f"{a['speed_m_s']:.2f} / {b['speed_m_s']:.2f} m/s): a fixed line would look the same")
    ok = weak >= threshold_db and not why
    lines = ", ".join(f"{p['f_hz']:.1f} Hz at {p['speed_m_s']:.2f} m/s: {p['prominence_db']:+.1f} dB" for p in (a, b))
    out["passed"] = bool(ok)
    out["test"] = (f"line at v/λ = {1e3 * lam:.2f} mm on the {a['channel']} channel ({lines}; the line or its "
                   f"Doppler images, prominence over the median of the ±{100 * LINE_BACKGROUND_REL:.0f} % neighbourhood): weaker {weak:+.1f} dB "
                   f"{'>=' if weak >= threshold_db else '<'} {threshold_db:.1f} dB"
                   + ("; refused: " + "; ".join(why) if why else ""))
    return out


def line_scan(cal: Ctx, val: Ctx, lam_lo: float, lam_hi: float) -> dict:
    """The largest weaker-passage prominence any wavelength in [lam_lo, lam_hi] reaches
    (:func:`line_evidence`'s statistic, sleeper-passing harmonics and non-moving lines left
    out), on a grid of half the line tolerance: an upper bound, up to the grid, of what any
    corrugation fit on these data can show (a fit's window lies within the union of its two
    nearest grid points' windows; the two passages' maxima may come from different ones of
    them, and the ±10 % background median shifts by the quarter-tolerance offset)
    — the null of the claim basis where the cause is absent."""
    best = {"weaker_prominence_db": -math.inf, "wavelength_m": None}
    lam = lam_lo
    while lam <= lam_hi:
        e = line_evidence(lam, cal, val, math.inf)
        a = e["passages"][0]
        w = e.get("weaker_prominence_db")
        if (w is not None and e["moves"] and not any(p["at_sleeper_line"] for p in e["passages"])
                and w > best["weaker_prominence_db"]):
            best = {"weaker_prominence_db": w, "wavelength_m": lam,
                    "prominences_db": [p["prominence_db"] for p in e["passages"]]}
        lam *= 1.0 + 0.5 * line_tolerance(a["f_hz"], a["duration_s"])
    return best
