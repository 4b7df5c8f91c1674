"""Diagnosis orchestrator: baseline, evidence, candidate fits, validated gain, ranking, rounds.

The parts (issue 10 item 5): the data and misfits in :mod:`solvers.diagnosis.context`, one
module per cause in :mod:`solvers.diagnosis.causes` (evidence, fit, nuisance transfer, claim
test, parameter space, bias notes, scenario changes) behind
:class:`~solvers.diagnosis.causes.base.Cause`, the shared evidence in
:mod:`solvers.diagnosis.evidence`, the uncertainty in :mod:`solvers.diagnosis.uncertainty`,
the verdict in :mod:`solvers.diagnosis.verdict`. This module runs the protocol below and holds
the claim rule common to every cause.

Protocol (docs/diagnosis.md):

1. Baseline: the nominal scenario through the surrogate (:mod:`solvers.diagnosis.model`),
   aligned in time (wheel-detector time if given, else envelope cross-correlation), residual
   and metrics (RMSD eq 24 of paper 000, peaks, growth/decay, RMS, dB differences, 1/3-octave
   differences, coherence).
2. Evidence: one extractor per cause of the catalogue, from the residual (numbers + arrays).
3. Candidates: one model extension per cause, fitted (scipy.optimize) on the calibration data.
4. Validation: the fitted extension, with only its per-passage nuisance parameters refitted
   (the angular position of a wheel flat, which differs from run to run), is scored on data
   the fit did not see: another passage, or with a single passage its second half (the record
   split between the two bogies: disjoint samples, other axles over other rail).
   Gain = 100·(1 − misfit_after/misfit_before) [%] on the cause's primary misfit.
5. Ranking by the combined validated gain (mean of the time and the spectral gains, so that a
   candidate that fixes one view of the data by spoiling the other ranks low); a cause is
   claimed when its gain on its primary misfit reaches ``min_gain_pct``, its combined gain at
   least half of that, and its parameters differ from the nominal by more than their stated
   effect threshold ("gain" basis); the other view of the data (band levels or waveform)
   must not be made worse, except for a cause whose parameters that view cannot judge
   (``Cause.other_view_judges``: the speed factor, world 2 tuning). Below its threshold a
   candidate is claimed on "agreement" when, fitted again independently on the validation data over the validation
   model, the two fits agree (the cause's :meth:`~solvers.diagnosis.causes.base.Cause.agree`:
   the same axle and length, joint position, wavelength, frequency … within their resolution),
   both fits pass the effect test, its validated gain reaches half its threshold
   (``AGREEMENT_MIN_GAIN_FRACTION``) and the other view is not made worse — for the causes whose agreement is evidence (``Cause.agreement_claims``: not
   the stiffness and damping factors, whose model-form bias on nominal track agrees with
   itself, nor the void and the resonance, whose spurious fits agree too; world 2 tuning,
   benchmarks/calibrate_claims.py ``--agreement``). The agreement is tested only where the
   effect test passed and the gain is positive but below the threshold: it costs a second fit.
   Below both, a cause with a claim basis on its own evidence (``Cause.evidence_claim``) is
   claimed on "evidence" when that test passes on the validation data with the calibration
   fit's parameters, its effect test passed, its primary gain is not below −MAX_WORSE_PCT and
   the other view is not made worse: the void's gain on the sleeper/rail transfer (issue 10:
   without a survey nearly all of the model is the random-roughness response, which has no
   phase and no void, so the band levels cannot show it). On whatever basis, no claim from a
   fit whose key parameter lies at a bound of the range it searched (:func:`bound_test`,
   ``Cause.search_bounds``: within the cause's stated resolution of the bound — its agreement
   tolerance — or within its 1-σ): the optimum lies outside the range, or the extension soaks
   up another effect, and the finding says so (``bound_test``). Claimed
   causes are added greedily (up to ``max_causes``) and the search is repeated on the extended
   model. Nothing claimed → ``none``. What remains is reported as the unexplained residual.
6. Uncertainty of a claimed finding's parameters: Gauss–Newton covariance of its misfit vector
   at the optimum, the residual variance inflated by n/n_eff for its autocorrelation
   (:func:`parameter_uncertainty`).
"""
from __future__ import annotations

import logging
import math
import time

import numpy as np

from solvers.config import Scenario, with_changes
from solvers.diagnosis.causes import REGISTRY, Fit, get
from solvers.diagnosis.causes.base import Resolution
from solvers.diagnosis.causes.rail_joint import JOINT_AXLE_SHARE  # noqa: F401  (re-exported)
from solvers.diagnosis.context import WAVEFORM_KNOWN_RMSD, Ctx, make_contexts, misfit, split_data
from solvers.diagnosis.evidence import evidence
from solvers.diagnosis.inputs import PRIMARY_METRIC, DiagnosisInput
from solvers.diagnosis.model import Extension
from solvers.diagnosis.uncertainty import (UNCERTAINTY_NOTE, effective_samples,  # noqa: F401  (re-exported)
                                           gauss_newton_covariance, parameter_uncertainty)
from solvers.diagnosis.verdict import assess, unexplained_residual  # noqa: F401  (re-exported)

log = logging.getLogger(__name__)

#: Parameters whose statistical 1-σ is not reported as their uncertainty, per cause
#: (``Cause.bias_dominated``; docs/diagnosis.md "Uncertainty"): a model-form bias of 20–100 σ
#: in the truth world (flat length −12 … −19 % at σ 0.2–1 %; corrugation amplitude −14 … +8 %
#: at σ 0.3–0.6 %, energy-matched, not a least-squares optimum); the flat's phase is a per-run
#: nuisance without a checked truth; the void's gap misfit is many-valued (benchmark seed 1:
#: −34 % = 9 σ, in another valley: a local curvature says nothing of it).
BIAS_DOMINATED = {n: c.bias_dominated for n, c in REGISTRY.items() if c.bias_dominated}


def fit_cause(cause: str, ctx: Ctx, base: Extension, ev: dict) -> Fit:
    """Fit the extension of ``cause`` on ``ctx`` on top of ``base`` (its module's ``fit``)."""
    return get(cause).fit(ctx, base, ev)


def transfer(fit: Fit, val: Ctx, base: Extension) -> Extension:
    """The fitted extension for the validation data: only nuisance parameters refitted."""
    return get(fit.cause).transfer(fit, val, base)


#: Largest loss [%] of the band-level misfit an impact cause may cause and be claimed. The
#: band levels after the roughness fit hardly see an impact's presence but do see the
#: surrogate's impact response being ~1.2× too strong (docs/diagnosis.md, Known gaps):
#: a right joint cost 13 % there (world 1, 18 m/s); the evidence is the impulse timing.
MAX_OTHER_LOSS_PCT = 20.0
#: Largest loss [%] of the waveform RMSD a spectral cause may cause and be claimed: a shaper
#: that spoils the record is no cause (the voided sleeper fitted to rattles lost 5–30 %), but
#: without a survey the waveform RMSD is ~1 and moves by tenths of a per cent either way.
MAX_WORSE_PCT = 2.0


#: Smallest validated gain on the primary misfit with which a candidate may be claimed on the
#: agreement of its two independent fits, as a fraction of its gain threshold [-]: half, the
#: floor the gain basis already sets on the combined gain. The threshold is the largest gain
#: a spurious fit reaches; agreement stands in for the margin above it, not for the cause
#: explaining a part of the data. Measured on world 2's tuning cases (round 0,
#: benchmarks/calibrate_claims.py --agreement): two fits on data WITHOUT the cause agreed with
#: gains of 0.1 % (t-none-0: a corrugation of 92.2/92.1 mm — both passages run over the same
#: rail, whose random roughness has the same strongest component on both), 0.8 % (t-rattle-0:
#: speed factors 0.980/0.988, the record's two halves) and 8.8 % of 25 (t-drift-0: void).
AGREEMENT_MIN_GAIN_FRACTION = 0.5
#: The agreement is tested (and recorded) from any positive gain: the calibration reads it.
AGREEMENT_MIN_GAIN_PCT = 0.0


def bound_test(cause: str, fit: Fit, ctx: Ctx, sigma: dict | None = None) -> tuple[dict, str]:
    """({key parameter: {value, bound, side, tolerance, resolution_note}} for those at a bound of
    their search, the reason in words or ""): the fit on ``ctx`` against the ranges its cause
    states (:meth:`Cause.search_bounds`). A parameter lies at a bound when it is within
    max(its stated resolution, its 1-σ in ``sigma`` where given) of it
    (:meth:`SearchBound.at`); the resolution is the one of the cause's agreement test (two
    values closer than it are one value at the cause's resolution), so a value that close
    cannot be told from the bound value. Such a fit is no evidence of the parameter: the
    optimum lies outside the range searched, or the extension soaks up another effect."""
    sigma = sigma or {}
    hits, words = {}, []
    for k, sb in get(cause).search_bounds(fit, ctx).items():
        x = fit.parameters.get(k)
        if not isinstance(x, (int, float)):
            continue
        a = sb.at(float(x), float(sigma.get(k, 0.0) or 0.0))
        if a is None:
            continue
        side, b, tol = a
        hits[k] = {"value": float(x), "bound": float(b), "side": side, "search_range": [sb.lo, sb.hi],
                   "tolerance": (math.exp(tol) if sb.log else tol), "log": sb.log, "resolution_note": sb.why}
        within = (f"within a factor {math.exp(tol):.3g}" if sb.log else f"within {tol:.3g}")
        words.append(f"{k} fitted at {x:.4g}, {within} of the {side} search bound {b:.4g} "
                     f"(range {sb.lo:.4g}–{sb.hi:.4g}; resolution: {sb.why})")
    if not words:
        return {}, ""
    return hits, ("; ".join(words) + ": the optimum lies outside the range searched, or the extension "
                  "soaks up another effect; a fit at its search bound is no evidence of its value")


def _validation_evidence(cal: Ctx, val: Ctx, base_val: Extension) -> dict:
    """The evidence of the validation data over its model (what the cause's fit on it reads):
    :func:`evidence` with the data sets' roles swapped. Cached on the record per window and
    model: every candidate of a round refitted there reads the same."""
    cache = val.recs[0].cache
    key = ("EVIDENCE_VALIDATION", val.i0, val.i1, repr(base_val))
    if key not in cache:
        per = [(val.recs, val.speed, val.t_first)]
        if cal.recs is not val.recs:
            per.append((cal.recs, cal.speed, cal.t_first))
        cache[key] = evidence(val, cal, base_val, per)[0]
    return cache[key]


def _agreement(cause: str, fit: Fit, cal: Ctx, val: Ctx, base_val: Extension, opt) -> dict:
    """Fit ``cause`` again, independently, on the validation data over ``base_val`` and
    compare the two fits (:meth:`Cause.agree`). Returns the row's agreement keys; a failure of
    the second fit is reported as no agreement, with its reason (the candidate stands)."""
    t0 = time.perf_counter()
    c = get(cause)
    try:
        ev_val = _validation_evidence(cal, val, base_val)
        fit_b = fit_cause(cause, val, base_val, ev_val)
        sig_b, _ = c.significant(fit_b, opt, ev_val, val.recs[0].bands, val)
        ok, why = c.agree(fit, fit_b, Resolution.of(cal, val))
    except (ValueError, ArithmeticError, np.linalg.LinAlgError, RuntimeError, IndexError) as exc:
        log.warning("diagnosis candidate %s: validation fit failed: %s", cause, exc)
        return {"agreement": None, "agreement_reason": f"the fit on the validation data failed: {type(exc).__name__}: {exc}",
                "validation_fit_parameters": {}, "validation_fit_significant": None,
                "agreement_seconds": time.perf_counter() - t0}
    return {"agreement": bool(ok), "agreement_reason": why, "validation_fit_parameters": fit_b.parameters,
            "validation_fit_significant": bool(sig_b), "agreement_seconds": time.perf_counter() - t0}


def candidate_task(inp_json: dict, cause: str, base_json: dict) -> dict:
    """One independent candidate fit (the unit the job engine runs in parallel).

    Returns a JSON-able row: cause, parameters, misfits before/after on calibration and
    validation, gain [%].
    """
    inp = DiagnosisInput.model_validate(inp_json)
    base = _ext_from_json(base_json)
    p, per = make_contexts(inp)
    cal, val, how = split_data(per)
    ev, _ = evidence(cal, val, base, per)
    return _evaluate(cause, cal, val, base, ev, inp.options)


def _evaluate(cause, cal, val, base, ev, opt, base_val=None) -> dict:
    """:func:`_evaluate_fit`, with a numerical failure of the candidate reported, not raised.

    A candidate whose fit fails (an optimiser's error, a singular system, a non-finite misfit)
    is a finding of its own — "could not be fitted, because …" — and the other candidates go
    on: one cause's numerical trouble says nothing about the input, so it must neither end the
    diagnosis nor reach the user as a bad-input error.
    """
    t0 = time.perf_counter()
    try:
        row = _evaluate_fit(cause, cal, val, base, ev, opt, base_val)
        bad = [k for k, v in row.items() if isinstance(v, float) and not math.isfinite(v)]
        if bad:
            raise FloatingPointError(f"non-finite {', '.join(bad)}")
        return row
    except (ValueError, ArithmeticError, np.linalg.LinAlgError, RuntimeError, IndexError) as exc:
        log.warning("diagnosis candidate %s failed: %s: %s", cause, type(exc).__name__, exc)
        return {"cause": cause, "metric": PRIMARY_METRIC[cause], "parameters": {}, "nuisance": "",
                "failed": True, "failure": f"{type(exc).__name__}: {exc}", "claimed": False,
                "effect_significant": False, "effect_test": "fit failed",
                "gain_pct": None, "other_gain_pct": None, "calibration_gain_pct": None,
                "combined_gain_pct": None, "min_gain_pct": opt.min_gain_pct.get(cause, 5.0),
                "claim_basis": None, "agreement": None, "agreement_reason": "fit failed", "evidence_claim": None,
                "validation_fit_parameters": {}, "validation_fit_significant": None,
                "uncertainty": {}, "uncertainty_statistical": {},
                "extension": {}, "extension_validation": {}, "model_calibration": _ext_to_json(base),
                "model_validation": _ext_to_json(base if base_val is None else base_val),
                "seconds": time.perf_counter() - t0}


def _evaluate_fit(cause, cal, val, base, ev, opt, base_val=None) -> dict:
    """Fit one candidate on ``cal`` over ``base``; score it on ``val`` over ``base_val``.

    ``base_val`` is the accepted model as transferred to the validation data (its nuisance
    parameters refitted there); default ``base``.
    """
    t0 = time.perf_counter()
    base_val = base if base_val is None else base_val
    kind = PRIMARY_METRIC[cause]
    # a cause that rests on P2 is fitted and scored over the model with the consist's unsprung
    # mass fitted on each data set (the mass alone earns it no gain); the others over ``base``
    base, base_val = get(cause).nuisance_base(cal, base), get(cause).nuisance_base(val, base_val)
    fit = fit_cause(cause, cal, base, ev)
    e_cal = base.merged(fit.ext)
    t_ext = transfer(fit, val, base_val)
    e_val = base_val.merged(t_ext)
    # causes already in the model re-fit their per-run nuisance after this one changed it
    # (a flat's angular position: Cause.retune)
    for other in REGISTRY.values():
        if other.name != cause:
            e_cal = other.retune(cal, e_cal)
            e_val = other.retune(val, e_val)
    row = {"cause": cause, "metric": kind, "parameters": fit.parameters, "nuisance": fit.nuisance,
           "channel_location": fit.channel}
    kinds = ("time", "spectrum") + ((kind,) if kind in ("envelope", "impact") else ())
    for lab, ctx, e, b in (("calibration", cal, e_cal, base), ("validation", val, e_val, base_val)):
        for k in kinds:
            row[f"{lab}_{k}_before"] = misfit(ctx, b, k)
            row[f"{lab}_{k}_after"] = misfit(ctx, e, k)
    g = {}
    for lab in ("calibration", "validation"):
        for k in kinds:
            b, a = row[f"{lab}_{k}_before"], row[f"{lab}_{k}_after"]
            g[(lab, k)] = 100.0 * (1 - a / b) if b > 0 else 0.0
    other = "spectrum" if kind in ("time", "envelope", "impact") else "time"
    row["gain_pct"] = g[("validation", kind)]
    row["other_gain_pct"] = g[("validation", other)]
    row["calibration_gain_pct"] = g[("calibration", kind)]
    row["combined_gain_pct"] = 0.5 * (g[("validation", kind)] + g[("validation", other)])
    sig, why = get(cause).significant(fit, opt, ev, cal.recs[0].bands, cal)
    row["effect_significant"] = bool(sig)
    row["effect_test"] = why
    row["min_gain_pct"] = opt.min_gain_pct.get(cause, 5.0)
    # claimed: the primary gain reaches the threshold, the combined gain half of it, and the
    # other view of the data is not made worse (a spectral fit that spoils the waveform is a
    # spectrum shaper, not a cause: e.g. a softer ballast or a void fitted to rattle bursts)
    # For an impact cause (flat, joint) the other view is the band levels after the roughness
    # fit, which an impact shifts wherever its spectrum and the roughness's overlap: it may
    # lose up to MAX_OTHER_LOSS_PCT there, the specific evidence being the impulse timing.
    impact = get(cause).impact
    # the waveform view counts only where the model predicts the waveform: with an RMSD of
    # ~1 before (no survey, or above its resolution) the roughness's unknown phase decides it
    waveform_known = other != "time" or row["validation_time_before"] < WAVEFORM_KNOWN_RMSD
    # and only for a cause whose parameters that view can judge (Cause.other_view_judges: not
    # the speed factor, whose band levels move as much where no speed error is)
    used = waveform_known and get(cause).other_view_judges
    combined = row["combined_gain_pct"] if used else row["gain_pct"]
    row["other_view_used"] = bool(used)
    other_ok = not used or row["other_gain_pct"] >= (-MAX_OTHER_LOSS_PCT if impact else -MAX_WORSE_PCT)
    row["claimed"] = bool(sig and row["gain_pct"] >= row["min_gain_pct"]
                          and (impact or combined >= 0.5 * row["min_gain_pct"]) and other_ok)
    row["claim_basis"] = "gain" if row["claimed"] else None
    # below the gain threshold: the same cause fitted independently on the validation data.
    # Tested only where it could change the claim (effect test passed, gain positive but
    # short of the threshold): it costs a second fit of the candidate
    c = get(cause)
    # a cause that may not be claimed on agreement skips the second fit (it cannot change the
    # claim) unless the calibration asks for it (options.agreement_all_causes)
    if (not row["claimed"] and sig and AGREEMENT_MIN_GAIN_PCT < row["gain_pct"] < row["min_gain_pct"]
            and (c.agreement_claims or opt.agreement_all_causes)):
        row.update(_agreement(cause, fit, cal, val, base_val, opt))
        floor = AGREEMENT_MIN_GAIN_FRACTION * row["min_gain_pct"]
        if row["agreement"] and row["validation_fit_significant"] and other_ok and c.agreement_claims and row["gain_pct"] >= floor:
            row["claimed"], row["claim_basis"] = True, "agreement"
        elif row["agreement"] and not c.agreement_claims:
            row["agreement_reason"] += "; " + c.agreement_note
        elif row["agreement"] and row["gain_pct"] < floor:
            row["agreement_reason"] += f"; not claimed: validated gain {row['gain_pct']:.1f} % below half its threshold ({floor:.1f} %)"
    else:
        row.update({"agreement": None, "validation_fit_parameters": {}, "validation_fit_significant": None,
                    "agreement_reason": ("not tested: claimed on its gain" if row["claimed"] else
                                         "not tested: effect test failed" if not sig else
                                         "not tested: " + c.agreement_note if not c.agreement_claims and AGREEMENT_MIN_GAIN_PCT < row["gain_pct"] < row["min_gain_pct"] else
                                         "not tested: validated gain not positive" if row["gain_pct"] <= AGREEMENT_MIN_GAIN_PCT else
                                         "not tested: gain at its threshold, the claim refused on the other view of the data")})
    # below both: the cause's own evidence, where it has a claim basis that needs no roughness
    # phase (Cause.evidence_claim: the void's sleeper/rail transfer), on the
    # validation data; not where the fit spoils the band levels or the known waveform
    row["evidence_claim"] = None
    if not row["claimed"] and sig and other_ok and row["gain_pct"] >= -MAX_WORSE_PCT:
        try:
            ec = c.evidence_claim(fit, cal, val, base, base_val, row["min_gain_pct"])
        except (ValueError, ArithmeticError, np.linalg.LinAlgError, IndexError) as exc:
            log.warning("diagnosis candidate %s: evidence claim failed: %s", cause, exc)
            ec = {"passed": False, "test": f"failed: {type(exc).__name__}: {exc}"}
        row["evidence_claim"] = ec
        if ec is not None and ec["passed"]:
            row["claimed"], row["claim_basis"] = True, "evidence"
    # 1-σ parameter uncertainty, only for claimed rows (2p extra misfit evaluations each):
    # the statistical one for every continuous parameter; the reported one without the
    # parameters whose truth-world error is dominated by model-form bias (BIAS_DOMINATED)
    # an uncertainty that cannot be computed leaves the claim standing, with the reason (it used
    # to fail the whole candidate: a claimed speed error lost on a length mismatch, h-speed_error-3)
    u, no_u = {}, ""
    # no claim from a fit at its search bound, on any basis (bound_test): at the stated
    # resolution first, then, for a claim that stands, at its 1-σ where that is wider
    hits, why_b = bound_test(cause, fit, cal)
    refused = bool(row["claimed"] and hits)
    if row["claimed"] and not hits:
        try:
            u = parameter_uncertainty(fit, cal, base)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            log.warning("diagnosis candidate %s: no uncertainty: %s", cause, exc)
            no_u = f"No uncertainty estimate: {exc}."
        hits, why_b = bound_test(cause, fit, cal, u)
        refused = bool(hits)
    if refused:
        why_b = f"not claimed (on its {row['claim_basis']} basis it would have been): " + why_b
        row["claimed"], row["claim_basis"] = False, None
    row["at_search_bound"] = hits
    row["bound_test"] = why_b
    row["uncertainty_statistical"] = u
    row["uncertainty"] = {k: s for k, s in u.items() if k not in BIAS_DOMINATED.get(cause, ())}
    if u:
        row["uncertainty_note"] = UNCERTAINTY_NOTE + (
            f" Not given for {', '.join(BIAS_DOMINATED[cause])}: in the truth world their error "
            "is many times this spread (model-form bias or another valley of the misfit; docs/diagnosis.md)." if cause in BIAS_DOMINATED else "")
    if no_u:
        row["uncertainty_note"] = no_u
    row["extension"] = _ext_to_json(fit.ext)
    row["extension_validation"] = _ext_to_json(t_ext)
    row["model_calibration"] = _ext_to_json(e_cal)
    row["model_validation"] = _ext_to_json(e_val)
    row["seconds"] = time.perf_counter() - t0
    return row


def _ext_to_json(e: Extension) -> dict:
    return {k: (list(map(list, v)) if k in ("flats", "joints", "corrugation") else (list(v) if isinstance(v, tuple) else v))
            for k, v in e.__dict__.items()}


def _ext_from_json(d: dict) -> Extension:
    d = dict(d or {})
    for k in ("flats", "joints", "corrugation"):
        d[k] = tuple(tuple(x) for x in d.get(k, ()))
    for k in ("resonance", "hanging"):
        if d.get(k) is not None:
            d[k] = tuple(d[k])
    return Extension(**d)


def diagnose_input(inp: DiagnosisInput, progress=None, round0=None) -> dict:
    """Run the whole diagnosis; return a JSON-able report dict plus arrays (key 'arrays')."""
    t_start = time.perf_counter()
    opt = inp.options
    timing = {}
    t = time.perf_counter()
    p, per = make_contexts(inp)
    cal, val, how = split_data(per)
    timing["setup_s"] = time.perf_counter() - t
    # the nominal car: the passing consist's unsprung mass is fitted only for the causes whose
    # claim rests on P2 (Cause.nuisance_base, in _evaluate_fit; solvers.diagnosis.nuisance)
    base = Extension()
    base_val = Extension()
    accepted, rounds = [], []
    arrays_out = {}
    for rnd in range(opt.max_causes):
        t = time.perf_counter()
        ev, arrays = evidence(cal, val, base, per)
        timing[f"evidence_round{rnd}_s"] = time.perf_counter() - t
        if rnd == 0:
            evidence0, arrays_out = ev, arrays
        rows = []
        todo = [c for c in opt.causes if c not in [a["cause"] for a in accepted]]
        if rnd == 0 and round0 is not None:
            rows, todo = list(round0), []
        for i, c in enumerate(todo):
            if progress is not None:
                progress((rnd + i / max(len(todo), 1)) / opt.max_causes, f"fitting {c}")
            rows.append(_evaluate(c, cal, val, base, ev, opt, base_val))
        # claimed rows first, ranked by validated gain in units of their cause's threshold (a
        # flat's 10 % time gain at 5 % weighs more than a shaper's 12 % at 10 %); the rest by
        # combined gain; failed fits last
        rows.sort(key=lambda r: (r["claimed"], -math.inf if r.get("failed") else (
            r["gain_pct"] / max(r["min_gain_pct"], 1e-9) if r["claimed"] else r["combined_gain_pct"])), reverse=True)
        rounds.append(rows)
        timing[f"fits_round{rnd}_s"] = sum(r["seconds"] for r in rows)
        claim = [r for r in rows if r["claimed"]]
        if not claim:
            break
        top = claim[0]
        accepted.append(top)
        base = _ext_from_json(top["model_calibration"])
        base_val = _ext_from_json(top["model_validation"])
    timing["total_s"] = time.perf_counter() - t_start
    return {"accepted": accepted, "rounds": rounds, "evidence": evidence0, "split": how,
            "base": base, "base_val": base_val, "cal": cal, "val": val, "per": per, "arrays": arrays_out,
            "timing": timing, "params": p}


def extended_scenario(nominal: Scenario, accepted: list[dict]) -> Scenario:
    """The nominal scenario with the claimed causes written into its fields (each cause's
    ``scenario_changes``)."""
    ch: dict = {}
    notes = []
    for row in accepted:
        c, n = get(row["cause"]).scenario_changes(nominal, row["parameters"], **(
            {"channel": row["channel_location"]} if row.get("channel_location") else {}))
        ch.update(c)
        notes += n
    if notes:
        ch["description"] = (nominal.description + " | diagnosis: " + "; ".join(notes)).strip(" |")
    srcs = dict(nominal.sources)
    for row in accepted:
        srcs[f"diagnosis.{row['cause']}"] = "fitted by TrackVib diagnosis (issue 6): " + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row["parameters"].items())
    ch["sources"] = srcs
    return with_changes(nominal, ch)
