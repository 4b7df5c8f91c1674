"""A rail joint (dip), or a series of them on jointed track: an impact at fixed track
positions, the same for every axle.

Evidence: residual impulses (:func:`solvers.diagnosis.context.impulses`) mapped to track
positions through every axle's offset; positions where several axles meet; on jointed track
(one joint per rail length, 12–30 m) the series: a second joint, one spacing L away (or a
multiple of it), where two or more axles have impulses that the first joint does not already
explain, and the periodicity of the impulse times at L/v (:func:`joint_series`). Fit: first
position (the joint nearest the sensor), depth and half-length of a dip on the waveform (scans
around the evidence's positions, then least squares; half-length scanned in 1 cm steps), the
series' spacing from the evidence refined by a scan on the waveform, the depth energy-matched;
the series is kept only where it fits the calibration waveform better than the single dip.
Claim: residual impulses of at least JOINT_AXLE_SHARE of the axles at one track position (and
two axles or more), or, for a fitted series, of that share of the axles at the joints of the
series (each joint with two axles or more).
"""
from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from solvers.diagnosis.causes.base import Cause, Fit, Resolution, energy_matched_amplitude, inside
from solvers.diagnosis.context import IMPULSE_DB, Ctx, impulses, misfit, misfit_vectors
from solvers.diagnosis.model import Extension

#: Share of the axles that must have a residual impulse at one track position for a
#: ``rail_joint`` claim: the catalogue's signature is an impact "at a fixed position, the same
#: for every axle"; 3 of 4 allows one impact below the 8 dB detection. Half (2 of 4) was tried:
#: it found a 1 mm dip at 18 m/s without a survey whose leading wheels stayed below the
#: detection, but claimed a false joint on a flat wheel's impacts (two impacts of one wheel,
#: 2.83 m apart, line up with two axles 1.8 m + one revolution apart). On jointed track the
#: same share counts the axles with an impulse at one joint of the series or more: every axle
#: hits every joint, and an impact missed at one joint is seen at the next.
JOINT_AXLE_SHARE = 0.75
#: An impulse's mapped track position matches a joint within this distance [m] (the 4 ms
#: envelope's peak at 20–40 m/s: ±2 ms, 4–8 cm; with a margin for the alignment).
JOINT_TOL_M = 0.12
#: Rail lengths of jointed track searched for a series [m] (issue 10: 12–30 m).
SPACING_RANGE_M = (12.0, 30.0)
#: Half-width of the track around the sensor searched for the joints of a series [m]: a dip
#: farther away gives the sensor no impulse above the detection (track decay).
SERIES_REACH_M = 30.0
#: Largest expected number of chance series in one search [-] (:func:`series_min_axles`).
SERIES_FALSE_RATE = 0.05


def series_min_axles(rem: np.ndarray, sensor_x: float, n_trials: float) -> int:
    """Fewest axles an extra joint of a series must gather so that chance coincidences of the
    impulses left over (``rem``: their axle positions, :func:`axle_positions`) make a series in
    at most SERIES_FALSE_RATE of searches [-].

    Each left-over impulse maps to one position per axle; within the reach those positions lie
    at a density ρ = (their number)/(2·SERIES_REACH_M) per metre, so a window of ±JOINT_TOL_M
    holds a Poisson number of them with mean λ = 2·JOINT_TOL_M·ρ (the positions of one impulse
    are the axle spacings apart, so distinct axles ≤ that count: the bound is conservative).
    The search tries ``n_trials`` independent windows (spacings over SPACING_RANGE_M in steps
    of 2·JOINT_TOL_M, times the joints j and the anchors tried); the count k needed is the smallest k ≥ 2 with
    n_trials·P(N ≥ k) ≤ SERIES_FALSE_RATE. Measured on world 2 (round 0, sleeper channel): at
    5–6 m/s 13–17 impulses (most of them the axles passing the sensor, which the model
    underrates there) made "series" of 13.6 m on a control (t-none-0), 19.8 m on a wheel flat
    (t-wheel_flat-0) and 19.5 m on jointed track of 20.45 m whose joints lie 10 m from the
    sensor and gave no impulse at all (t-rail_joint-0), each with two axles more than the
    best single position; with 2 axles per joint a chance series is expected several times
    per search there."""
    from scipy import stats
    n = int(np.sum(np.abs(rem - sensor_x) <= SERIES_REACH_M)) if rem.size else 0
    lam = 2 * JOINT_TOL_M * n / (2 * SERIES_REACH_M)
    for k in range(2, (rem.shape[1] if rem.ndim == 2 else 2) + 1):
        if n_trials * float(stats.poisson.sf(k - 1, lam)) <= SERIES_FALSE_RATE:
            return k
    return (rem.shape[1] if rem.ndim == 2 else 2) + 1


#: Relative error of the axle offsets of the user's train searched for [-]: a fleet's cars
#: differ from the nominal car (world 2: car length 1 %, bogie centres 1.4 %, wheelbase 4 %),
#: so the last axle of a 37 m unit is up to 0.5 m from its nominal offset, four times the
#: matching tolerance. The evidence maps the impulses with offsets s·d_k, s in 1 ± this, and
#: keeps the s at which most axles meet at one position (ties: the nearest to 1).
AXLE_SCALE_REL = 0.03


#: Axle-locked excess on the second passage (the "timing" claim basis, :meth:`RailJoint.evidence_claim`):
#: an axle counts as striking the joint where the record's high-passed 4 ms power exceeds the
#: expected power by COMB_DB within ±COMB_WIN_S of the time the axle is at the position. One
#: position is tested (the first passage's), not searched, so the 8 dB of a free impulse search
#: (IMPULSE_DB: ~1e-6 per window over a whole record) is not needed; COMB_DB and the share are
#: set on the tuning set's controls and absent-joint cases (docs/diagnosis_world2.md, "Rail
#: joints, case by case").
COMB_DB = 4.0
#: Quantile of the passage's own windowed excess that an axle's excess must also reach [-]
#: (:func:`axle_excess`): where the model underrates a whole passage, 4 dB is common; with
#: independent axles, chance makes 6 of 8 above the 0.9 quantile with probability ~2e-5 per
#: position tried.
COMB_QUANTILE = 0.9
#: Half-width of the time window per axle [s]: the 4 ms envelope's box (its peak is found to
#: ±2 ms) plus the first-axle time's detector error (±1 ms, world 2's wheel detector).
COMB_WIN_S = 0.004
#: Distance between the two passages' positions of one joint that the timing basis allows [m]:
#: each passage's positions carry v·δt of its first-axle time's error (detector: ±1 ms, 4 cm at
#: 40 m/s) and the lag of the detected excess behind the impact, which varies with speed.
COMB_POS_TOL_M = 0.3
#: Zone around the sensor where the first passage's position is not tested on the timing
#: basis [m]: the model's misfit of every axle's own passage over the sensor is locked to the
#: track position too (it repeats for every axle and every passage at the same place), and on
#: world 2's tuning cases it made 6–8 of 8 axles "meet" at −1.05 m (t-wheel_flat-0, 5.8 m/s: both
#: passages) and +0.4 … +1.0 m (t-rail_joint-0, h-rail_joint-0/-1, 5–11 m/s) where no joint was;
#: its shoulder reached ±1.6 m on the axle-locked search (t-wheel_flat-0 at −1.48 … −1.60 m,
#: t-rail_joint-0 and h-rail_joint-0/-1 at +1.25 … +1.57 m, on both passages): ±1.8 m, set on
#: t- and h- cases, checked on v-/w-/x-/y-. A joint within it is left to the gain basis.
SENSOR_ZONE_M = (-1.8, 1.8)
#: Half-width of the core of the sensor zone [m]: the axles' own passage over the sensor made
#: 6–8 of 8 axles meet at −1.05 … +1.6 m on the t- and h- cases (see SENSOR_ZONE_M). The
#: passage's own zone (:func:`passage_zone`) is every run of positions with JOINT_AXLE_SHARE of
#: the axles or more that reaches into this core.
ZONE_CORE_M = 1.6
#: Reach of the measured zone [m]: a run of the core is followed at most this far out.
ZONE_REACH_M = 4.0


def passage_zone(ctx: Ctx, ext: Extension, axles, v: float, t_first: float, sensor_x: float,
                 need: int) -> tuple[float, float]:
    """(lo, hi) [m, absolute]: the sensor zone of this passage as its own axle-locked excess
    shows it — SENSOR_ZONE_M, widened to every contiguous run of positions (0.05 m steps, the
    axle offsets scaled by 1 ± AXLE_SCALE_REL as elsewhere) where ``need`` axles or more reach
    the threshold (:func:`axle_excess`) and which reaches into ±ZONE_CORE_M. The zone's misfit
    is not centred on the sensor, and its shoulder grows with the model's error and the speed:
    at 20–30 m/s it reached −2.3 m (y-layer_damping-1, both passages) and +1.9 m
    (z-foundation_stiffness-1, both passages), one run from the sensor outwards, and the timing
    basis confirmed a false joint at its edge just outside ±1.8 m (docs/diagnosis_world2.md,
    "The rail joint's timing null", helper i12j). A joint's excess is a run of its own, apart
    from the zone's (h-rail_joint-2: +1.8 … +2.2 m, the zone's run −0.7 … +0.1 m)."""
    g = np.arange(-ZONE_REACH_M, ZONE_REACH_M + 1e-9, 0.05)
    ax = np.asarray(axles, float)
    n = np.zeros(g.size, int)
    for sc in np.arange(-AXLE_SCALE_REL, AXLE_SCALE_REL + 1e-9, 0.002):
        E, thr = axle_excess(ctx, ext, sensor_x + g, ax * (1 + sc), v, t_first, sensor_x)
        n = np.maximum(n, (E >= thr).sum(axis=1))
    lo, hi = SENSOR_ZONE_M
    on = n >= need
    i = 0
    while i < g.size:
        if not on[i]:
            i += 1
            continue
        j = i
        while j + 1 < g.size and on[j + 1]:
            j += 1
        if g[i] <= ZONE_CORE_M + 1e-9 and g[j] >= -ZONE_CORE_M - 1e-9:
            lo, hi = min(lo, float(g[i]) - 0.05), max(hi, float(g[j]) + 0.05)
        i = j + 1
    return sensor_x + lo, sensor_x + hi


#: How far the waveform fit's position may lie behind / ahead of the evidence's position [m]
#: (:meth:`RailJoint.fit`: the scan reaches 0.75 m back and 0.3 m on, least squares ±0.1 m).
FIT_REACH_M = (0.85, 0.4)


def axle_excess(ctx: Ctx, ext: Extension, X, axles, v: float, t_first: float, sensor_x: float,
                win_s: float = COMB_WIN_S) -> tuple[np.ndarray, float]:
    """((len(X), n axles), threshold): the largest excess [dB] of the record's high-passed 4 ms
    power over the expected power (:func:`solvers.diagnosis.context.impulses`, the 8 dB
    threshold taken off) within ±``win_s`` of the time each axle is at track position X
    (−inf outside the record), and the threshold an axle's excess must reach: COMB_DB, or the
    COMB_QUANTILE of the same windowed excess over the train's passage (the train's first axle
    SERIES_REACH_M before the sensor to its last axle as far beyond) where that is higher: at
    25–40 m/s the model underrates the whole passage's power by several dB (world 2, t-
    cases: 6 of 8 axles reached 4 dB at 4–8 of 20 positions where no joint was)."""
    r = ctx.recs[0]
    pa = r.fw.pa
    _, _, env, thr = impulses(ctx, ext)
    db = 20 * np.log10(np.maximum(env, 1e-300) / np.maximum(thr, 1e-300)) + IMPULSE_DB
    w = max(int(round(win_s * r.fs)), 0)
    # the windowed maximum, once for the whole record
    from scipy.ndimage import maximum_filter1d
    dbw = maximum_filter1d(db, 2 * w + 1, mode="nearest") if w else db
    X = np.atleast_1d(np.asarray(X, float))
    d = np.asarray(axles, float)
    t = t_first + (d[None, :] + X[:, None] - sensor_x) / v
    i = np.round((t - pa.t0) * r.fs).astype(int)
    ok = (i >= 0) & (i < dbw.size)
    out = np.where(ok, dbw[np.clip(i, 0, dbw.size - 1)], -np.inf)
    ta = t_first - SERIES_REACH_M / v - pa.t0
    tb = t_first + (float(d.max(initial=0.0)) + SERIES_REACH_M) / v - pa.t0
    ia, ib = max(int(ta * r.fs), 0), min(int(tb * r.fs), dbw.size)
    q = float(np.quantile(dbw[ia:ib], COMB_QUANTILE)) if ib > ia else -np.inf
    return out, max(COMB_DB, q)


#: Reach of the axle-locked search on the first passage [m]: joints farther from the sensor
#: gave the sleeper channel 1–4 of 8 axles at the threshold on world 2 (tuning and seen sets),
#: those 2.3–2.7 m away 4–7 (docs/diagnosis_world2.md, "Rail joints, case by case").
COMB_REACH_M = 8.0


def comb_search(ctx: Ctx, ext: Extension, axles, v: float, t_first: float, sensor_x: float) -> list:
    """[(axles, position [m], axle scale)]: the track positions outside SENSOR_ZONE_M within
    COMB_REACH_M where the most axles have an axle-locked excess (:func:`axle_excess`, the axle
    offsets scaled by 1 ± AXLE_SCALE_REL), local maxima 0.3 m apart or more, best first (three)."""
    g = sensor_x + np.arange(-COMB_REACH_M, COMB_REACH_M + 1e-9, 0.05)
    g = g[(g < sensor_x + SENSOR_ZONE_M[0]) | (g > sensor_x + SENSOR_ZONE_M[1])]
    ax = np.asarray(axles, float)
    best_n = np.zeros(g.size, int)
    best_s = np.ones(g.size)
    for sc in sorted(np.arange(-AXLE_SCALE_REL, AXLE_SCALE_REL + 1e-9, 0.002), key=abs):
        E, thr = axle_excess(ctx, ext, g, ax * (1 + sc), v, t_first, sensor_x)
        n = (E >= thr).sum(axis=1)
        up = n > best_n
        best_n[up], best_s[up] = n[up], 1 + sc
    out = []
    for i in np.argsort(-best_n, kind="stable"):
        if best_n[i] < 2 or len(out) == 3:
            break
        if all(abs(g[i] - q[1]) >= 0.3 for q in out):
            out.append((int(best_n[i]), float(g[i]), float(best_s[i])))
    return out


def axle_positions(ti, axles, v: float, t_first: float, sensor_x: float) -> np.ndarray:
    """(n impulses, n axles): the track position [m] of every axle at every impulse time
    [s, absolute] (the place of the impact if that axle struck it)."""
    ti = np.asarray(ti, float)
    d = np.asarray(axles, float)
    if ti.size == 0:
        return np.zeros((0, d.size))
    return sensor_x + v * (ti[:, None] - t_first) - d[None, :]


def joint_series(Xk: np.ndarray, sensor_x: float, ti=None, v: float | None = None) -> dict:
    """Evidence of a series of joints in the impulses' axle positions ``Xk``
    (:func:`axle_positions`).

    Every axle hits every joint: a joint is a position where the impulses of two axles or more
    meet. A series is a first joint (an *anchor*: a position where axles meet, refined to the
    mean of its matched positions) and a spacing L in SPACING_RANGE_M such that at P + jL
    (j = ±1, ±2, within SERIES_REACH_M of the sensor) enough axles (two or more: as many
    as chance coincidences of the impulses left over do not reach, :func:`series_min_axles`)
    have impulses that the anchor does not already explain: one impulse is one axle at one joint, so the ghosts of
    a single joint (its impulses mapped through another axle, at P + d_j − d_k, which for a
    car's bogie centres falls inside 12–30 m) find no impulse left and count nothing. A joint
    missed altogether is allowed (j = ±2). The best series explains the most axle impacts
    (the anchor's and its further joints'), and at least two more than the best single
    position does (ties: more axles seen, then the longer spacing, which predicts fewer joints
    nobody hit); its spacing is refined by weighted least squares of the joints' mean matched
    positions, x_j = x_0 + jL, with a 1-σ from their scatter. Independently, the impulse times
    repeat at L/v (each axle at consecutive joints): the lag in [L_min/v, L_max/v] with most
    impulse pairs gives a second spacing estimate, v × lag (``ti``, ``v``; report only).
    """
    out = {"series": False, "spacing_m": None, "spacing_sigma_m": None, "series_positions_m": [],
           "axles_per_joint": [], "series_axles": 0, "series_share": 0.0,
           "period_s": None, "spacing_from_period_m": None, "period_pairs": 0}
    n_ax = Xk.shape[1] if Xk.ndim == 2 else 0
    if Xk.size == 0 or n_ax == 0:
        return out
    tol = JOINT_TOL_M
    grid = sensor_x + np.arange(-SERIES_REACH_M, SERIES_REACH_M + 1e-9, 0.05)
    near = np.abs(Xk[None, :, :] - grid[:, None, None]) < tol
    cnt = near.any(axis=1).sum(axis=1)
    anchors = []
    for i in np.argsort(-cnt, kind="stable"):
        if cnt[i] < 2 or len(anchors) == 6:
            break
        if all(abs(grid[i] - a) > 0.3 for a in anchors):
            anchors.append(float(grid[i]))
    Ls = np.arange(SPACING_RANGE_M[0], SPACING_RANGE_M[1] + 1e-9, 0.01)
    js = (-2, -1, 1, 2)
    best = None
    for a in anchors:
        m0 = np.abs(Xk - a) < tol
        P = float(np.mean(Xk[m0]))
        m0 = np.abs(Xk - P) < tol
        ax0 = m0.any(axis=0)
        rem = Xk[~m0.any(axis=1)]
        if rem.shape[0] == 0:
            continue
        # the trials: every anchor, joint j and spacing window; the anchor is a joint of the
        # series too and needs as many axles as the others
        k_min = series_min_axles(rem, sensor_x, len(anchors) * len(js) * (SPACING_RANGE_M[1] - SPACING_RANGE_M[0]) / (2 * tol))
        if int(ax0.sum()) < k_min:
            continue
        # impacts explained: the anchor's axles, then at each further joint (one impulse
        # used once) the axles with an impulse left, where two or more
        score = np.full(Ls.size, float(ax0.sum()))
        more = np.zeros(Ls.size, bool)
        union = np.tile(ax0, (Ls.size, 1))
        used = np.zeros((Ls.size, rem.shape[0]), bool)
        for j in js:
            xj = P + j * Ls
            ok = np.abs(xj - sensor_x) <= SERIES_REACH_M
            m = (np.abs(rem[None, :, :] - xj[:, None, None]) < tol) & ~used[:, :, None] & ok[:, None, None]
            axj = m.any(axis=1)
            h = axj.sum(axis=1)
            conf = h >= k_min
            score += np.where(conf, h, 0)
            more |= conf
            union |= axj & conf[:, None]
            used |= m.any(axis=2) & conf[:, None]
        # a series must explain more than the best single position does (by two impacts): the
        # ghosts of one joint explain its own impulses again, never more of them
        for i in np.flatnonzero(more & (score >= int(cnt.max()) + 2)):
            key = (float(score[i]), int(union[i].sum()), float(Ls[i]))
            if best is None or key > best[0]:
                best = (key, P, float(Ls[i]), ax0, rem, k_min)
    if ti is not None and v and np.size(ti) >= 2:
        t = np.sort(np.asarray(ti, float))
        dt = np.sort((t[None, :] - t[:, None])[np.triu_indices(t.size, 1)])
        lags = Ls / v
        pairs = np.searchsorted(dt, lags + tol / v) - np.searchsorted(dt, lags - tol / v)
        if pairs.max() > 0:
            k = int(np.argmax(pairs))
            sel = np.abs(dt - lags[k]) < tol / v
            lag = float(np.mean(dt[sel]))
            out.update(period_s=lag, spacing_from_period_m=v * lag, period_pairs=int(pairs[k]))
    if best is None:
        return out
    _, P, L, ax0, rem, k_min = best
    # the joints of the series and their matched positions: weighted least squares x_j = x0 + jL
    xs, ns, jj, dev = [P], [int(ax0.sum())], [0], []
    m0 = np.abs(Xk - P) < tol
    dev += list(Xk[m0] - P)
    union = ax0.copy()
    used = np.zeros(rem.shape[0], bool)
    for j in js:
        xj = P + j * L
        if abs(xj - sensor_x) > SERIES_REACH_M:
            continue
        m = (np.abs(rem - xj) < tol) & ~used[:, None]
        if m.any(axis=0).sum() < k_min:
            continue
        used |= m.any(axis=1)
        xm = float(np.mean(rem[m]))
        xs.append(xm)
        ns.append(int(m.any(axis=0).sum()))
        jj.append(j)
        dev += list(rem[m] - xm)
        union |= m.any(axis=0)
    jj, xs, w = np.array(jj, float), np.array(xs), np.array(ns, float)
    A = np.stack([np.ones_like(jj), jj], axis=1)
    W = A.T @ (A * w[:, None])
    x0, L_hat = np.linalg.solve(W, A.T @ (w * xs))
    dev = np.asarray(dev, float)
    dof = dev.size - len(xs)
    s = math.sqrt(float(dev @ dev) / dof) if dof > 0 else tol / math.sqrt(3.0)
    s = max(s, 1e-3)
    sig = s * math.sqrt(float(np.linalg.inv(W)[1, 1]))
    order = np.argsort(jj)
    out.update(series=True, spacing_m=float(L_hat), spacing_sigma_m=float(sig),
               series_positions_m=[float(x0 + j * L_hat) for j in jj[order]],
               axles_per_joint=[int(n) for n in np.array(ns)[order]],
               series_axles=int(union.sum()), series_share=float(union.sum()) / n_ax,
               series_min_axles=int(k_min))
    return out


#: The trolley survey's view of jointed track (issue 10, helper i13j). A geometry trolley
#: records the loaded-free running surface, low-passed at ~1 m of wavelength, every 0.25 m over
#: ±60 m: a dipped joint of depth D and half-length h (a V 2h = 0.6–1.2 m long) is mostly
#: longer than that cut-off (its spectrum D·h·sinc²(κh) has its main lobe below κ = 1/h =
#: 1.7–3.3 cycles/m), so it shows as a smoothed dip at the joint, and on jointed track as the
#: same dip every rail length L. Random roughness has no such lattice. The detector is the
#: profile's second difference z(x) − ½(z(x − a) + z(x + a)) over a = SURVEY_CURV_M (the dip's
#: own scale; the roughness's power falls steeply with wavenumber, so a shorter base raises the
#: dip against it: on the a- and z- surveys the joints stood at 3–10 σ with a = 0.5 m, 2.6–9 σ
#: with 0.75 m, 1.0–7.8 σ with 1.0 m; the deepest point elsewhere at 2.4–4.7 σ), in units of
#: its robust scale σ (1.4826·MAD), so the roughness level does not enter.
SURVEY_CURV_M = 0.5
#: A lattice point x0 + jL counts the deepest second difference within this distance [m] (the
#: survey's 0.25 m spacing: ±one sample with the datum's ~2 cm).
SURVEY_TOL_M = 0.2
#: The survey's ends are not tested within this distance [m] (the second difference needs a
#: on each side).
SURVEY_MARGIN_M = 1.0
#: Least median depth of the dips at the lattice points of a survey's best series [σ] for it to
#: show jointed track (:func:`survey_series`). Read off the tuning sets' surveys (t-, h-, v-,
#: w-, x-): every passage without a joint had its best lattice at 1.7–2.85 σ (the highest
#: t-foundation_stiffness-2, at 23 m), every joint case's at 3.6–9.6 σ; checked on y-, z-, a-
#: (docs/diagnosis_world2.md, "Jointed track in the trolley survey").
SURVEY_SERIES_SIGMA = 3.0


def survey_curvature(x, z) -> tuple[np.ndarray, np.ndarray]:
    """(x [m], standardised second difference [σ]) of a surveyed profile (x uniform, z [m]):
    the line's gradient taken off, z(x) − ½(z(x − a) + z(x + a)) with a = SURVEY_CURV_M, divided
    by its robust scale 1.4826·MAD; negative at a dip."""
    x = np.asarray(x, float)
    z = np.asarray(z, float)
    if x.size < 8:
        return x[:0], z[:0]
    z = z - np.polyval(np.polyfit(x, z, 1), x)
    dx = float(np.median(np.diff(x)))
    m = max(int(round(SURVEY_CURV_M / dx)), 1)
    if x.size <= 2 * m + 4:
        return x[:0], z[:0]
    c = z[m:-m] - 0.5 * (z[:-2 * m] + z[2 * m:])
    sig = 1.4826 * float(np.median(np.abs(c - np.median(c))))
    if not sig > 0:
        return x[:0], z[:0]
    return x[m:-m], c / sig


def survey_series(x, z, sensor_x: float) -> dict:
    """The best lattice of dips x0 + jL (L in SPACING_RANGE_M) in a surveyed profile
    (:func:`survey_curvature`): the median over the lattice points inside the survey (three
    or more) of the deepest standardised second difference within ±SURVEY_TOL_M ("depth" [σ],
    positive at a dip), maximised over L (0.02 m steps, then 2 mm about the best) and x0
    (0.05 m steps), then the spacing and offset by least squares of the dips' positions.
    Every joint of jointed track is a dip of the same make, so half the lattice's points or
    more must be deep: one deep dip (a single dipped weld, a wheel burn) with roughness at the
    other points makes no series (the mean did: a 2.5 mm single dip gave a 28.7 m "series" at
    3.1 σ in tests/diagnosis/test_rail_joint_survey.py). ``series``: depth ≥
    SURVEY_SERIES_SIGMA; ``position_m``: the lattice point nearest the sensor (absolute),
    ``positions_m`` those within SERIES_REACH_M of it."""
    out = {"survey": False, "series": False, "depth_sigma": 0.0, "spacing_m": None, "position_m": None,
           "positions_m": [], "point_depths_sigma": []}
    xs, s = survey_curvature(x, z)
    if xs.size == 0:
        return out
    lo, hi = float(xs[0]) + SURVEY_MARGIN_M, float(xs[-1]) - SURVEY_MARGIN_M
    if hi - lo < 2 * SPACING_RANGE_M[0]:
        return out
    dx = float(np.median(np.diff(xs)))
    from scipy.ndimage import minimum_filter1d
    mn = minimum_filter1d(s, 2 * int(round(SURVEY_TOL_M / dx)) + 1, mode="nearest")

    def score(L, x0, stat=np.nanmedian, only_new=0):
        """(depth [σ]: ``stat`` over the lattice points, the points, their mask) for spacings L
        (array) and offsets x0 (array); ``only_new`` = m: only the points j not a multiple of
        m (those the lattice at m·L does not have)."""
        L = np.asarray(L, float)[:, None, None]
        x0 = np.asarray(x0, float)[None, :, None]
        j = np.arange(0, math.ceil((hi - lo) / SPACING_RANGE_M[0]) + 2)
        p = lo + x0 + j[None, None, :] * L
        ok = (p >= lo) & (p <= hi)
        use = ok & ((j % only_new != 0)[None, None, :] if only_new else True)
        v = np.where(use, np.interp(p, xs, -mn), np.nan)
        n = use.sum(axis=2)
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            val = stat(v, axis=2)
        return np.where(n >= (3 if not only_new else 2), val, -np.inf), p, ok

    Ls = np.arange(SPACING_RANGE_M[0], SPACING_RANGE_M[1] + 1e-9, 0.02)
    best = None
    for k in range(0, Ls.size, 100):
        Lk = Ls[k:k + 100]
        x0 = np.arange(0.0, float(Lk.max()), 0.05)
        S, _, _ = score(Lk, x0)
        S = np.where(x0[None, :] < Lk[:, None], S, -np.inf)
        i, jx = np.unravel_index(int(np.argmax(S)), S.shape)
        if best is None or S[i, jx] > best[0]:
            best = (float(S[i, jx]), float(Lk[i]), float(x0[jx]))
    _, L0, x00 = best

    def fine(L0, x00, only_new=0):
        """The lattice near (L0, x00) that hits the dips best (the mean over its points: the
        median found it, but leaves a plateau of spacings that hit half the points: on
        a-rail_joint-2 a lattice 0.2 m short of the rail length had the same median), its
        median depth (over the new points only, ``only_new``) and its points."""
        Lf = L0 + np.arange(-0.1, 0.1 + 1e-9, 0.002)
        xf = x00 + np.arange(-0.2, 0.2 + 1e-9, 0.01)
        S, P, OK = score(Lf, xf, np.nanmean)
        i, jx = np.unravel_index(int(np.argmax(S)), S.shape)
        d, _, _ = score(Lf[i:i + 1], xf[jx:jx + 1], np.nanmedian, only_new)
        return float(d[0, 0]), float(Lf[i]), P[i, jx][OK[i, jx]]
    depth, L, pts = fine(L0, x00)
    # a lattice at L holds the one at 2L and 3L: the median over the fewer points of a
    # multiple can be the higher (t-rail_joint-2, 12.97 m, was found at 26.02 m;
    # h-rail_joint-0 and v-rail_joint-1 likewise); the shortest spacing whose lattice is
    # a series at the points the longer one does not have is the rail length (x-rail_joint-1,
    # 24.88 m: the half-spacing's median over all its points passed, half of them the joints)
    for m in (3, 2):
        if L0 / m >= SPACING_RANGE_M[0] and depth >= SURVEY_SERIES_SIGMA:
            dm, Lm, pm = fine(L0 / m, x00, only_new=m)
            if dm >= SURVEY_SERIES_SIGMA:
                # the depth: the lower of the two point sets' (each half the lattice or more)
                depth, (_, L, pts) = min(depth, dm), fine(Lm, x00)
                break
    # the tolerance windows leave L a plateau (±2·SURVEY_TOL_M over the lattice's length):
    # the spacing and offset by least squares of the dips' own positions (each lattice point's
    # deepest sample within ±SURVEY_TOL_M, refined by a parabola), the points at 1 σ or deeper
    w = int(round(SURVEY_TOL_M / dx))
    jj, xm = [], []
    for k, p in enumerate(pts):
        c = int(np.argmin(np.abs(xs - p)))
        a, b = max(c - w, 1), min(c + w + 1, xs.size - 1)
        q = a + int(np.argmin(s[a:b]))
        if -s[q] < 1.0 or not 1 <= q < xs.size - 1:
            continue
        den = s[q - 1] - 2 * s[q] + s[q + 1]
        jj.append(k)
        xm.append(float(xs[q]) + (0.5 * (s[q - 1] - s[q + 1]) / den * dx if den > 0 else 0.0))
    if len(jj) >= 2:
        A = np.stack([np.ones(len(jj)), np.asarray(jj, float)], axis=1)
        (x0f, Lfit), *_ = np.linalg.lstsq(A, np.asarray(xm), rcond=None)
        if SPACING_RANGE_M[0] <= Lfit <= SPACING_RANGE_M[1]:
            L, pts = float(Lfit), x0f + Lfit * np.arange(pts.size)
    near = float(pts[np.argmin(np.abs(pts - sensor_x))])
    xs_all = near + L * np.arange(-3, 4)
    out.update(survey=True, series=depth >= SURVEY_SERIES_SIGMA, depth_sigma=depth, spacing_m=L, position_m=near,
               positions_m=[float(p) for p in xs_all if abs(p - sensor_x) <= SERIES_REACH_M],
               point_depths_sigma=[float(np.interp(p, xs, -mn)) for p in pts], n_points=int(pts.size))
    return out


def survey_both(a: dict, b: dict) -> dict:
    """The two passages' surveys (:func:`survey_series`; two trolley runs of one rail, each
    with its own noise and datum) show the same jointed track: both series at
    SURVEY_SERIES_SIGMA or deeper, the spacings within 2·SURVEY_TOL_M of each other and the
    positions within 2·SURVEY_TOL_M modulo the spacing. ``passed``, ``test`` (the reason), and
    the mean spacing and the first survey's position nearest the sensor."""
    res = {"passed": False, "spacing_m": None, "position_m": None}
    if not (a.get("survey") and b.get("survey")):
        res["test"] = "survey: not both passages have a survey"
        return res
    da, db = a["depth_sigma"], b["depth_sigma"]
    txt = (f"survey: dips every {a['spacing_m']:.2f} / {b['spacing_m']:.2f} m at a median {da:.1f} / {db:.1f} σ "
           f"of the survey's second difference ({SURVEY_SERIES_SIGMA:.1f} σ needed on both)")
    if not (a["series"] and b["series"]):
        res["test"] = txt + "; no series on " + ("both surveys" if not (a["series"] or b["series"]) else "one survey")
        return res
    L = 0.5 * (a["spacing_m"] + b["spacing_m"])
    dL = abs(a["spacing_m"] - b["spacing_m"])
    d = a["position_m"] - b["position_m"]
    dX = abs(d - round(d / L) * L)
    ok = dL <= 2 * SURVEY_TOL_M and dX <= 2 * SURVEY_TOL_M
    res.update(passed=ok, spacing_m=L, position_m=a["position_m"],
               test=txt + f"; the two series {dX:.2f} m apart modulo the spacing, spacings {dL:.2f} m apart "
                          f"({'within' if ok else 'beyond'} {2 * SURVEY_TOL_M:.2f} m)")
    return res


def passage_survey(ctx: Ctx) -> dict:
    """:func:`survey_series` of a data set's surveyed profile (the first record's; every
    record of a passage shares it), or ``{"survey": False, ...}`` without a survey."""
    pa = ctx.recs[0].fw.pa
    if getattr(pa, "profile_x", None) is None:
        return survey_series([], [], pa.sensor_x)
    return survey_series(pa.profile_x, pa.profile_z, pa.sensor_x)


def _ext(X: float, d: float, h: float, L: float | None) -> Extension:
    """One dip at X, or (L) the series X + jL: ``Extension.joints``."""
    return Extension(joints=((X, d, h) if not L else (X, d, h, L),))


def _modulo(d: float, fit: Fit | None) -> float:
    """A distance between two positions [m], modulo the spacing of a fitted series."""
    L = (fit.parameters.get("spacing_m") if fit is not None else None)
    return d - round(d / L) * L if L else d


def _nearest(X: float, L: float | None, sensor_x: float) -> float:
    """The joint of the series X + jL nearest the sensor (X itself for a single dip)."""
    return X if not L else X + round((sensor_x - X) / L) * L


class RailJoint(Cause):
    name = "rail_joint"
    impact = True
    bias_dominated = ()
    uses = ("impulse timing (every axle at one track position; on jointed track every axle at "
            "every joint of a series, 12-30 m apart, and the impulses' period L/v), the waveform")

    def evidence(self, obs) -> dict:
        ti, pa, p, v, cal = obs.ti, obs.pa, obs.p, obs.v, obs.cal
        Xk, scale = axle_positions(ti, p.axles, v, cal.t_first, pa.sensor_x), 1.0
        if ti.size:
            # the user's axle offsets are approximate (AXLE_SCALE_REL): the scale at which the
            # most axles meet at one position within the reach
            g = pa.sensor_x + np.arange(-SERIES_REACH_M, SERIES_REACH_M + 1e-9, 0.05)
            best_s = None
            for sc in sorted(np.arange(-AXLE_SCALE_REL, AXLE_SCALE_REL + 1e-9, 0.002), key=abs):
                Xs = axle_positions(ti, np.asarray(p.axles) * (1 + sc), v, cal.t_first, pa.sensor_x)
                c = int((np.abs(Xs[None, :, :] - g[:, None, None]) < JOINT_TOL_M).any(axis=1).sum(axis=1).max())
                if best_s is None or c > best_s[0]:
                    best_s = (c, 1 + float(sc), Xs)
            _, scale, Xk = best_s
        best = (0, None)
        cands = []
        if ti.size:
            grid = np.arange(-8.0, 8.0, 0.05)
            cnts = np.array([int(np.any(np.abs(Xk - X) < JOINT_TOL_M, axis=0).sum()) for X in grid])
            for i in np.argsort(-cnts, kind="stable"):
                if cnts[i] == 0 or len(cands) == 3:
                    break
                if all(abs(grid[i] - c) > 0.3 for c in cands):
                    cands.append(float(grid[i]))
            if cands:
                best = (int(cnts.max()), cands[0])
        comb = []
        if getattr(obs, "ext", None) is not None:
            comb = comb_search(obs.cal, obs.ext, p.axles, v, cal.t_first, pa.sensor_x)
        sv = passage_survey(cal) if getattr(cal, "recs", None) else survey_series([], [], pa.sensor_x)
        return {"survey_series": bool(sv["series"]), "survey_depth_sigma": sv["depth_sigma"],
                "survey_spacing_m": sv["spacing_m"], "survey_position_m": sv["position_m"],
                "comb_positions_m": [c[1] for c in comb], "comb_axles": [c[0] for c in comb],
                "n_impulses": int(ti.size), "best_position_m": best[1],
                "candidate_positions_m": cands,
                "axles_with_impulse_there": best[0], "n_axles": len(p.axles),
                "score": best[0] / len(p.axles) if ti.size else 0.0, "axle_scale": scale,
                **joint_series(Xk, pa.sensor_x, ti, v)}

    def fit(self, ctx: Ctx, base: Extension, ev: dict) -> Fit:
        kind = "time" if self.metric == "impact" else self.metric
        J = lambda e: misfit(ctx, base.merged(e), kind)  # noqa: E731
        cause = self.name
        e_ev = ev["rail_joint"]
        xs = ctx.recs[0].fw.pa.sensor_x
        # a series where the impulses show one (joint_series); its first position is the
        # joint nearest the sensor, whose impacts the sensor sees best
        L = float(e_ev["spacing_m"]) if e_ev.get("series") and e_ev.get("spacing_m") else None
        cands = list(e_ev.get("candidate_positions_m") or [])
        # where the axle-locked search puts a joint outside the sensor zone (comb_search:
        # joints whose impacts stay below the impulse detection), only those positions: the
        # waveform prefers the sensor zone's misfit of every axle's passage (y-rail_joint-0:
        # the fit went to the impulse candidate +0.55 m with the joint at +2.56 m, 7 of 8 axles
        # at +2.90 m on the axle-locked search and 7 of 8 on the second passage)
        need = max(2, math.ceil(JOINT_AXLE_SHARE * int(e_ev.get("n_axles") or 0) - 1e-9))
        comb = [x for x, n in zip(e_ev.get("comb_positions_m") or [], e_ev.get("comb_axles") or []) if n >= need]
        if comb:
            cands = comb[:3]
        if L:
            cands = [_nearest(e_ev["series_positions_m"][0], L, xs)] + cands
        # jointed track in the calibration survey (survey_series): its joint nearest the
        # sensor and its spacing, which the waveform cannot tell (one joint of 12–30 m of rail
        # lies within the sensor's reach); the survey places the dip itself, with no lag
        sv = bool(e_ev.get("survey_series"))
        if sv:
            L, cands = float(e_ev["survey_spacing_m"]), [float(e_ev["survey_position_m"])]
        # the fit is sharp in position (the impact waveform): scan ±0.3 m around each position
        # where the impulses of several axles meet (the evidence), with a typical dip, then
        # least squares from the best three; without such a position, a grid of ±3 m (the
        # waveform alone, which the unknown roughness blurs, drew the fit 2 m away from them)
        # The best position's scan reaches 0.75 m back: the detected impulse (the envelope's
        # excess over the expected power, which peaks with the axle over the sensor) lags the
        # wheel's passage over a joint near the sensor (world 2, 20 m/s: 0.54 m), never leads it
        if sv:
            pos = list(np.round(cands[0] + np.arange(-SURVEY_TOL_M, SURVEY_TOL_M + 1e-4, 0.025), 4))
        elif cands:
            pos = sorted(set(np.round(np.concatenate([c + np.arange(-0.75 if i == 0 else -0.3, 0.3001, 0.025)
                                                      for i, c in enumerate(cands)]), 4)))
        else:
            pos = list(np.round(np.arange(-3.0, 3.0001, 0.05), 4))
        scan = sorted((J(_ext(x, 5e-4, 0.4, L)), x) for x in pos)
        starts = []
        for _, xs0 in scan:
            if all(abs(xs0 - q) > 0.05 for q in starts):
                starts.append(xs0)
            if len(starts) == 3:
                break
        best = None
        fun = lambda z: misfit_vectors(ctx, base.merged(_ext(z[0], math.exp(z[1]), z[2], L)), kind)  # noqa: E731
        for Xs in starts:
            r = optimize.least_squares(fun, [Xs, math.log(5e-4), 0.4], bounds=([Xs - 0.1, math.log(1e-5), 0.1], [Xs + 0.1, math.log(5e-3), 1.5]), max_nfev=50, diff_step=[1e-3, 1e-2, 1e-2])
            if best is None or r.cost < best.cost:
                best = r
        X, d, h = float(best.x[0]), math.exp(best.x[1]), float(best.x[2])
        # the misfit is sharp and many-valued in the half-length: the kinks at X ± h give the
        # secondary impacts (a 5 cm error in a kink shifts them by a period of the track's
        # response), and least squares from h = 0.4 m stops in the nearest valley (0.43 for a
        # 0.33 m dip, 1.25 m from the sensor: no validated gain). Scan h in 1 cm steps with
        # the depth by linear least squares (the response is linear in it), then refine.
        v0 = misfit_vectors(ctx, base, kind)
        scan_h = []
        for hh in np.arange(0.10, 1.0001, 0.01):
            u = v0 - misfit_vectors(ctx, base.merged(_ext(X, 1e-3, hh, L)), kind)
            uu = float(u @ u)
            sc = float(v0 @ u) / uu if uu > 0 else 0.0
            if sc > 0:
                scan_h.append((float(np.sum((v0 - sc * u) ** 2)), hh, sc * 1e-3))
        if scan_h:
            val_h, hh, dd = min(scan_h)
            if val_h < 2 * best.cost:
                lo3 = [X - 0.02, math.log(1e-5), max(hh - 0.03, 0.05)]
                hi3 = [X + 0.02, math.log(5e-3), hh + 0.03]
                r = optimize.least_squares(fun, inside([X, math.log(min(max(dd, 2e-5), 4e-3)), hh], lo3, hi3),
                                           bounds=(lo3, hi3),
                                           max_nfev=40, diff_step=[1e-4, 1e-2, 1e-3])
                if r.cost < best.cost:
                    X, d, h = float(r.x[0]), math.exp(r.x[1]), float(r.x[2])
        if L:
            # the spacing: the evidence's (its matched positions scatter by a few cm) refined
            # on the waveform, the other joints moved in 1 cm steps over ±3σ (at least ±0.1 m);
            # the series is kept only if it fits the calibration waveform better than the one
            # dip (a joint the sensor does not feel changes nothing; one at the wrong place
            # adds impacts the record does not have)
            sL = float(e_ev.get("spacing_sigma_m") or 0.05)
            span = min(max(3 * sL, 0.1), 0.5)
            scan_L = sorted((J(_ext(X, d, h, LL)), float(LL)) for LL in L + np.arange(-span, span + 1e-9, 0.01))
            j_single = J(_ext(X, d, h, None))
            # (not where the survey measured the spacing: the waveform sees one joint)
            if not sv:
                L = scan_L[0][1] if scan_L[0][0] < j_single else None
        X = _nearest(X, L, xs)
        d = energy_matched_amplitude(ctx, base, lambda a: _ext(X, a, h, L), d)
        P = {"position_m": X, "depth_m": d, "half_length_m": h}
        if L:
            P["spacing_m"] = L
        return Fit(cause, _ext(X, d, h, L), P)

    def significant(self, fit: Fit, opt, ev: dict | None = None, bands=None, ctx: Ctx | None = None) -> tuple[bool, str]:
        if ev is None:
            return True, ""
        e = ev.get("rail_joint", {})
        sh = float(e.get("score", 0.0))
        n_at = int(e.get("axles_with_impulse_there", 0))
        one = sh >= JOINT_AXLE_SHARE and n_at >= 2
        why = f"residual impulses of at least {JOINT_AXLE_SHARE:.0%} of the axles at one track position (found {sh:.0%})"
        series = "spacing_m" in fit.parameters
        if series:
            ss = float(e.get("series_share", 0.0))
            per = e.get("axles_per_joint") or []
            why += (f", or at the joints of the fitted series (found {ss:.0%} of the axles at "
                    f"{len(per)} joints, {'/'.join(str(n) for n in per)} axles, spacing "
                    f"{fit.parameters['spacing_m']:.2f} m)")
            one = one or (bool(e.get("series")) and ss >= JOINT_AXLE_SHARE and len(per) >= 2)
        if e.get("survey_series"):
            why += (f", or jointed track in the survey (dips every {e['survey_spacing_m']:.2f} m at a median "
                    f"{e['survey_depth_sigma']:.1f} σ, {SURVEY_SERIES_SIGMA:.1f} σ needed)")
            one = True
        ca = e.get("comb_axles") or []
        n_ax = int(e.get("n_axles", 0)) or 1
        need = max(2, math.ceil(JOINT_AXLE_SHARE * n_ax - 1e-9))
        if ca:
            why += (f", or an axle-locked excess of {need} axles or more at one position outside the sensor zone "
                    f"(found {ca[0]} at {e['comb_positions_m'][0]:+.2f} m)")
            one = one or ca[0] >= need
        return one, why

    def first_passage_joints(self, cal: Ctx, base: Extension, fit: Fit | None = None) -> tuple[list, dict]:
        """(positions [m], evidence) of the joint(s) that the calibration passage's impulses
        place (:meth:`evidence` on :func:`impulses` of ``cal`` over ``base``): the position
        where at least JOINT_AXLE_SHARE of the axles meet, and, for a fit that is a series,
        the other joints of the series within the reach."""
        from types import SimpleNamespace
        r = cal.recs[0]
        pa = r.fw.pa
        ti = np.asarray(impulses(cal, base)[0]) + pa.t0
        ev = self.evidence(SimpleNamespace(ti=ti, pa=pa, p=r.fw.p, v=cal.speed, cal=cal, ext=base))
        xs = []
        if ev["best_position_m"] is not None and ev["score"] >= JOINT_AXLE_SHARE and ev["axles_with_impulse_there"] >= 2:
            xs.append(float(ev["best_position_m"]))
        if ev.get("series"):
            xs += [float(x) for x in ev["series_positions_m"]]
        need = max(2, math.ceil(JOINT_AXLE_SHARE * len(r.fw.p.axles) - 1e-9))
        xs += [x for x, n in zip(ev.get("comb_positions_m") or [], ev.get("comb_axles") or []) if n >= need]
        L = (fit.parameters.get("spacing_m") if fit is not None else None) or ev.get("spacing_m")
        if L and xs:
            x0 = xs[0]
            xs += [x0 + j * L for j in range(-3, 4) if j and abs(x0 + j * L - pa.sensor_x) <= SERIES_REACH_M]
        out = []
        for x in xs:
            if all(abs(x - q) > 2 * JOINT_TOL_M for q in out):
                out.append(x)
        return out, ev

    def timing_test(self, positions, val: Ctx, base_val: Extension, first_zone=None) -> dict:
        """The second passage's axle-locked excess at the first passage's joint positions: at
        each position outside both passages' sensor zones (:func:`passage_zone`; the first
        passage's ``first_zone`` (lo, hi) where given) (within ±COMB_POS_TOL_M, the axle
        offsets scaled by 1 ± AXLE_SCALE_REL as in :meth:`evidence`), the number of axles
        whose excess (:func:`axle_excess`) reaches COMB_DB; passed where one position has at
        least JOINT_AXLE_SHARE of the axles (and two or more)."""
        r = val.recs[0]
        pa = r.fw.pa
        ax = np.asarray(r.fw.p.axles, float)
        n_ax = ax.size
        need = max(2, math.ceil(JOINT_AXLE_SHARE * n_ax - 1e-9))
        lo, hi = passage_zone(val, base_val, ax, val.speed, val.t_first, pa.sensor_x, need)
        flo, fhi = first_zone if first_zone is not None else (lo, hi)
        tested = [float(x) for x in positions if not (lo <= x <= hi or flo <= x <= fhi)]
        res = {"positions_m": [float(x) for x in positions], "tested_m": tested, "need": need, "n_axles": n_ax,
               "zone_m": [lo - pa.sensor_x, hi - pa.sensor_x], "first_zone_m": [flo - pa.sensor_x, fhi - pa.sensor_x],
               "best": None, "passed": False}
        if not tested:
            res["test"] = (f"timing: no joint of the first passage outside the sensor zones "
                           f"{flo - pa.sensor_x:+.2f} … {fhi - pa.sensor_x:+.2f} m and {lo - pa.sensor_x:+.2f} … {hi - pa.sensor_x:+.2f} m "
                           f"(the axles' own passage over the sensor: at least {SENSOR_ZONE_M[0]:+.1f} … {SENSOR_ZONE_M[1]:+.1f} m)")
            return res
        dx = np.arange(-COMB_POS_TOL_M, COMB_POS_TOL_M + 1e-9, 0.025)
        best = None
        for x in tested:
            for sc in np.arange(-AXLE_SCALE_REL, AXLE_SCALE_REL + 1e-9, 0.002):
                E, thr = axle_excess(val, base_val, x + dx, ax * (1 + sc), val.speed, val.t_first, pa.sensor_x)
                n = (E >= thr).sum(axis=1)
                n[(x + dx >= lo) & (x + dx <= hi)] = 0      # never found inside the zone
                k = int(np.argmax(n))
                key = (int(n[k]), -abs(float(dx[k])))
                if best is None or key > best[0]:
                    best = (key, x, float(x + dx[k]), 1 + float(sc), thr)
        (n_best, _), x, xv, sc, thr = best
        res.update(best={"first_m": x, "second_m": xv, "axles": n_best, "axle_scale": sc, "threshold_db": thr},
                   passed=n_best >= need)
        res["test"] = (f"timing: {n_best} of {n_ax} axles of the second passage have an excess of {thr:.1f} dB "
                       f"or more (COMB_DB or the passage's {COMB_QUANTILE:.0%} quantile) where the first passage's impulses place a joint ({x:+.2f} m; found at {xv:+.2f} m, "
                       f"within {COMB_POS_TOL_M:.2f} m), {need} needed")
        return res

    def timing_both(self, cal: Ctx, val: Ctx, base: Extension, base_val: Extension, fit: Fit | None = None) -> dict:
        """The timing test in both passage orders (:meth:`timing_test`): the calibration
        passage's joints on the validation passage, and the validation passage's on the
        calibration passage, each outside both passages' own zones (:func:`passage_zone`);
        passed only where both pass. Every axle of both passages strikes the joint, so each
        passage must place it and the other confirm it: on the seen sets every joint case that
        passed in one order passed in the other (h-rail_joint-2, w-rail_joint-1/-2,
        y-rail_joint-0), while x-unmodelled_resonance-0 and y-unmodelled_resonance-2 (no joint)
        passed in one order only (docs/diagnosis_world2.md, "The rail joint's timing null").
        The result is the first order's, with the other order's under ``reverse``."""
        def zone(ctx, ext):
            r = ctx.recs[0]
            ax = r.fw.p.axles
            need = max(2, math.ceil(JOINT_AXLE_SHARE * len(ax) - 1e-9))
            return passage_zone(ctx, ext, ax, ctx.speed, ctx.t_first, r.fw.pa.sensor_x, need)
        za, zb = zone(cal, base), zone(val, base_val)
        pos_a, _ = self.first_passage_joints(cal, base, fit)
        res = self.timing_test(pos_a, val, base_val, first_zone=za)
        pos_b, _ = self.first_passage_joints(val, base_val, fit)
        rev = self.timing_test(pos_b, cal, base, first_zone=zb)
        res["reverse"] = {k: rev[k] for k in ("positions_m", "tested_m", "best", "passed", "test", "zone_m")}
        if res["passed"] and not rev["passed"]:
            res["passed"] = False
            res["test"] += "; not claimed: the other order fails (" + rev["test"] + ")"
        elif res["passed"] and rev["best"] is not None and abs(_modulo(rev["best"]["second_m"] - res["best"]["first_m"], fit)) > 2 * COMB_POS_TOL_M:
            # both orders must find the same joint (each within COMB_POS_TOL_M of its own
            # passage's position, the two passages' positions within that of each other)
            res["passed"] = False
            res["test"] += (f"; not claimed: the other order confirms another position "
                            f"({rev['best']['second_m']:+.2f} m against {res['best']['first_m']:+.2f} m)")
        return res

    def evidence_claim(self, fit: Fit, cal: Ctx, val: Ctx, base: Extension, base_val: Extension,
                       min_gain_pct: float = 0.0) -> dict | None:
        """The timing basis: every axle strikes every joint, so the impacts of the second
        passage (another speed, another train) fall at the times its axles reach the
        positions where the first passage's impulses place the joints. A wheel flat's
        impacts follow its wheel's rotation (2πR apart on the rail, one axle), a voided
        sleeper's the sleeper at the sensor, a rattle's nothing: none of them repeats on the
        axles of another passage at one track position away from the sensor. The waveform
        fit's gain is not needed: the surrogate's dip response need not match the world's."""
        if cal.recs is val.recs:
            return None   # one passage split in two: the same impacts, not a second passage
        sres = self.survey_claim(fit, cal, val)
        if sres["passed"]:
            return sres
        res = self.timing_both(cal, val, base, base_val, fit)
        res["survey"] = sres
        b = res.get("best")
        if res["passed"] and b is not None:
            # the finding reports the fit's position: it must be the joint the timing
            # confirmed (the fit scans 0.75 m back and 0.3 m on from the evidence's position,
            # then moves 0.1 m at most: FIT_REACH_M), not a neighbour the waveform preferred
            X, L = fit.parameters.get("position_m"), fit.parameters.get("spacing_m")
            d = X - b["first_m"] if X is not None else math.inf
            if L:
                d -= round(d / L) * L
            if not -FIT_REACH_M[0] <= d <= FIT_REACH_M[1]:
                res["passed"] = False
                res["test"] += (f"; not claimed: the fitted joint ({X:+.2f} m) is not the one the timing "
                                f"confirmed ({d:+.2f} m from it)")
        return res

    def survey_claim(self, fit: Fit, cal: Ctx, val: Ctx) -> dict:
        """The survey basis: both passages' surveys show the same jointed track
        (:func:`survey_both`), and the fit is a series on it (its position within
        2·SURVEY_TOL_M of a surveyed joint, its spacing within 2·SURVEY_TOL_M of the
        surveys'). The survey is measured, not fitted, so no gain is needed; the two surveys
        are two trolley runs (their noise and datum independent, the rail's roughness common:
        the lattice, not the second survey, is what roughness does not make)."""
        res = survey_both(passage_survey(cal), passage_survey(val))
        res["basis"] = "survey"
        if not res["passed"]:
            return res
        X, L = fit.parameters.get("position_m"), fit.parameters.get("spacing_m")
        d = (X - res["position_m"]) if X is not None else math.inf
        if L:
            d -= round(d / L) * L
        if X is None or not L or abs(d) > 2 * SURVEY_TOL_M or abs(L - res["spacing_m"]) > 2 * SURVEY_TOL_M:
            res["passed"] = False
            res["test"] += (f"; not claimed: the fit ({'no joint' if X is None else f'{X:+.2f} m'}"
                            f"{f', every {L:.2f} m' if L else ', a single dip'}) is not the surveyed series")
        return res

    def agree(self, a: Fit, b: Fit, res: Resolution | None = None) -> tuple[bool, str]:
        """The same joints: on jointed track the two fits' positions agree modulo the spacing
        (each fit places the joint of the series nearest the sensor, but which one that is
        depends on what each passage's impulses showed: two fits one rail length apart are the
        same series) within JOINT_TOL_M, and the spacings within 2·JOINT_TOL_M (the difference
        of two positions each known to JOINT_TOL_M). A series and a single dip do not agree (as
        before: no seen case had a series to measure such a pair on). Two single dips: the same
        position within JOINT_TOL_M."""
        Pa, Pb = a.parameters, b.parameters
        if "position_m" not in Pa or "position_m" not in Pb:
            return False, "a fit has no joint position"
        La, Lb = Pa.get("spacing_m"), Pb.get("spacing_m")
        if bool(La) != bool(Lb):
            # kept from before: no seen case had a series to measure a mixed pair on
            return False, "one fit is a series of joints, the other a single dip"
        L = 0.5 * (La + Lb) if La else None
        d = Pa["position_m"] - Pb["position_m"]
        j = round(d / L) if L else 0
        dX = abs(d - j * L) if L else abs(d)
        ok = dX <= JOINT_TOL_M
        why = (f"positions {Pa['position_m']:.3f} and {Pb['position_m']:.3f} m, "
               + (f"{dX:.3f} m apart modulo the spacing {L:.2f} m ({j:+d} rail lengths)" if L and j else f"{dX:.3f} m apart")
               + f" ({'<=' if ok else '>'} {JOINT_TOL_M:.2f} m)")
        if La and Lb:
            dL = abs(La - Lb)
            ok = ok and dL <= 2 * JOINT_TOL_M
            why += f"; spacings {La:.2f} and {Lb:.2f} m, {dL:.2f} m apart ({'<=' if dL <= 2 * JOINT_TOL_M else '>'} {2 * JOINT_TOL_M:.2f} m)"
        return ok, why

    def param_space(self, fit: Fit, ctx: Ctx, base: Extension):
        e = fit.ext
        X, d, h = e.joints[0][:3]
        if "spacing_m" not in fit.parameters:
            return (np.array([X, math.log(d), h]),
                    lambda z: _ext(z[0], math.exp(z[1]), z[2], None),
                    [2e-3, 0.05, 2e-3], "time",
                    lambda z: {"position_m": z[0], "depth_m": math.exp(z[1]), "half_length_m": z[2]})
        return (np.array([X, math.log(d), h, fit.parameters["spacing_m"]]),
                lambda z: _ext(z[0], math.exp(z[1]), z[2], z[3]),
                [2e-3, 0.05, 2e-3, 2e-3], "time",
                lambda z: {"position_m": z[0], "depth_m": math.exp(z[1]), "half_length_m": z[2], "spacing_m": z[3]})

    def scenario_changes(self, nominal, P: dict) -> tuple[dict, list[str]]:
        one = {"kind": "dip", "depth": P["depth_m"], "length": P["half_length_m"]}
        L = P.get("spacing_m")
        if not L:
            return {"defects.rail_joints": [{"position": P["position_m"], **one}]}, []
        # the series over the train's length plus SCENARIO_REACH_M each side of the sensor
        # (x = 0): every joint the train's wheels cross while it passes; inside the track the
        # time-domain model builds by default (train length + 25 m each side)
        A = float(max(nominal.train.axle_positions(), default=0.0))
        R = A + SCENARIO_REACH_M
        x0 = P["position_m"]
        xs = [x0 + j * L for j in range(math.ceil((-R - x0) / L), math.floor((R - x0) / L) + 1)]
        return ({"defects.rail_joints": [{"position": x, **one} for x in xs]},
                [f"jointed track: {len(xs)} dipped joints every {L:.2f} m from {xs[0]:.2f} to {xs[-1]:.2f} m"])


#: Reach of a series in the extended scenario beyond the train's length, each side [m].
SCENARIO_REACH_M = 20.0


CAUSE = RailJoint()
