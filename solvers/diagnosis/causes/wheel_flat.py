"""A wheel flat: impacts of one wheel, one per revolution (2πR apart along the rail).

Evidence: residual impulses and their periodicity at the wheel's circumference. Fit: for every
axle, the flat's phase from the residual's largest impulses (fine scan on the waveform), the axle
chosen on the impact envelope (the impacts' sizes follow that wheel's distance from the sensor),
then length and phase by least squares; the angular position (phase) is refitted on the
validation data (the nuisance: it changes from run to run). Claim: a residual impulse at half or
more of the fitted flat's impacts near the sensor.
"""
from __future__ import annotations

import math

from dataclasses import replace

import numpy as np
from scipy import optimize

from solvers.diagnosis.causes.base import Cause, Fit, Resolution

#: Largest ratio of two flat lengths fitted on independent data that counts as the same flat
#: [-]. The length is set by the impacts' level (the impact velocity, ∝ L·v/R, makes the
#: impact's amplitude proportional to L): the level of one impact in a 4 ms window of the band
#: above 150 Hz has ~7 degrees of freedom (context.impulses), a 1-σ of 4.34·√(2/7) = 2.3 dB in
#: power, i.e. 10^(2.3/20) = 1.30 in amplitude and so in length.
FLAT_LENGTH_RATIO = 1.30
from solvers.diagnosis.context import (EVENT_REACH_M, WAVEFORM_RESOLVED_SHARE, Ctx, deterministic_share,
                                       event_terms, event_vector, impulses, misfit, misfit_vectors)
from solvers.diagnosis.model import Extension

#: Flat lengths searched by the event fit [m] (the waveform fit's bounds).
EVENT_LENGTH_M = (0.005, 0.15)
#: Matching tolerance of a flat's impact in time, as a distance along the rail [m] (the joint's
#: JOINT_TOL_M: the 4 ms envelope's peak at 20–40 m/s, 4–8 cm, with a margin).
FLAT_TOL_M = 0.12


def flat_events(ctx: Ctx, ext: Extension) -> list:
    """Impact events of the flats of ``ext`` on ``ctx`` (:func:`context.event_terms`): each
    revolution whose impact lies within EVENT_REACH_M of the sensor, on every record, inside
    the data set's window (0.15 s from the record's ends). The model's impact is sought within
    (ℓ + 0.1 m)/v of the geometric contact; the data's interval is ±FLAT_TOL_M/v, at least
    ±5 ms (the phase is fitted per passage, so the impacts are already in place)."""
    r0 = ctx.recs[0]
    p, pa = r0.fw.p, r0.fw.pa
    v = ext.speed if ext.speed is not None else ctx.speed
    tf = ext.t_first if ext.t_first is not None else ctx.t_first
    C = 2 * math.pi * p.R
    fs = pa.fs
    lo = max(ctx.i0 / fs, 0.15)
    hi = min(ctx.i1 / fs, pa.n / fs - 0.15)
    half = max(FLAT_TOL_M / v, 0.005)
    out = []
    for axle, L, ph in ext.flats:
        for m in range(-40, 40):
            X = ph - 20.0 + m * C + L / 2
            if abs(X - pa.sensor_x) > EVENT_REACH_M:
                continue
            t = tf + p.axles[int(axle)] / v + (X - pa.sensor_x) / v - pa.t0
            if not lo < t < hi:
                continue
            for ir in range(len(ctx.recs)):
                out.append((ir, t, (L + 0.1) / v, 0.0, half))
    return out


def size_flat_on_events(ctx: Ctx, base: Extension, axle: int, ph: float):
    """(length [m], RMS event misfit [dB], number of events) of a flat on ``axle`` at phase
    ``ph`` from its impact events (:func:`flat_events`), or None without an event: a scan of
    25 lengths log-spaced over EVENT_LENGTH_M, refined by a bounded scalar search between the
    best one's neighbours (the flat's response is not linear in its length: depth ℓ²/16R)."""
    def J(L):
        e = Extension(flats=((axle, L, ph),))
        evs = flat_events(ctx, e)
        if not evs:
            return None
        pm, _, pred = event_terms(ctx, base, base.merged(e), evs)
        if pm.size == 0:
            return None
        return float(np.sum(event_vector(pm, pred()) ** 2)), int(pm.size)
    Ls = np.geomspace(EVENT_LENGTH_M[0], EVENT_LENGTH_M[1], 25)
    vals = [J(float(L)) for L in Ls]
    if any(v is None for v in vals):
        return None
    Jv = np.array([v[0] for v in vals])
    i = int(np.argmin(Jv))
    a, b = Ls[max(i - 1, 0)], Ls[min(i + 1, Ls.size - 1)]
    r = optimize.minimize_scalar(lambda lx: J(math.exp(lx))[0], bounds=(math.log(a), math.log(b)),
                                 method="bounded", options={"xatol": 5e-3})
    L, val = (math.exp(float(r.x)), float(r.fun)) if r.fun < Jv[i] else (float(Ls[i]), float(Jv[i]))
    return L, math.sqrt(val), vals[i][1]


class WheelFlat(Cause):
    name = "wheel_flat"
    impact = True
    bias_dominated = ("length_m", "depth_m", "phase_m")
    uses = ("impulse timing (one wheel's impacts a circumference apart), the impact envelope (which axle), "
            "the waveform (phase; the length where the model predicts the impact band's waveform), the impact "
            "events (the length and the validated gain where it does not: the largest 4 ms power above 150 Hz "
            "at each revolution's impact against the model's expectation of it, roughness included)")

    def evidence(self, obs) -> dict:
        ti, travel, p = obs.ti, obs.travel, obs.p
        C = 2 * math.pi * p.R
        R_flat = float(abs(np.exp(2j * np.pi * travel / C).mean())) if ti.size >= 2 else 0.0
        spacing = np.diff(travel)
        return {"n_impulses": int(ti.size), "impulse_travel_m": travel.round(3).tolist(),
                "wheel_circumference_m": C,
                "periodicity_at_circumference": R_flat,
                "median_spacing_m": float(np.median(spacing)) if spacing.size else None,
                "score": R_flat * min(ti.size / 4.0, 1.0)}

    def fit(self, ctx: Ctx, base: Extension, ev: dict) -> Fit:
        return _fit_flat(ctx, base, ev)

    def transfer(self, fit: Fit, val: Ctx, base: Extension) -> Extension:
        e = fit.ext
        if not e.flats:
            return e
        C = 2 * math.pi * val.recs[0].fw.p.R
        axle, L, _ = e.flats[0]
        cands = _flat_phase_candidates(val, base, axle, L) or list(np.linspace(0, C, 12, endpoint=False))
        best = _best_flat_phase(val, base, axle, L, cands)
        return Extension(flats=((axle, L, best[0]),))

    def impact_events(self, ctx: Ctx, base: Extension, ext: Extension) -> list:
        return flat_events(ctx, ext)

    def retune(self, ctx: Ctx, ext: Extension) -> Extension:
        """Re-fit the phase of flats already in the model after another cause changed it."""
        if not ext.flats:
            return ext
        C = 2 * math.pi * ctx.recs[0].fw.p.R
        flats = list(ext.flats)
        for i, (axle, L, ph) in enumerate(flats):
            others = tuple(f for j, f in enumerate(flats) if j != i)
            rest = replace(ext, flats=others)
            ph1, _ = _best_flat_phase(ctx, rest, axle, L, [ph])
            flats[i] = (axle, L, ph1 % C)
        return replace(ext, flats=tuple(flats))

    def significant(self, fit: Fit, opt, ev: dict | None = None, bands=None, ctx: Ctx | None = None) -> tuple[bool, str]:
        if ev is None or ctx is None:
            return True, ""
        mt, pr = _flat_impulse_match(fit, ctx, ev)
        return (pr > 0 and mt >= max(1, math.ceil(0.5 * pr)),
                f"a residual impulse at half or more of the fitted flat's impacts near the sensor (found {mt} of {pr})")

    def agree(self, a: Fit, b: Fit, res: Resolution | None = None) -> tuple[bool, str]:
        """The same axle and lengths within FLAT_LENGTH_RATIO (the phase is a per-run nuisance)."""
        (ka, La), (kb, Lb) = ((f.parameters.get("axle"), f.parameters.get("length_m", 0.0)) for f in (a, b))
        if not (La > 0 and Lb > 0):
            return False, "a fit found no flat (no impulse in its residual)"
        if int(ka) != int(kb):
            return False, f"different axles ({int(ka)} and {int(kb)})"
        r = max(La / Lb, Lb / La)
        return (r <= FLAT_LENGTH_RATIO,
                f"same axle {int(ka)}; lengths {La * 1e3:.1f} and {Lb * 1e3:.1f} mm, ratio {r:.3f} "
                f"{'<=' if r <= FLAT_LENGTH_RATIO else '>'} {FLAT_LENGTH_RATIO:.2f}")

    def param_space(self, fit: Fit, ctx: Ctx, base: Extension):
        e = fit.ext
        R = ctx.recs[0].fw.p.R
        if not e.flats:
            return None
        axle, L, ph = e.flats[0]
        return (np.array([L, ph]), lambda z: Extension(flats=((axle, z[0], z[1]),)), [1e-3, 2e-3], "time",
                lambda z: {"length_m": z[0], "depth_m": z[0] ** 2 / (16 * R), "phase_m": z[1]})

    def scenario_changes(self, nominal, P: dict) -> tuple[dict, list[str]]:
        return {"defects.wheel_flats": [{"axle": P["axle"], "length": P["length_m"], "phase": P["phase_m"]}]}, []


def _flat_phase_candidates(ctx, base, axle, L):
    """Flat phases [m] at which the impulses of the residual would be this wheel's impacts."""
    p = ctx.recs[0].fw.p
    C = 2 * math.pi * p.R
    pa = ctx.recs[0].fw.pa
    ti, hi, _, _ = impulses(ctx, base)
    inside = (ti >= ctx.i0 / pa.fs) & (ti < ctx.i1 / pa.fs)
    ti, hi = ti[inside] + pa.t0, hi[inside]
    order = np.argsort(hi)[::-1][:3]
    X = ctx.speed * (ti[order] - (ctx.t_first + p.axles[axle] / ctx.speed)) + pa.sensor_x
    return [float((x + 20.0 - L / 2) % C) for x in X]


def _best_flat_phase(ctx, base, axle, L, cands):
    """Phase [m] minimising the time misfit: fine scan ±6 cm around each candidate."""
    C = 2 * math.pi * ctx.recs[0].fw.p.R
    J = lambda ph: misfit(ctx, base.merged(Extension(flats=((axle, L, ph % C),))), "time")  # noqa: E731
    best = (0.0, math.inf)
    for c in cands:
        for x in c + np.arange(-0.06, 0.0601, 0.005):
            v = J(x)
            if v < best[1]:
                best = (float(x), v)
    r = optimize.minimize_scalar(J, bounds=(best[0] - 0.005, best[0] + 0.005), method="bounded",
                                 options={"xatol": 2e-4})
    if r.fun < best[1]:
        best = (float(r.x), float(r.fun))
    return best[0] % C, best[1]


def _fit_flat(ctx: Ctx, base: Extension, ev: dict) -> Fit:
    p = ctx.recs[0].fw.p
    C = 2 * math.pi * p.R
    best = None
    for axle, d in enumerate(p.axles):
        for length in (0.045,):
            cands = _flat_phase_candidates(ctx, base, axle, length)
            if not cands:       # no impulse in the residual: nothing a flat could explain
                return Fit("wheel_flat", Extension(), {"axle": 0, "length_m": 0.0, "depth_m": 0.0, "phase_m": 0.0},
                           nuisance="no impulse in the residual")
            ph1, val = _best_flat_phase(ctx, base, axle, length, cands)
            # which wheel: the impact envelope (the impacts' sizes follow that wheel's distance
            # from the sensor; the waveform alone cannot tell axle k at phase φ from axle j at
            # φ + d_k − d_j, whose impacts come at the same times)
            imp = misfit(ctx, base.merged(Extension(flats=((axle, length, ph1),))), "impact")
            if best is None or imp < best[3]:
                best = (axle, length, ph1, imp)
    axle, length, ph, _ = best
    fun = lambda z: misfit_vectors(ctx, base.merged(Extension(flats=((axle, z[0], z[1]),))), "time")  # noqa: E731
    r = optimize.least_squares(fun, [length, ph], bounds=([0.005, ph - 0.02], [0.15, ph + 0.02]), max_nfev=40, diff_step=[1e-2, 1e-4])
    L, ph = float(r.x[0]), float(r.x[1] % C)
    # the length: on the waveform where the model predicts the impact band's waveform (a survey
    # giving the rail there), else on the impact events (the waveform least squares shrinks a
    # defect whose surroundings it cannot predict: world 2, −49 % on a held-out flat)
    sh = deterministic_share(ctx, base)
    sized_on = f"waveform; length fitted on the waveform (deterministic share of the impact band {sh:.2f})"
    if sh < WAVEFORM_RESOLVED_SHARE:
        sz = size_flat_on_events(ctx, base, axle, ph)
        if sz is None:
            sized_on = sized_on[:-1] + f"; no impact event of the flat within {EVENT_REACH_M} m of the sensor)"
        else:
            L = sz[0]
            sized_on = (f"impact events; length fitted on {sz[2]} impact events (the model's deterministic "
                        f"share of the impact band {sh:.2f} < {WAVEFORM_RESOLVED_SHARE}: the roughness's phase unknown there)")
    return Fit("wheel_flat", Extension(flats=((axle, L, ph),)), {"axle": axle, "length_m": L, "depth_m": L ** 2 / (16 * p.R), "phase_m": ph},
               nuisance="flat angular position (phase) refitted on the validation data", sized_on=sized_on)


def _flat_impulse_match(fit: Fit, ctx: Ctx, ev: dict) -> tuple[int, int]:
    """(matched, predicted): impacts of the fitted flat within ±2.5 m of the sensor, and how
    many of them have a detected residual impulse within 8 ms (:func:`impulses`)."""
    if not fit.ext.flats:
        return 0, 0
    axle, L, ph = fit.ext.flats[0]
    r = ctx.recs[0]
    p, pa = r.fw.p, r.fw.pa
    v = ctx.speed
    C = 2 * math.pi * p.R
    t_lo = pa.t0 + ctx.i0 / pa.fs + 0.1
    t_hi = pa.t0 + ctx.i1 / pa.fs - 0.1
    travel = np.asarray(ev.get("wheel_flat", {}).get("impulse_travel_m", []), float)
    t_imp = ctx.t_first + travel / v
    n_pred = n_match = 0
    for m in range(-40, 40):
        X = ph - 20.0 + m * C + L / 2
        if abs(X - pa.sensor_x) > 2.5:
            continue
        t = ctx.t_first + p.axles[int(axle)] / v + (X - pa.sensor_x) / v
        if not (t_lo < t < t_hi):
            continue
        n_pred += 1
        n_match += int(t_imp.size > 0 and float(np.min(np.abs(t_imp - t))) < 0.008)
    return n_match, n_pred


CAUSE = WheelFlat()
