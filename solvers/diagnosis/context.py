"""The data a diagnosis compares: records, data sets, the surrogate's misfits, the roughness fit.

What every cause's evidence, fit and claim test read (:mod:`solvers.diagnosis.causes`), and what
the orchestrator (:mod:`solvers.diagnosis.core`) sets up: the measured records conditioned and
paired with their forward model (:class:`Record`), the calibration and validation data sets
(:class:`Ctx`), the misfits (time RMSD, band levels after the random-roughness fit, power
envelope, impact envelope), the random-roughness spectrum fitted to the measurement
(:func:`fit_roughness`), the residual impulses and the model's expected power.
Method: docs/diagnosis.md.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import signal

from solvers import signals
from solvers.diagnosis.inputs import DiagnosisInput
from solvers.diagnosis.model import Extension, Forward, Passage, _lru_get, _lru_put, chain_response, params_from

_ZI: dict = {}


def sosfiltfilt(sos, x):
    """``scipy.sosfiltfilt(sos, x)`` (1-D, odd padding of the default length), with the
    filter's steady-state initial conditions (``sosfilt_zi``) computed once per filter: the
    diagnosis filters thousands of model runs with a handful of filters, and sosfilt_zi (a
    companion-matrix solve per section) was 40 % of scipy's cost. Same operations in the
    same order, so the same numbers (tests/diagnosis/test_causes.py checks it)."""
    sos = np.asarray(sos, float)
    x = np.asarray(x, float)
    key = sos.tobytes()
    zi = _ZI.get(key)
    if zi is None:
        if len(_ZI) > 64:
            _ZI.clear()
        zi = _ZI[key] = signal.sosfilt_zi(sos)
    ns = sos.shape[0]
    ntaps = 2 * ns + 1 - min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    edge = 3 * ntaps
    if x.ndim != 1 or x.shape[0] <= edge:
        return signal.sosfiltfilt(sos, x)
    # odd extension (scipy.signal._arraytools.odd_ext)
    ext = np.concatenate((2 * x[0] - x[edge:0:-1], x, 2 * x[-1] - x[-2:-(edge + 2):-1]))
    y, _ = signal.sosfilt(sos, ext, zi=zi * ext[0])
    y, _ = signal.sosfilt(sos, y[::-1], zi=zi * y[-1])
    return y[::-1][edge:-edge]


#: The waveform view (time RMSD) judges a spectral cause only where the nominal model's
#: validation RMSD is below this [-]: there it predicts a part of the waveform.
WAVEFORM_KNOWN_RMSD = 0.9

# --------------------------------------------------------------------------- data context
@dataclass
class Record:
    """One record of one passage with its forward model and misfit windows."""

    fw: Forward
    meas_bp: np.ndarray          # band-passed measurement [m/s²]
    meas: np.ndarray             # raw measurement [m/s²]
    fs: float
    sos: np.ndarray              # band-pass used on both sides
    bands: tuple                 # (f_lo, f_hi) arrays of the 1/6-octave bands [Hz]
    kappa_survey: float | None = None   # survey's cut-off wavenumber [cycles/m] (None: no survey)
    t_known: bool = False        # first-axle time from a wheel detector (not from alignment)
    cache: dict = field(default_factory=dict)   # spectra reused across the runs of a fit
    #: the recording chain's corner as the scenario states it (the sensor's bandwidth; 0.4 fs,
    #: a data logger's usual anti-alias corner, where none is stated), not above 0.4 × this
    #: record's rate [Hz]: up to there a line can be measured in the record (the corrugation's
    #: line evidence above the compared band, causes/corrugation.line_spectrum)
    chain_hz: float | None = None

    def rand_weight(self, kappa):
        """Share of the roughness power at wavenumber κ [cycles/m] that no survey gives [-]:
        1 without a survey; with one, 1 − |H|² of the survey's zero-phase low-pass
        (8th-order Butterworth, filtfilt: |H|² = 1/(1 + (κ/κ_c)^16)²)."""
        kappa = np.asarray(kappa, float)
        if self.kappa_survey is None:
            return np.ones_like(kappa)
        return 1.0 - 1.0 / (1.0 + (kappa / self.kappa_survey) ** 16) ** 2


@dataclass
class Ctx:
    """A calibration or validation data set: records and a sample window [i0, i1)."""

    recs: list
    i0: int
    i1: int
    speed: float
    t_first: float
    label: str
    partner: "Ctx | None" = None   # the other data set: its roughness spectrum shapes this one's


def channel_pair(recs):
    """(index of the sleeper record, index of the rail record) among ``recs`` (the first of
    each location), or None when the records lack one of the two: the pair whose transfer
    does not depend on the rail roughness (evidence.transfer_evidence, misfit 'transfer')."""
    loc = [r.fw.pa.location for r in recs]
    if "sleeper" in loc and "rail" in loc:
        return loc.index("sleeper"), loc.index("rail")
    return None


def _bands(f_min, f_max):
    edges = f_min * 2.0 ** (np.arange(0, 60) / 6.0)
    edges = edges[edges <= f_max * 1.0001]
    return edges[:-1], edges[1:]


def _band_power(P, f, bands):
    """Mean of ``P`` over the bins of each band [lo, hi) of the ascending frequencies ``f``; a
    band with no bin takes its nearest bin(s) to the band centre. The bins of a band are a
    contiguous slice (``f`` is sorted), so no mask over all bins is built per band."""
    lo, hi = bands
    i0 = np.searchsorted(f, lo, side="left")
    i1 = np.searchsorted(f, hi, side="left")
    # the sums over [i0, i1) of every band at once (even places of the reduction; a zero
    # appended so that i1 = len(P) is a valid index)
    cnt = i1 - i0
    sums = np.add.reduceat(np.append(P, 0.0), np.stack([i0, i1], axis=1).ravel())[0::2]
    out = sums / np.maximum(cnt, 1)
    for i in np.flatnonzero(cnt <= 0):
        c = math.sqrt(lo[i] * hi[i])
        m = np.abs(f - c) == np.min(np.abs(f - c))
        out[i] = np.mean(P[m])
    return out


@functools.lru_cache(maxsize=16)
def _hann(n: int) -> np.ndarray:
    """``np.hanning(n)``, read-only and cached by length (the periodogram of every model run
    built it again)."""
    w = np.hanning(n)
    w.setflags(write=False)
    return w


def _periodogram(x, fs):
    """Hann-windowed periodogram (f [Hz], |X|² [arbitrary, consistent])."""
    w = _hann(x.size)
    return np.fft.rfftfreq(x.size, 1 / fs), np.abs(np.fft.rfft(x * w)) ** 2


def _band_levels(x, fs, bands):
    """1/6-octave band levels [dB, arbitrary reference]: the periodogram averaged per band."""
    f, P = _periodogram(x, fs)
    return 10 * np.log10(_band_power(P, f, bands) + 1e-30)


def _chain_gain2(f, ext: Extension, location: str | None = None):
    """|H(f)|² of the recording chain and resonance factors of ``ext`` on a channel at
    ``location`` (model.chain_response)."""
    return np.abs(chain_response(f, ext, location)) ** 2


#: Entries of a record's cache of spectra (least-recently-used beyond it; a clear-all at 200
#: also dropped the measured levels and every misfit's entry in the middle of a fit).
RECORD_CACHE = 200


def _measured_levels(r, ctx):
    key = ("Lm", ctx.i0, ctx.i1)
    if key not in r.cache:
        r.cache[key] = _band_levels(r.meas_bp[ctx.i0:ctx.i1], r.fs, r.bands)
    return r.cache[key]


def _model_levels(r, ctx, ext: Extension):
    """Model band levels; the chain factors are applied to the cached pre-chain spectrum."""
    pre = replace(ext, sensor_fc=None, resonance=None)
    key = ("P", ctx.i0, ctx.i1, repr(pre))
    fP = _lru_get(r.cache, key)
    if fP is None:
        sim_bp = sosfiltfilt(r.sos, r.fw.run(pre))
        fP = _periodogram(sim_bp[ctx.i0:ctx.i1], r.fs)
        _lru_put(r.cache, key, fP, RECORD_CACHE)
    f, P = fP
    if ext.sensor_fc is not None or ext.resonance is not None:
        P = P * _chain_gain2(f, ext, r.fw.pa.location)
    return 10 * np.log10(_band_power(P, f, r.bands) + 1e-30)


#: Random roughness (the part of the rail's irregularity no survey resolves): realisations
#: averaged for its expected band power, their seeds, and the spacing of the knots of its
#: fitted spectrum in log10 of the wavenumber [decades] (0.25: a resonance of ζ ≤ 0.1 is
#: narrower than a knot interval, and is not absorbed into the roughness).
N_ROUGH = 2
ROUGH_SEED = 7001
KNOT_DECADES = 0.25
#: Scale of the robust (pseudo-Huber) spectral misfit [dB]: quadratic below, linear above.
SPECTRUM_HUBER_DB = 3.0

#: Sleeper-passing harmonics k·v/s (k = 1…) whose bands are left out where the model's own
#: deterministic line dominates them (fit_roughness).
SLEEPER_HARMONICS = 4
#: Weight pulling an implausible roughness knot back to the plausible band [-] (dB²).
ROUGH_PLAUSIBLE = 30.0
#: Weight of the shape prior from the calibration data's roughness [-] (per knot interval, in
#: dB² against the band residuals): strong, the rail is the same.
ROUGH_SHAPE = 10.0
#: Weight of the second-difference penalty on the roughness spectrum [-] (per knot, in dB²
#: against the band residuals): keeps the spectrum smooth where bands are few.
ROUGH_SMOOTH = 0.5
#: Huber scale of the roughness fit's reweighting [dB]: a narrow peak the roughness must not follow.
ROUGH_HUBER_DB = 3.0


def _white_power(r, ctx, ext: Extension):
    """(f, P): periodogram of the response to white roughness (``model.S_WHITE``) over the
    context window, averaged over ``N_ROUGH`` realisations, band-passed as the measurement,
    before the chain factors, times the survey's share ``r.rand_weight(f/v)`` (1 without a
    survey; → 0 at wavelengths the survey resolves, whose response is deterministic)."""
    pre = Extension(speed=ext.speed, t_first=ext.t_first, ballast_factor=ext.ballast_factor,
                    damping_factor=ext.damping_factor, unsprung_factor=ext.unsprung_factor)
    key = ("W", ctx.i0, ctx.i1, repr(pre))
    out = _lru_get(r.cache, key)
    if out is None:
        P = 0.0
        for k in range(N_ROUGH):
            a = sosfiltfilt(r.sos, r.fw.random_run(pre, ROUGH_SEED + k))
            f, Pk = _periodogram(a[ctx.i0:ctx.i1], r.fs)
            P = P + Pk / N_ROUGH
        v = ext.speed if ext.speed is not None else ctx.speed
        out = (f, P * r.rand_weight(f / v))
        _lru_put(r.cache, key, out, RECORD_CACHE)
    return out


def _band_terms(r, ctx, ext: Extension):
    """(measured, deterministic model, white-roughness model) band powers of record r."""
    Pm = 10 ** (_measured_levels(r, ctx) / 10)
    Pd = 10 ** (_model_levels(r, ctx, ext) / 10)
    f, Pw = _white_power(r, ctx, ext)
    if ext.sensor_fc is not None or ext.resonance is not None:
        Pw = Pw * _chain_gain2(f, ext, r.fw.pa.location)
    return Pm, Pd, _band_power(Pw, f, r.bands) + 1e-300


def fit_roughness(ctx: Ctx, ext: Extension, use_partner: bool = True) -> dict:
    """Roughness spectrum that, with ``ext``, explains the measured band levels of ``ctx``.

    The wavelengths the survey does not resolve (all of them without a survey) are a random
    process: their response is predicted in expectation, E|A(f)|² = S(f/v)·P_w(f)/S_WHITE with
    P_w the response to a white roughness. S(κ) is not known, so it is estimated from the
    measurement itself: log10 S is piecewise linear in log10 κ (knots every ``KNOT_DECADES``,
    shared by every channel of the passage: the same rail under the same wheels), fitted in dB
    to the measured power left after the deterministic part, by iteratively reweighted least
    squares (Huber, 3 dB) with a second-difference penalty. What a *smooth* roughness
    spectrum under every channel cannot explain — a narrow resonance, a channel ratio (the
    sleeper/rail transfer is independent of the roughness), a chain low-pass — is left in the
    residual, and that is the evidence the spectral causes are judged on.

    Returns {'levels': per-record model band levels [dB], 'resid': per-record residuals [dB],
    'kappa', 'log_s' (knots), 'S_band': per-record roughness PSD at the band centres [m³]}.
    """
    # the same fit is asked for again and again (a cause's 'before' misfits, the spectrum and
    # transfer views of one model, the partner's fit inside every fit of the other data set):
    # memoised on the first record, keyed by everything it reads (the records, the window,
    # the speed, the model, the partner); its arrays read-only, so that no caller changes it
    pr = ctx.partner if use_partner else None
    key = ("RF", tuple(map(id, ctx.recs)), ctx.i0, ctx.i1, ctx.speed, repr(ext),
           None if pr is None else (tuple(map(id, pr.recs)), pr.i0, pr.i1, pr.speed))
    r0 = ctx.recs[0]
    out = _lru_get(r0.cache, key)
    if out is None:
        out = _fit_roughness(ctx, ext, use_partner)
        for v in out.values():
            for a in (v if isinstance(v, list) else [v]):
                a.setflags(write=False)
        _lru_put(r0.cache, key, out, RECORD_CACHE)
    return {k: (list(v) if isinstance(v, list) else v) for k, v in out.items()}


def _fit_roughness(ctx: Ctx, ext: Extension, use_partner: bool) -> dict:
    """:func:`fit_roughness` (not memoised)."""
    from solvers.diagnosis.model import S_WHITE
    v = ext.speed if ext.speed is not None else ctx.speed
    terms = [_band_terms(r, ctx, ext) for r in ctx.recs]
    kap = [np.sqrt(r.bands[0] * r.bands[1]) / v for r in ctx.recs]
    lk = np.log10(np.concatenate(kap))
    lo, hi = float(lk.min()), float(lk.max())
    nk = max(2, int(math.ceil((hi - lo) / KNOT_DECADES)) + 1)
    knots = np.linspace(lo, hi, nk)
    A = np.zeros((lk.size, nk))
    j = np.clip(np.searchsorted(knots, lk, side="right") - 1, 0, nk - 2)
    u = (lk - knots[j]) / (knots[j + 1] - knots[j])
    A[np.arange(lk.size), j] = 1 - u
    A[np.arange(lk.size), j + 1] = u
    Pm = np.concatenate([t[0] for t in terms])
    Pd = np.concatenate([t[1] for t in terms])
    Pw = np.concatenate([t[2] for t in terms])
    Lm = 10 * np.log10(Pm)
    # which bands can tell the roughness: the survey's share of the wavelength (rand_weight)
    share = np.concatenate([r.rand_weight(kk) for r, kk in zip(ctx.recs, kap)])
    live = share > 0.01
    D2 = np.diff(np.eye(nk), 2, axis=0) if nk >= 3 else np.zeros((0, nk))
    y = np.where(live, 10 * np.log10(np.maximum(Pm - Pd, 0.1 * Pm) / Pw), 0.0)
    y0 = float(np.median(y[live])) if live.any() else 0.0
    # a faint pull of every knot to the median level keeps knots no band constrains finite
    R = 1e-3 * np.eye(nk)
    # each data set's roughness has the *shape* of the other's, fitted alone (the same rail: the
    # slopes between knots, where the two overlap in wavenumber; the level is free, another
    # train has other wheels): a smooth roughness can then no longer absorb a feature fixed in
    # frequency — a chain low-pass, a resonance, a track resonance shifted by the stiffness —
    # which lands at another wavenumber at another speed. The roughness is a nuisance both
    # data sets inform; a cause's own parameters are still fitted on the calibration data's
    # residual alone and its gain measured on the validation data's.
    Sh, bsh = np.zeros((0, nk)), np.zeros(0)
    if use_partner and ctx.partner is not None:
        pr = ctx.partner
        e_p = replace(ext, speed=None if ext.speed is None else pr.speed * ext.speed / ctx.speed,
                      t_first=None)
        rp = fit_roughness(pr, e_p, use_partner=False)
        lkp = np.log10(rp["kappa"])
        lsp = rp["log_s"] - 10 * math.log10(S_WHITE)
        rows, rhs = [], []
        for j in range(nk - 1):
            if lkp[0] - 1e-9 <= knots[j] and knots[j + 1] <= lkp[-1] + 1e-9:
                row = np.zeros(nk)
                row[j], row[j + 1] = -1.0, 1.0
                rows.append(row)
                rhs.append(float(np.interp(knots[j + 1], lkp, lsp) - np.interp(knots[j], lkp, lsp)))
        if rows:
            Sh = math.sqrt(ROUGH_SHAPE) * np.array(rows)
            bsh = math.sqrt(ROUGH_SHAPE) * np.array(rhs)
    w = np.where(live, share, 0.0)
    c = np.full(nk, y0)
    # plausibility: a knot whose roughness level leaves the plausible band is pulled back to
    # its edge (a hinge, by reweighting): else the roughness compensates anything — a 43 Hz
    # fourth-order "chain" with a rail 100 dB rougher above it
    kap_k = 10 ** knots
    to_c = 10 * np.log10(kap_k * (2 ** (1 / 12) - 2 ** (-1 / 12)) / 1e-12) + 10 * math.log10(2) + 10 * math.log10(S_WHITE)
    lo_db, hi_db = plausible_roughness_db(1 / kap_k)
    c_lo, c_hi = lo_db - to_c, hi_db - to_c
    P, bp = np.zeros((0, nk)), np.zeros(0)
    for _ in range(5):
        M = np.vstack([A * np.sqrt(w)[:, None], math.sqrt(ROUGH_SMOOTH) * D2, R, Sh, P])
        b = np.concatenate([y * np.sqrt(w), np.zeros(D2.shape[0]), 1e-3 * np.full(nk, y0), bsh, bp])
        c = np.linalg.lstsq(M, b, rcond=None)[0]
        over, under = c > c_hi, c < c_lo
        rows = np.flatnonzero(over | under)
        P = np.zeros((rows.size, nk))
        P[np.arange(rows.size), rows] = math.sqrt(ROUGH_PLAUSIBLE)
        bp = math.sqrt(ROUGH_PLAUSIBLE) * np.where(over[rows], c_hi[rows], c_lo[rows])
        Lmod = 10 * np.log10(Pd + Pw * 10 ** (A @ c / 10))
        res = Lm - Lmod
        # Huber weights (3 dB): a narrow peak the roughness must not follow
        hub = np.where(np.abs(res) > ROUGH_HUBER_DB, ROUGH_HUBER_DB / np.maximum(np.abs(res), 1e-9), 1.0)
        w = np.where(live, share, 0.0) * hub
    Lmod = 10 * np.log10(Pd + Pw * 10 ** (A @ c / 10))
    res = Lm - Lmod
    # sleeper-passing harmonics k·v/s the surrogate carries itself: its smeared support turns
    # the discrete seats into an equivalent irregularity whose lines are 15–25 dB off against
    # a discrete-support model (truth world 1, control passages); where that deterministic
    # line dominates the model's band, the band says nothing about a cause and is left out
    out_sp = np.zeros(lk.size, bool)
    i = 0
    s_sp = ctx.recs[0].fw.p.s
    for r in ctx.recs:
        lo_b, hi_b = r.bands
        for kh in range(1, SLEEPER_HARMONICS + 1):
            fk = kh * v / s_sp
            m = (lo_b <= fk) & (fk < hi_b)
            out_sp[i:i + lo_b.size] |= m
        i += lo_b.size
    out_sp &= Pd > Pw * 10 ** (A @ c / 10)
    res[out_sp] = 0.0
    # bands the deterministic model carries (a fine survey's wavelengths) keep the level
    # offset removed, as before: a broadband offset there is model-form error, not a cause
    det = (share < 0.5) & ~out_sp
    if det.any():
        res[det] -= float(np.mean(res[det]))
    out = {"levels": [], "resid": [], "S_band": [], "kappa": 10 ** knots, "left_out": out_sp,
           "log_s": c + 10 * math.log10(S_WHITE)}
    i = 0
    for r, kk in zip(ctx.recs, kap):
        nb = kk.size
        out["levels"].append(Lmod[i:i + nb])
        out["resid"].append(res[i:i + nb])
        out["S_band"].append(S_WHITE * 10 ** (A[i:i + nb] @ c / 10))
        i += nb
    return out


#: Envelope misfit: 50 ms power envelopes compared every ENV_STEP_S where the train is there
#: (expected power above 1e-3 of its peak), lags searched ±ENV_MAX_LAG_S when the first-axle
#: time is not measured.
ENV_STEP_S = 0.02
ENV_MAX_LAG_S = 0.3


def envelope_terms(ctx: Ctx, ext: Extension):
    """(lag [s], per-record dB residual of the power envelope) of ``ext`` against the data,
    the expectation from the deterministic response and the fitted random roughness; with an
    unmeasured first-axle time the best lag (one for all records) is applied."""
    key = ("ENV", ctx.i0, ctx.i1, repr(ext))
    r0 = ctx.recs[0]
    if key in r0.cache:
        return r0.cache[key]
    rf = fit_roughness(ctx, ext)
    pw = expected_power(ctx, ext, rf)
    fs = r0.fs
    step = max(int(ENV_STEP_S * fs), 1)
    e0 = max(ctx.i0, int(0.15 * fs))
    e1 = min(ctx.i1, r0.fw.pa.n - int(0.15 * fs))
    lm = [10 * np.log10(pm + 1e-30) for pm, _ in pw]
    le = [10 * np.log10(pe + 1e-30) for _, pe in pw]
    mask = [pe > 1e-3 * float(np.max(pe[e0:e1])) for _, pe in pw]
    def at(L):
        parts = []
        for a, b, m in zip(lm, le, mask):
            i = np.arange(e0, e1, step)
            j = i - L
            ok = (j >= 0) & (j < b.size)
            i, j = i[ok], j[ok]
            keep = m[j]
            d = a[i][keep] - b[j][keep]
            parts.append(d - float(np.mean(d)) if d.size else d)
        return float(sum(np.sum(d * d) for d in parts) / max(sum(d.size for d in parts), 1)), L, parts

    best = at(0)
    if not r0.t_known:
        # coarse (half a comparison step), then fine (1 ms) around the best lag
        ml = int(ENV_MAX_LAG_S * fs)
        coarse = max(step // 2, 1)
        best = min((at(L) for L in range(-ml, ml + 1, coarse)), key=lambda z: z[0])
        fine = max(int(0.001 * fs), 1)
        best = min((at(L) for L in range(best[1] - coarse, best[1] + coarse + 1, fine)), key=lambda z: z[0])
    out = (best[1] / fs, best[2])
    r0.cache[key] = out
    return out


#: Impact misfit: power envelopes of the residual band above IMPACT_HP_HZ in IMPACT_TAU_S
#: windows, measured against expected (deterministic response² + the random roughness's
#: expectation), compared in dB every IMPACT_TAU_S/2 where the train is there. An impact the
#: model puts at the right time (to a few ms) and of the right size lowers it; its waveform,
#: which the unknown roughness under the impact blurs, need not match.
IMPACT_HP_HZ = 150.0
IMPACT_TAU_S = 0.01


def high_passed_model(r, ext: Extension, rf: dict, v: float):
    """(high-pass sos, deterministic response, mean square of the random one) of record ``r``
    above IMPACT_HP_HZ, band-passed as the measurement: ``ext``'s response, and that of the
    random roughness whose spectrum ``rf`` fitted (:func:`fit_roughness`), over N_ROUGH
    realisations of the model without its defects (a smooth rail's expected power)."""
    fs = r.fs
    hp = signal.butter(4, min(IMPACT_HP_HZ, 0.4 * fs) / (fs / 2), "highpass", output="sos")
    det = sosfiltfilt(hp, sosfiltfilt(r.sos, r.fw.run(ext)))
    shape = shape_from(rf, r, r.fw.f, v)
    plain = replace(ext, flats=(), joints=(), corrugation=(), hanging=None)
    rnd = 0.0
    for k in range(N_ROUGH):
        a = sosfiltfilt(hp, sosfiltfilt(r.sos, r.fw.random_run(plain, ROUGH_SEED + k, shape)))
        rnd = rnd + a * a / N_ROUGH
    return hp, det, rnd


#: Channel transfer (docs/diagnosis.md "Channel transfer"): the Welch resolution aimed at [Hz]
#: (a mount of ζ = 0.02 at 150 Hz has a half-power width of 2ζf = 6 Hz), the coherence below
#: which a bin says nothing about the transfer (γ² = 0.5: the H1 estimate's random error is
#: √((1 − γ²)/(2γ² n_d)) ≈ 0.1 of |H| with n_d ≈ 50 averages).
TRANSFER_DF_HZ = 5.0
TRANSFER_MIN_COHERENCE = 0.5


def measured_transfer(num, den, fs, nperseg=None):
    """(f [Hz], 20 log10 |H1| [dB], γ² [-]) of channel ``num`` over channel ``den``: the H1
    estimate S_den,num / S_den,den (Welch, Hann, 50 % overlap; Bendat & Piersol, Random Data,
    4th ed., §9.2), unbiased by noise on ``num``. Both channels see the same rail roughness
    under the same wheels, so the roughness's unknown spectrum cancels in H."""
    if nperseg is None:
        nperseg = int(2 ** round(math.log2(fs / TRANSFER_DF_HZ)))
    nperseg = min(nperseg, len(den))
    f, Pdd = signal.welch(den, fs, nperseg=nperseg)
    _, Pnn = signal.welch(num, fs, nperseg=nperseg)
    _, Pdn = signal.csd(den, num, fs, nperseg=nperseg)
    coh = np.abs(Pdn) ** 2 / np.maximum(Pdd * Pnn, 1e-300)
    return f, 20 * np.log10(np.abs(Pdn) / np.maximum(Pdd, 1e-300) + 1e-30), coh


def model_transfer_db(rs, rr, ctx: Ctx, ext: Extension, f) -> np.ndarray:
    """The model's sleeper/rail transfer [dB] on the Welch frequencies ``f`` (bins of their
    spacing): the two records' expected powers under a white roughness over ``ctx``'s window
    (:func:`_white_power`) times their chain factors, band-averaged into the bins. The transfer
    of the surrogate, which depends on the track, not on the roughness."""
    df = float(f[1] - f[0])
    bins = (np.maximum(f - df / 2, 0.0), f + df / 2)
    pm = []
    for r in (rs, rr):
        fw_, Pw = _white_power(r, ctx, ext)
        pm.append(_band_power(Pw * _chain_gain2(fw_, ext, r.fw.pa.location), fw_, bins))
    return 10 * np.log10((pm[0] + 1e-300) / (pm[1] + 1e-300))


def _impact_vectors(ctx: Ctx, ext: Extension):
    key = ("IMP", ctx.i0, ctx.i1, repr(ext))
    r0 = ctx.recs[0]
    if key in r0.cache:
        return r0.cache[key]
    rf = fit_roughness(ctx, ext)
    v = ext.speed if ext.speed is not None else ctx.speed
    parts = []
    for r in ctx.recs:
        fs = r.fs
        n = max(int(IMPACT_TAU_S * fs), 1)
        box = np.ones(n) / n
        hp, det, rnd = high_passed_model(r, ext, rf, v)
        pe = np.convolve(det * det + rnd, box, mode="same")
        pm = np.convolve(sosfiltfilt(hp, r.meas_bp) ** 2, box, mode="same")
        e0 = max(ctx.i0, int(0.15 * fs))
        e1 = min(ctx.i1, r.fw.pa.n - int(0.15 * fs))
        i = np.arange(e0, e1, max(n // 2, 1))
        keep = pe[i] > 1e-3 * float(np.max(pe[e0:e1]))
        d = 10 * np.log10((pm[i][keep] + 1e-30) / (pe[i][keep] + 1e-30))
        parts.append(d - float(np.median(d)) if d.size else d)
    r0.cache[key] = parts
    return parts


def misfit_vectors(ctx: Ctx, ext: Extension, kind: str):
    """Residual vector of the chosen misfit over the context window (all records)."""
    if kind == "impact":
        parts = _impact_vectors(ctx, ext)
        return np.concatenate([d / math.sqrt(max(d.size, 1)) for d in parts]) / math.sqrt(len(ctx.recs))
    if kind == "envelope":
        _, parts = envelope_terms(ctx, ext)
        return np.concatenate([d / math.sqrt(max(d.size, 1)) for d in parts]) / math.sqrt(len(ctx.recs))
    if kind == "spectrum":
        rf = fit_roughness(ctx, ext)
        # pseudo-Huber in dB (scale SPECTRUM_HUBER_DB): a band or two that no cause explains
        # (world 1's sleeper-passing notch: 16–23 dB) must not decide where a resonance goes;
        # each residual d becomes sign(d)·√ρ(d), so sums of squares are sums of ρ
        c = SPECTRUM_HUBER_DB
        out = []
        for d in rf["resid"]:
            rho = 2 * c * c * (np.sqrt(1 + (d / c) ** 2) - 1)
            out.append(np.sign(d) * np.sqrt(rho) / math.sqrt(d.size))
        return np.concatenate(out) / math.sqrt(len(ctx.recs))
    if kind == "transfer":
        pair = channel_pair(ctx.recs)
        if pair is None:
            raise ValueError("misfit 'transfer' needs a sleeper and a rail channel; the records have "
                             f"{[r.fw.pa.location for r in ctx.recs]}")
        rf = fit_roughness(ctx, ext)
        i, j = pair
        # the log-ratio of the two channels' band levels against the model's: the roughness
        # (the same rail under the same wheels) cancels; a band either channel leaves out
        # (a sleeper-passing line) is left out, and the mean (a channel's sensitivity) removed
        nb = [r.bands[0].size for r in ctx.recs]
        off = np.concatenate([[0], np.cumsum(nb)])
        out_i = rf["left_out"][off[i]:off[i + 1]]
        out_j = rf["left_out"][off[j]:off[j + 1]]
        d = rf["resid"][i] - rf["resid"][j]
        keep = ~(out_i | out_j)
        d = np.where(keep, d - float(np.mean(d[keep])) if keep.any() else d, 0.0)
        c = SPECTRUM_HUBER_DB
        rho = 2 * c * c * (np.sqrt(1 + (d / c) ** 2) - 1)
        return np.sign(d) * np.sqrt(rho) / math.sqrt(d.size)
    parts = []
    for r in ctx.recs:
        w = slice(ctx.i0, ctx.i1)
        sim_bp = sosfiltfilt(r.sos, r.fw.run(ext))
        m = r.meas_bp[w]
        parts.append((m - sim_bp[w]) / math.sqrt(np.sum(m * m)))
    return np.concatenate(parts) / math.sqrt(len(ctx.recs))


def misfit(ctx: Ctx, ext: Extension, kind: str) -> float:
    """'time': RMSD of paper 000 eq 24 [-]; 'spectrum': RMS band-level difference [dB];
    'transfer': RMS difference of the sleeper/rail band-level ratio, measured against modelled,
    after the same roughness fit, its mean removed [dB] (needs the two channels).

    The spectral misfit compares the 1/6-octave band levels after the random roughness's
    spectrum has been fitted to them (:func:`fit_roughness`): what is left is what a smooth
    roughness spectrum under every channel cannot explain. In bands the deterministic model
    carries (a fine survey's wavelengths) the mean level difference is removed (a broadband
    offset is the surrogate's model-form error, no cause). The time misfit keeps the levels.
    """
    v = misfit_vectors(ctx, ext, kind)
    return float(math.sqrt(np.sum(v * v)))


# --------------------------------------------------------------------------- set-up
#: The records are cut to the train's passage plus PASSAGE_MARGIN_S each side, and resampled
#: to about DECIMATE_TO × f_max when their rate is higher: the model's cost grows with the
#: samples, and what lies outside the passage is not compared. (2.56 × f_max was tried: the
#: impulses lose their content above 1.3 kHz and a flat's impact gain fell from 13 % to 4 %.)
PASSAGE_MARGIN_S = 0.75
DECIMATE_TO = 5.12


def passage_window(mp, p) -> tuple[float, float] | None:
    """(t_start, t_end) [s] of the train's passage in the records, or None (keep all).

    From the wheel detector's first-axle time and the reported speed when given; else from
    the records' own 50 ms RMS envelope (where it exceeds 5 % of its peak), widened by the
    train's length over the reported speed's uncertainty. Margins of PASSAGE_MARGIN_S."""
    rec = mp.records[0]
    L = float(max(p.axles)) if p.axles else 0.0
    v = mp.reported_speed
    if mp.first_axle_time is not None:
        a, b = mp.first_axle_time, mp.first_axle_time + L / v
    else:
        x = np.asarray(rec.data, float) - float(np.mean(rec.data))
        n = max(int(0.05 * rec.fs), 1)
        env = np.sqrt(np.convolve(x * x, np.ones(n) / n, mode="same"))
        hot = np.flatnonzero(env > 0.05 * float(np.max(env)))
        if hot.size == 0:
            return None
        a, b = rec.t0 + hot[0] / rec.fs, rec.t0 + hot[-1] / rec.fs
        # a reported speed 30 % off still keeps every axle inside
        b = max(b, a + 1.3 * L / v)
    return a - PASSAGE_MARGIN_S, b + PASSAGE_MARGIN_S


def _condition(rec, f_max: float, window):
    """(samples, fs, t0) of a record cut to ``window`` and resampled (polyphase FIR,
    scipy.signal.resample_poly) to about DECIMATE_TO × f_max when its rate is higher."""
    from fractions import Fraction
    x = np.asarray(rec.data, float)
    fs, t0 = float(rec.fs), float(rec.t0)
    if window is not None:
        i0 = max(int(math.floor((window[0] - t0) * fs)), 0)
        i1 = min(int(math.ceil((window[1] - t0) * fs)), x.size)
        if i1 - i0 >= int(1.0 * fs):
            x, t0 = x[i0:i1], t0 + i0 / fs
    target = DECIMATE_TO * f_max
    if fs > 1.25 * target:
        fr = Fraction(target / fs).limit_denominator(64)
        if 0 < fr < 1:
            x = signal.resample_poly(x, fr.numerator, fr.denominator)
            fs = fs * fr.numerator / fr.denominator
    return x, fs, t0


def make_contexts(inp: DiagnosisInput, progress=None):
    nom = inp.nominal
    opt = inp.options
    p = params_from(nom, opt.rail_beam)
    sens = {s.name: s for s in nom.sensors}
    per_passage = []
    for ip, mp in enumerate(inp.passages):
        recs = []
        t_first = mp.first_axle_time
        prof = mp.rail_profile
        px, pz = (None, None) if prof is None else _smooth_profile(prof)
        f_hi = opt.f_max
        # a survey gives the rail's waveform only down to ~3 of its spacings (_smooth_profile);
        # shorter wavelengths are treated as random roughness whose spectrum is estimated from
        # the measurement (fit_roughness): any spacing works, a coarse one just leaves more of
        # the band to the random part
        kappa_s = None if px is None else 1.0 / (3.0 * float(np.median(np.diff(px))))
        window = passage_window(mp, p)
        for rec in mp.records:
            s = sens[rec.channel]
            meas, fs, t0 = _condition(rec, f_hi, window)
            sos = signal.butter(4, [opt.f_min, f_hi], "bandpass", fs=fs, output="sos")
            pa = Passage(fs=fs, n=meas.size, t0=t0, speed=mp.reported_speed,
                         t_first=t_first if t_first is not None else t0,
                         sensor_x=s.x, location=s.location,
                         profile_x=px, profile_z=pz)
            recs.append(Record(Forward(p, pa), sosfiltfilt(sos, meas), meas, fs, sos,
                               _bands(max(opt.f_min, 30.0), f_hi), kappa_s, t_first is not None,
                               chain_hz=min(float(s.bandwidth) if s.bandwidth else 0.4 * float(rec.fs), 0.4 * fs)))
        if t_first is None:
            t_first = _align_first_axle(recs[0], mp.reported_speed)
            for r in recs:
                r.fw = Forward(p, replace(r.fw.pa, t_first=t_first))
            # refine on the power envelope with the expected random-roughness response: the
            # band-passed nominal model alone has little but the quasi-static term to align
            lag, _ = envelope_terms(Ctx(recs, 0, recs[0].fw.pa.n, mp.reported_speed, t_first, "align"), Extension())
            if lag:
                t_first = t_first - lag
                for r in recs:
                    r.fw = Forward(p, replace(r.fw.pa, t_first=t_first))
                    r.cache.clear()
        per_passage.append((recs, mp.reported_speed, t_first))
    return p, per_passage


def _smooth_profile(prof):
    """Surveyed profile on a uniform grid, low-passed at 3 survey spacings of wavelength.

    Shorter wavelengths in a survey are noise and aliasing, not rail (Nyquist at 2 spacings,
    with margin for the probe's own averaging).
    """
    x = np.asarray(prof.position, float)
    z = np.asarray(prof.elevation, float)
    dx = float(np.median(np.diff(x)))
    xu = np.arange(x[0], x[-1] + 0.5 * dx, dx)
    zu = np.interp(xu, x, z)
    if xu.size > 27:
        sos = signal.butter(8, 1 / (3 * dx), fs=1 / dx, output="sos")
        zu = sosfiltfilt(sos, zu)
    return xu, zu


def envelope(x, fs, tau=0.05):
    n = max(int(tau * fs), 1)
    return np.sqrt(np.convolve(x * x, np.ones(n) / n, mode="same"))


def _align_first_axle(rec: Record, speed: float) -> float:
    """First-axle time by cross-correlating measured and modelled envelopes [s]."""
    pa = rec.fw.pa
    t_ref = pa.t0 + 0.5 * pa.n / pa.fs
    fw = Forward(rec.fw.p, replace(pa, t_first=t_ref))
    sim = sosfiltfilt(rec.sos, fw.run(Extension()))
    em, es = envelope(rec.meas_bp, pa.fs), envelope(sim, pa.fs)
    lag, _, _ = signals.align(em, es, pa.fs, max_lag_s=0.5 * pa.n / pa.fs)
    return t_ref - lag


def split_data(per_passage):
    """(calibration, validation) contexts and a sentence saying how the data were split."""
    if len(per_passage) >= 2:
        (ra, va, ta), (rb, vb, tb) = per_passage[0], per_passage[1]
        cal = Ctx(ra, 0, ra[0].fw.pa.n, va, ta, "passage 0")
        val = Ctx(rb, 0, rb[0].fw.pa.n, vb, tb, "passage 1", partner=cal)
        cal.partner = val
        how = ("fit on passage 0, validated on passage 1 (a different run; only what changes "
               "from run to run is refitted there: the flat's angular position and, for the "
               "stiffness and damping candidates, the passing consist's unsprung mass)")
        return cal, val, how
    recs, v, t_first = per_passage[0]
    pa = recs[0].fw.pa
    axles = np.asarray(recs[0].fw.p.axles)
    gaps = np.diff(axles)
    k = int(np.argmax(gaps)) if gaps.size else 0
    t_mid = t_first + (axles[k] + 0.5 * gaps[k]) / v if gaps.size else pa.t0 + pa.n / pa.fs / 2
    i_mid = int(np.clip(round((t_mid - pa.t0) * pa.fs), pa.n // 4, 3 * pa.n // 4))
    cal = Ctx(recs, 0, i_mid, v, t_first, "first half")
    val = Ctx(recs, i_mid, pa.n, v, t_first, "second half", partner=cal)
    cal.partner = val
    how = (f"single passage: fit on the samples before t = {pa.t0 + i_mid / pa.fs:.3f} s (the "
           f"passage of the axles ahead of the largest axle gap), validated on the samples "
           f"after it: disjoint data, other axles over other rail, independent noise")
    return cal, val, how


# --------------------------------------------------------------------------- evidence
def residual(ctx: Ctx, ext: Extension):
    r = ctx.recs[0]
    sim = sosfiltfilt(r.sos, r.fw.run(ext))
    return r.meas_bp - sim, sim


#: Impulse detection (docs/diagnosis.md "Events"): an impulse is a local peak (≥ 30 ms apart)
#: of the 4 ms power envelope above IMPACT_HP_HZ of the measurement that stands IMPULSE_DB
#: above the model's *expected* power there — the deterministic response of the model under
#: test plus the fitted random roughness's expectation, which rises and falls with every axle
#: passing the sensor. A 4 ms window of a >150 Hz band has ~7 degrees of freedom: a chance
#: excess of 8 dB has a probability of order 1e-6 per window; a few dB of local error of the
#: expected level stay below it. (A running median of the envelope, used before, does not
#: follow the axle peaks: every axle passage was an "impulse", a joint at the sensor.)
IMPULSE_DB = 8.0
#: Percentile of the record's measured power (20 ms windows above IMPACT_HP_HZ) taken as the
#: level the record holds where the model expects nothing (:func:`impulses`) [%]: the quietest
#: tenth of a record cut to the passage ± PASSAGE_MARGIN_S lies in its margins, away from the
#: train's axles.
IMPULSE_FLOOR_PCT = 10.0


def impulses(ctx: Ctx, ext: Extension):
    """Impulses of record 0 of ``ctx`` over its whole record: (times [s from its first
    sample], excess [power ratio], measured power envelope, expected power envelope × the
    threshold), against the expectation of the model ``ext``."""
    r = ctx.recs[0]
    key = ("IMPULSES", repr(ext))
    if key in r.cache:
        return r.cache[key]
    full = Ctx(ctx.recs, 0, r.fw.pa.n, ctx.speed, ctx.t_first, ctx.label)
    rf = fit_roughness(full, ext)
    v = ext.speed if ext.speed is not None else ctx.speed
    fs = r.fs
    n = max(int(0.004 * fs), 1)
    box = np.ones(n) / n
    hp, det, rnd = high_passed_model(r, ext, rf, v)
    # the expectation over a window 5× longer than the impulse (the random realisations'
    # own scatter over 4 ms would otherwise set the threshold)
    pe = np.convolve(det * det, box, mode="same") + np.convolve(rnd, np.ones(5 * n) / (5 * n), mode="same")
    mhp = sosfiltfilt(hp, r.meas_bp)
    pm = np.convolve(mhp ** 2, box, mode="same")
    edge = int(0.1 * fs)
    # what the record holds where the model expects nothing: the recording chain's noise and
    # the vibration of wheels far from the sensor (the model's track decays faster than a real
    # rail's). Without it the expected power falls to ~0 before and after the train and every
    # noise peak there stood 40-60 dB "above" it (world 2, t-rail_joint-2: all five impulses
    # of the calibration passage, 0.3-0.8 s after the last axle). Its level: the IMPULSE_FLOOR_PCT
    # percentile of the measured power in windows 5x the impulse's (~70 degrees of freedom
    # above 150 Hz: the percentile of pure noise lies ~0.8 of its mean), over the record
    pq = np.convolve(mhp ** 2, np.ones(5 * n) / (5 * n), mode="same")[edge:pm.size - edge]
    floor = float(np.percentile(pq, IMPULSE_FLOOR_PCT)) if pq.size else 0.0
    pe = pe + floor
    thr = pe * 10 ** (IMPULSE_DB / 10)
    z = np.where((np.arange(pm.size) >= edge) & (np.arange(pm.size) < pm.size - edge), pm / np.maximum(thr, 1e-300), 0.0)
    pk, _ = signal.find_peaks(z, distance=int(0.03 * fs))
    pk = pk[z[pk] > 1.0]
    out = (pk / fs, pm[pk] / np.maximum(pe[pk], 1e-300), np.sqrt(pm), np.sqrt(thr))
    r.cache[key] = out
    return out


#: Plausible 1/3-octave rail-roughness level [dB re 1 µm] against wavelength λ: from
#: −30 dB at 10 mm (acoustically ground rail reaches −20…−10 dB at its shortest wavelengths,
#: ISO 3095 limit spectrum region) rising 20 dB/decade, to +45 dB at 0.1 m rising 20 dB/decade
#: (severe corrugation; a track-geometry defect of mm at metres). A roughness outside this
#: band that a fit needs to explain the measurement means the model lacks the mechanism.
def plausible_roughness_db(lam):
    lam = np.asarray(lam, float)
    return -30.0 + 20 * np.log10(lam / 0.01), 45.0 + 20 * np.log10(lam / 0.1)


MAX_IMPLAUSIBLE_SHARE = 1 / 3


def shape_from(rf: dict, r, f, v):
    """√(S(f/v)·w/S_WHITE) on frequencies f, S log-linear between the fitted knots."""
    from solvers.diagnosis.model import S_WHITE
    kap = np.maximum(np.asarray(f, float) / v, 1e-9)
    ls = np.interp(np.log10(kap), np.log10(rf["kappa"]), rf["log_s"])
    S = 10 ** (ls / 10)
    return np.sqrt(S * r.rand_weight(kap) / S_WHITE)


def expected_power(ctx: Ctx, ext: Extension, rf: dict, tau: float = 0.05):
    """Per record: (measured, expected) running power [(m/s²)²] over ``tau`` windows, the
    expectation = deterministic response² + mean² of ``N_ROUGH`` shaped random realisations
    (the fitted roughness spectrum ``rf`` of :func:`fit_roughness`)."""
    out = []
    v = ext.speed if ext.speed is not None else ctx.speed
    for r in ctx.recs:
        n = max(int(tau * r.fs), 1)
        box = np.ones(n) / n
        det = sosfiltfilt(r.sos, r.fw.run(ext))
        shape = shape_from(rf, r, r.fw.f, v)
        rnd = 0.0
        for k in range(N_ROUGH):
            a = sosfiltfilt(r.sos, r.fw.random_run(replace(ext, flats=(), joints=(), corrugation=(), hanging=None), ROUGH_SEED + k, shape))
            rnd = rnd + a * a / N_ROUGH
        pe = np.convolve(det * det + rnd, box, mode="same")
        pm = np.convolve(r.meas_bp ** 2, box, mode="same")
        out.append((pm, pe))
    return out
