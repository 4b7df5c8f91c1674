"""A wheel flat: impacts of one wheel, one per revolution (2πR apart along the rail).

Evidence: residual impulses and their periodicity at the wheel's circumference. Fit: for every
axle, the flat's phase from the residual's largest impulses (fine scan on the waveform), the axle
chosen on the impact envelope (the impacts' sizes follow that wheel's distance from the sensor),
then length and phase by least squares; the angular position (phase) is refitted on the
validation data (the nuisance: it changes from run to run). Effect test: a residual impulse at
half or more of the fitted flat's impacts near the sensor, or the flat's revolution series on the
calibration data. Own evidence (the "evidence" claim basis, :meth:`WheelFlat.evidence_claim`):
on each passage, SERIES_MIN_RUN impulses one wheel revolution apart that both channels show.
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
from solvers.diagnosis.context import Ctx, channel_pair, impulses, misfit, misfit_vectors
from solvers.diagnosis.model import Extension

#: Relative range of the flat wheel's circumference around the nominal 2πR searched by the
#: revolution series [-]: a fleet's wheels differ from the nominal radius — a wheel is reprofiled
#: from ~920 to ~840 mm diameter over its life, ±4.5 % around the mean (assumed: the usual new and
#: last-turning diameters of a 920 mm wheel); world 2's car types give −2.2 … +1.1 % (R = 0.440 and
#: 0.455 m against the nominal 0.45 m, the contact seeing the consist's mean). ±3 % lost the
#: second passage of t-wheel_flat-2 (MM consist, its 7 impacts at 2πR' = 2.696 m, −4.6 %, 2.5 %
#: below the consist's own 2πR: not traced); ±4.5 % kept the null at 0 of 149 (docs/diagnosis_world2.md,
#: "Wheel flats: their own evidence").
SERIES_C_REL = 0.045
#: Jitter allowed between an impulse of the series and one revolution period after the previous
#: one [s]: the detector's 4 ms power box locates a peak to ±2 ms (context.impulses), twice for
#: a difference.
SERIES_TOL_S = 0.004
#: Impulses in a revolution series on both channels (sleeper and rail: the same impacts, each
#: within ±SERIES_TOL_S on the two) that the flat's own evidence needs on EACH passage [-]
#: (:meth:`WheelFlat.evidence_claim`). Read off the tuning sets' flats and nulls (t-, h-, v-, w-,
#: x-) and checked on y-/z-/a- (docs/diagnosis_world2.md, "Wheel flats: their own evidence"):
#: a passage's impulses make chance runs of 2 (axles a wheelbase apart near 2πR; corrugation and
#: resonances, whose impulses are dense) and up to 4 on one passage (t-corrugation-2), never 3
#: on both (0 of 149 seen non-flat cases).
SERIES_MIN_RUN = 3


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
        series = []
        for ip, (recs, vv, tf) in enumerate(obs.per_passage):
            # the calibration model on another passage: its speed scales with the reported one,
            # its first-axle time is its own (as evidence.transfer_evidence)
            e = obs.ext if ip == 0 else replace(obs.ext, speed=None if obs.ext.speed is None else vv * obs.ext.speed / obs.v,
                                                t_first=None)
            series.append(passage_series(Ctx(recs, 0, recs[0].fw.pa.n, vv, tf, f"passage {ip}"), e))
        return {"n_impulses": int(ti.size), "impulse_travel_m": travel.round(3).tolist(),
                "wheel_circumference_m": C,
                "periodicity_at_circumference": R_flat,
                "median_spacing_m": float(np.median(spacing)) if spacing.size else None,
                "revolution_series_run": [x["run"] for x in series],
                "revolution_series_circumference_m": [x["circumference_m"] for x in series],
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
        """A residual impulse at half or more of the fitted flat's impacts near the sensor, or
        the flat's own revolution series on the calibration data (SERIES_MIN_RUN impulses one
        revolution apart on both channels): where the fit went to another wheel or a wrong
        first-axle time put its impacts elsewhere (world 2, a-wheel_flat-1: passage 0's
        envelope alignment 22 m off), the impacts are in the data all the same."""
        if ev is None or ctx is None:
            return True, ""
        mt, pr = _flat_impulse_match(fit, ctx, ev)
        run = (ev.get("wheel_flat", {}).get("revolution_series_run") or [0])[0]
        ok = pr > 0 and mt >= max(1, math.ceil(0.5 * pr))
        why = (f"a residual impulse at half or more of the fitted flat's impacts near the sensor (found {mt} of {pr})"
               f", or a revolution series of {SERIES_MIN_RUN} on both channels of the calibration data (found {run})")
        return ok or run >= SERIES_MIN_RUN, why

    def evidence_claim(self, fit: Fit, cal: Ctx, val: Ctx, base: Extension, base_val: Extension,
                       min_gain_pct: float = 0.0) -> dict | None:
        """The flat's own evidence: on EACH passage, SERIES_MIN_RUN or more residual impulses
        one revolution of a wheel apart (period 2πR'/v, R' within SERIES_C_REL of the nominal
        radius), the same impulses on the sleeper and the rail channel (:func:`passage_series`),
        each passage at its own speed. What the gain cannot show: the fitted flat's impacts
        are scored on the validation passage at a refitted phase and a wheel chosen from the
        impact envelope, which a first-axle time off by a wheelbase or more (no detector)
        turns into another wheel's; the impacts' period does not depend on either. Needs the
        two channels (one channel: None)."""
        if channel_pair(cal.recs) is None or channel_pair(val.recs) is None:
            return None
        sc, sv = passage_series(cal, base), passage_series(val, base_val)
        ok = sc["run"] >= SERIES_MIN_RUN and sv["run"] >= SERIES_MIN_RUN
        fmt = lambda x: f"{x['run']}" + (f" (2πR' = {x['circumference_m']:.3f} m)" if x["circumference_m"] else "")  # noqa: E731
        return {"passed": bool(ok), "runs": [sc["run"], sv["run"]],
                "circumference_m": [sc["circumference_m"], sv["circumference_m"]],
                "test": (f"impulses one wheel revolution apart on both channels: calibration {fmt(sc)}, "
                         f"validation {fmt(sv)} ({'both' if ok else 'not both'} >= {SERIES_MIN_RUN})")}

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


def passage_series(ctx: Ctx, ext: Extension) -> dict:
    """The revolution series (:func:`chain_of`) of the impulses that the sleeper and the rail
    channel of ``ctx`` both show (each within ±SERIES_TOL_S of one on the other channel): one
    wheel's impacts reach both sensors; a chance impulse of one channel (noise, a rattle, a
    loose sensor's landing) does not. One channel only: no series (run 0; the rule's null was
    measured on the two channels, not on one)."""
    pair = channel_pair(ctx.recs)
    if pair is None:
        return {"run": 0, "circumference_m": None, "times_s": []}
    a, b = (revolution_series(ctx, ext, k)["impulses_s"] for k in pair)
    b = np.asarray(b, float)
    both = [x for x in a if b.size and float(np.min(np.abs(b - x))) <= SERIES_TOL_S]
    return chain_of(both, ctx.speed, 2 * math.pi * ctx.recs[0].fw.p.R)


def revolution_series(ctx: Ctx, ext: Extension, rec: int = 0) -> dict:
    """The longest run of residual impulses of record ``rec`` of ``ctx`` one wheel revolution
    apart: consecutive impulses whose spacing is the same period T = C'/v (C' within
    2πR·(1 ± SERIES_C_REL), each within ±SERIES_TOL_S of the previous one + T).

    A flat strikes once per revolution of its wheel, so its impacts near the sensor form such a
    run (world 2's seen flats: 2–5 detected impacts within ±6 m, benchmarks/flat_impacts.py); the
    axles passing the sensor (spacings: the wheelbase, 2.45–2.6 m, then 11–12 m and 4.5 m)
    make at most two in a row at a wheelbase close to 2πR. Returns {'run': impulses in the run,
    'circumference_m': C' = v·T of the run (None for a run of one), 'times_s': its impulses
    [s, absolute], 'impulses_s': every impulse of the record [s, absolute]}."""
    r = ctx.recs[rec]
    sub = Ctx([r] + [x for j, x in enumerate(ctx.recs) if j != rec], 0, r.fw.pa.n, ctx.speed, ctx.t_first, ctx.label)
    ti, _, _, _ = impulses(sub, ext)
    ti = np.sort(ti + r.fw.pa.t0)
    out = chain_of(ti, ctx.speed, 2 * math.pi * r.fw.p.R)
    out["impulses_s"] = ti.round(4).tolist()
    return out


def chain_of(ti, v: float, C: float) -> dict:
    """The longest run of the sorted times ``ti`` [s] one period T = C'/v apart,
    C' within C·(1 ± SERIES_C_REL) (:func:`revolution_series`)."""
    ti = np.asarray(ti, float)
    T_lo, T_hi = C * (1 - SERIES_C_REL) / v, C * (1 + SERIES_C_REL) / v
    best = {"run": int(min(ti.size, 1)), "circumference_m": None, "times_s": ti[:1].round(4).tolist()}
    for i in range(ti.size):
        for j in range(i + 1, ti.size):
            T = ti[j] - ti[i]
            if T > T_hi + SERIES_TOL_S:
                break
            if T < T_lo - SERIES_TOL_S:
                continue
            chain = [ti[i], ti[j]]
            while True:
                nxt = ti[np.abs(ti - (chain[-1] + T)) <= SERIES_TOL_S]
                if not nxt.size:
                    break
                chain.append(float(nxt[np.argmin(np.abs(nxt - (chain[-1] + T)))]))
            while True:
                prv = ti[np.abs(ti - (chain[0] - T)) <= SERIES_TOL_S]
                if not prv.size:
                    break
                chain.insert(0, float(prv[np.argmin(np.abs(prv - (chain[0] - T)))]))
            Tm = (chain[-1] - chain[0]) / (len(chain) - 1)
            # the run's mean period within the range, to the jitter of its two ends
            slack = SERIES_TOL_S / (len(chain) - 1)
            if len(chain) > best["run"] and T_lo - slack <= Tm <= T_hi + slack:
                best = {"run": len(chain), "circumference_m": float(v * Tm), "times_s": np.round(chain, 4).tolist()}
    return best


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
