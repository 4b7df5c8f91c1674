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

from solvers.diagnosis.causes.base import Cause, Fit, Resolution, SearchBound

#: Largest ratio of two flat lengths fitted on independent data that counts as the same flat
#: [-]. The length is set by the impacts' level (the impact velocity, ∝ L·v/R, makes the
#: impact's amplitude proportional to L): the level of one impact in a 4 ms window of the band
#: above 150 Hz has ~7 degrees of freedom (context.impulses), a 1-σ of 4.34·√(2/7) = 2.3 dB in
#: power, i.e. 10^(2.3/20) = 1.30 in amplitude and so in length.
FLAT_LENGTH_RATIO = 1.30
#: Range of flat lengths searched [m] (least squares from the 45 mm start).
FLAT_LENGTH_SEARCH = (0.005, 0.15)
from solvers.diagnosis.context import Ctx, impulses, misfit, misfit_vectors
from solvers.diagnosis.model import Extension


class WheelFlat(Cause):
    name = "wheel_flat"
    impact = True
    bias_dominated = ("length_m", "depth_m", "phase_m")
    uses = "impulse timing (one wheel's impacts a circumference apart), impact envelope, the waveform"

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

    def search_bounds(self, fit: Fit, ctx: Ctx) -> dict[str, SearchBound]:
        """The length over FLAT_LENGTH_SEARCH (log), at FLAT_LENGTH_RATIO (the impact level's
        1-σ, :meth:`agree`); none where the fit found no flat (length 0)."""
        if not fit.parameters.get("length_m", 0.0) > 0:
            return {}
        return {"length_m": SearchBound(FLAT_LENGTH_SEARCH[0], FLAT_LENGTH_SEARCH[1], FLAT_LENGTH_RATIO, True,
                                        f"the impact level's 1-sigma in length, {FLAT_LENGTH_RATIO:g} (FLAT_LENGTH_RATIO)")}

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
    r = optimize.least_squares(fun, [length, ph], bounds=([FLAT_LENGTH_SEARCH[0], ph - 0.02], [FLAT_LENGTH_SEARCH[1], ph + 0.02]), max_nfev=40, diff_step=[1e-2, 1e-4])
    L, ph = float(r.x[0]), float(r.x[1] % C)
    return Fit("wheel_flat", Extension(flats=((axle, L, ph),)), {"axle": axle, "length_m": L, "depth_m": L ** 2 / (16 * p.R), "phase_m": ph}, nuisance="flat angular position (phase) refitted on the validation data")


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
