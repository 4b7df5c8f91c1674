"""Public entry points of the diagnosis and its registration as analysis kind ``diagnose``."""
from __future__ import annotations


import numpy as np
from scipy import signal

from solvers import signals
from solvers.config import Scenario
from solvers.diagnosis import core
from solvers.diagnosis.inputs import NONE, UNEXPLAINED, DiagnosisInput, DiagnosisOptions, MeasuredPassage
from solvers.diagnosis.verdict import clipping_reasons, wander_reasons
from solvers.diagnosis_report import DiagnosisReport
from solvers.results import ProcessingStep, Provenance, Result

MODEL = ("TrackVib diagnosis (issue 6): moving-receptance surrogate of the passage, evidence per "
         "cause, candidate extensions fitted with scipy.optimize, validated gain")


def _input(nominal: Scenario, passages, options=None) -> DiagnosisInput:
    ps = [p if isinstance(p, MeasuredPassage) else MeasuredPassage.model_validate(p) for p in passages]
    opt = options if isinstance(options, DiagnosisOptions) else DiagnosisOptions.model_validate(options or {})
    return DiagnosisInput(nominal=nominal, passages=ps, options=opt)


def inputs_hash(inp: DiagnosisInput) -> str:
    """SHA-256 over everything measured the diagnosis was given besides the nominal scenario:
    per passage every record's channel, unit, quantity, fs, t0 and samples (float64 bytes), the
    reported speed, the detector time and the survey; then the options. Two results with the
    same scenario hash but other measurements differ here."""
    import hashlib
    import json
    h = hashlib.sha256()
    for mp in inp.passages:
        for r in mp.records:
            h.update(json.dumps([r.channel, r.unit, r.quantity, float(r.fs), float(r.t0)]).encode())
            h.update(np.ascontiguousarray(np.asarray(r.data, dtype="<f8")).tobytes())
        h.update(json.dumps([float(mp.reported_speed), mp.first_axle_time]).encode())
        if mp.rail_profile is not None:
            h.update(np.asarray(mp.rail_profile.position, "<f8").tobytes())
            h.update(np.asarray(mp.rail_profile.elevation, "<f8").tobytes())
        h.update(b"|")
    h.update(inp.options.model_dump_json().encode())
    return h.hexdigest()


def _baseline_metrics(rec, ext, fs, label):
    """Every comparison metric of the issue for one record: model ``ext`` against data."""
    sim = rec.fw.run(ext)
    meas = rec.meas
    sim_bp = signal.sosfiltfilt(rec.sos, sim)
    m = {}
    m[f"{label}.rmsd [-]"] = signals.rmsd(rec.meas_bp, sim_bp)
    m[f"{label}.rmsd_unfiltered [-]"] = signals.rmsd(meas, sim)
    m[f"{label}.rms_measured [m/s^2]"] = float(np.sqrt(np.mean(meas ** 2)))
    m[f"{label}.rms_model [m/s^2]"] = float(np.sqrt(np.mean(sim ** 2)))
    crit = signals.criteria_table(meas, sim, fs)
    lev = signals.level_differences_db(sim, meas, fs, f_lowpass=500.0)
    f_m, Lm = signals.third_octave_levels(rec.meas_bp, fs, fmin=25.0, fmax=1000.0)
    _, Ls = signals.third_octave_levels(sim_bp, fs, fmin=25.0, fmax=1000.0)
    f_c, C = signals.coherence(rec.meas_bp, sim_bp, fs, nperseg=512)
    band = (f_c >= 25) & (f_c <= 1000)
    m[f"{label}.mean_coherence_25_1000Hz [-]"] = float(np.mean(C[band]))
    m[f"{label}.third_octave_rms_difference [dB]"] = float(np.sqrt(np.mean((Ls - Lm) ** 2)))
    tob = [{"f_m_hz": float(f), "measured_db": float(a), "model_db": float(b), "difference_db": float(b - a)}
           for f, a, b in zip(f_m, Lm, Ls)]
    return m, crit, lev, tob, (sim, sim_bp, f_m, Lm, Ls, f_c, C)


def verdict_of(unexpl: dict, accepted: list, faults: list) -> tuple[dict, str, list]:
    """(unexplained-residual entry, verdict, ranked causes) from the final model's assessment,
    the claimed rows and the recording-chain faults of the input (clipping, baseline wander).

    The verdict: "explained" (claimed causes, and the extended model explains the data),
    "none" (nothing claimed, and the nominal model explains the data), "unexplained" (the final
    model does not explain it, whatever was claimed, or a channel clips or its zero wanders: the
    reasons say why).

    A sensor-side event (``unexpl['sensor_artefacts']``: :func:`~solvers.diagnosis.verdict.sensor_side`)
    means a record holds what its sensor's mount or cable made, not the track: the ranked causes are
    then ``['unexplained']`` alone — a cause fitted to such a record is not claimed (its row stays
    in ``accepted`` and the findings, as what the fit did), so no catalogue name is given for an
    effect outside the catalogue."""
    if faults:
        unexpl = dict(unexpl, reasons=list(faults) + list(unexpl["reasons"]), unexplained=True, chain_faults=list(faults))
    verdict = "unexplained" if unexpl["unexplained"] else ("explained" if accepted else NONE)
    if unexpl.get("sensor_artefacts"):
        # the sensor-side reasons first after the chain faults: they say why no cause is named
        side = list(unexpl["sensor_artefacts"])
        rest = [r for r in unexpl["reasons"] if r not in side]
        n_fault = len(faults)
        unexpl = dict(unexpl, reasons=rest[:n_fault] + side + rest[n_fault:])
        return unexpl, "unexplained", [UNEXPLAINED]
    ranked = [a["cause"] for a in accepted] or ([UNEXPLAINED] if verdict == "unexplained" else [NONE])
    return unexpl, verdict, ranked


def _finish(inp: DiagnosisInput, rep: dict) -> Result:
    opt = inp.options
    cal, val, per = rep["cal"], rep["val"], rep["per"]
    base = rep["base"]
    nominal_ext = core.Extension()
    metrics, tables, warns = {}, {}, []
    for i, mp in enumerate(inp.passages):
        if mp.rail_profile is None:
            warns.append(f"passages[{i}].rail_profile: no survey given; the rail's roughness is "
                         "treated as a random process whose spectrum is estimated from the "
                         "measurement, so the comparison rests on band levels, channel ratios and "
                         "impulse timing (the waveform itself cannot be predicted)")
        else:
            dx = float(np.median(np.diff(np.asarray(mp.rail_profile.position, float))))
            if 3 * dx * opt.f_min > mp.reported_speed:
                warns.append(f"passages[{i}].rail_profile: the survey (spacing {dx:g} m) resolves "
                             f"wavelengths down to ~{3 * dx:.2g} m, i.e. up to "
                             f"{mp.reported_speed / (3 * dx):.0f} Hz at {mp.reported_speed:g} m/s; "
                             "above, the roughness is treated as random (spectrum estimated from "
                             "the measurement)")
        if mp.first_axle_time is None:
            warns.append(f"passages[{i}].first_axle_time: none given; found by envelope alignment "
                         "(a speed error then shows only through the axle spacing)")
    res = Result(kind="diagnose", scenario=inp.nominal.model_dump(mode="json"),
                 provenance=Provenance(model=MODEL, scenario_hash=inp.nominal.scenario_hash(), inputs_hash=inputs_hash(inp),
                                       steps=[ProcessingStep(name="diagnose", parameters=opt.model_dump())]))
    for ip, (recs, v, tf) in enumerate(per):
        rec = recs[0]
        fs = rec.fs
        lab = f"passage{ip}"
        m0, crit, lev, tob, (sim, sim_bp, f_m, Lm, Ls, f_c, C) = _baseline_metrics(rec, nominal_ext, fs, lab + ".baseline")
        ext_here = rep["base_val"] if (ip == 1 and len(per) > 1) else base
        m1, crit1, lev1, tob1, (sim1, sim1_bp, _, _, Ls1, _, C1) = _baseline_metrics(rec, ext_here, fs, lab + ".extended")
        metrics.update(m0)
        metrics.update(m1)
        metrics[f"{lab}.first_axle_time [s]"] = tf
        tables[f"{lab}.calibration_criteria_baseline"] = crit
        tables[f"{lab}.calibration_criteria_extended"] = crit1
        tables[f"{lab}.level_differences_baseline"] = lev
        tables[f"{lab}.level_differences_extended"] = lev1
        tables[f"{lab}.third_octave_baseline"] = tob
        t = rec.fw.pa.t0 + np.arange(rec.fw.pa.n) / fs
        g = "diagnosis"
        res.add(f"{lab}.time", t, quantity="time", unit="s", group=g)
        res.add(f"{lab}.measured", rec.meas, quantity="acceleration", unit="m/s^2", axis=f"{lab}.time", label="measured", group=g)
        res.add(f"{lab}.baseline", sim, quantity="acceleration", unit="m/s^2", axis=f"{lab}.time", label="nominal model", group=g)
        res.add(f"{lab}.residual_baseline", rec.meas_bp - sim_bp, quantity="acceleration", unit="m/s^2", axis=f"{lab}.time", label="residual, nominal (band-passed)", group=g)
        res.add(f"{lab}.extended", sim1, quantity="acceleration", unit="m/s^2", axis=f"{lab}.time", label="extended model", group=g)
        res.add(f"{lab}.residual_extended", rec.meas_bp - sim1_bp, quantity="acceleration", unit="m/s^2", axis=f"{lab}.time", label="residual, extended (band-passed)", group=g)
        res.add(f"{lab}.third_octave_f", f_m, quantity="frequency", unit="Hz", group=g)
        res.add(f"{lab}.third_octave_measured", Lm, quantity="level", unit="dB re 1 m/s^2", axis=f"{lab}.third_octave_f", label="measured", group=g)
        res.add(f"{lab}.third_octave_baseline", Ls, quantity="level", unit="dB re 1 m/s^2", axis=f"{lab}.third_octave_f", label="nominal", group=g)
        res.add(f"{lab}.third_octave_extended", Ls1, quantity="level", unit="dB re 1 m/s^2", axis=f"{lab}.third_octave_f", label="extended", group=g)
        res.add(f"{lab}.coherence_f", f_c, quantity="frequency", unit="Hz", group=g)
        res.add(f"{lab}.coherence_baseline", C, quantity="coherence", unit="-", axis=f"{lab}.coherence_f", group=g)
        res.add(f"{lab}.coherence_extended", C1, quantity="coherence", unit="-", axis=f"{lab}.coherence_f", group=g)
    for k, a in rep["arrays"].items():
        if k == "impulse_envelope":
            res.add("evidence.impulse_envelope", a, quantity="acceleration", unit="m/s^2", axis="passage0.time", label="residual high-pass envelope", group="diagnosis")
        elif k == "spectrum_frequency":
            res.add("evidence.spectrum_f", a, quantity="frequency", unit="Hz", group="diagnosis")
        else:
            res.add(f"evidence.{k}", a, quantity="level difference", unit="dB", axis="evidence.spectrum_f", group="diagnosis")
    accepted = rep["accepted"]
    findings = []
    for rank, row in enumerate(rep["rounds"][0]):
        findings.append(dict(row) | {"rank": rank + 1})
    faults = clipping_reasons(inp.passages) + wander_reasons(inp.passages, opt.f_min, opt.f_max)
    warns += faults
    unexpl, verdict, ranked_causes = verdict_of(core.unexplained_residual([cal, val], [base, rep["base_val"]]),
                                                accepted, faults)
    for i, row in enumerate(accepted):
        metrics[f"finding{i}.gain [%]"] = row["gain_pct"]
    metrics["diagnosis.time [s]"] = rep["timing"]["total_s"]
    ext_scn = core.extended_scenario(inp.nominal, accepted)
    report = {
        "causes": ranked_causes,
        "top_cause": ranked_causes[0],
        "verdict": verdict,
        "verdict_reasons": unexpl["reasons"],
        "headline": _headline(verdict, accepted, unexpl["reasons"], warns, bool(unexpl.get("sensor_artefacts"))),
        "accepted": [dict(r) for r in accepted],
        "findings": findings,
        "rounds": [[dict(r) for r in rows] for rows in rep["rounds"]],
        "evidence": rep["evidence"],
        "split": rep["split"],
        "unexplained_residual": unexpl,
        "extended_scenario": ext_scn.model_dump(mode="json"),
        "timing": rep["timing"],
        "summary": _summary(accepted, rep),
    }
    # the typed report (solvers.diagnosis_report), validated here so that a key the diagnosis
    # writes and the schema does not declare fails at once; its JSON names are the keys below,
    # which stay in info as a deprecated copy for one release (docs/ci.md "Result format")
    res.diagnosis = DiagnosisReport.model_validate(report)
    res.info.update(report)
    res.metrics.update({k: float(v) for k, v in metrics.items() if v is not None})
    res.tables.update(tables)
    res.warnings.extend(warns)
    return res


def _headline(verdict, accepted, reasons, warns, sensor_side: bool = False) -> str:
    """One sentence for the top of the page and the CLI; warnings change it. With a sensor-side
    event (``sensor_side``) the fitted causes are named as not claimed."""
    names = ", ".join(a["cause"] for a in accepted)
    if verdict == "unexplained" and sensor_side:
        h = ("Unexplained: a record holds events its sensor made, not the track"
             + (f" ({names} fitted, not claimed)" if names else "") + f" ({reasons[0]}"
             + (f"; and {len(reasons) - 1} more reason(s)" if len(reasons) > 1 else "") + ")")
    elif verdict == "unexplained":
        h = ("Unexplained: the model does not explain the measurement"
             + (f" even with {names}" if names else "") + f" ({reasons[0]}"
             + (f"; and {len(reasons) - 1} more reason(s)" if len(reasons) > 1 else "") + ")")
    elif verdict == "explained":
        h = f"Explained by {names}"
    else:
        h = "Nothing beyond the noise: the nominal model explains the measurement"
    if warns:
        h += f" — read with {len(warns)} warning(s) about the input"
    return h


def _why_unclaimed(row: dict) -> str:
    """Why a round-0 row was not claimed, as its own tests said (a gain at or above its threshold
    is refused by another test: the summary must not say the gain was short)."""
    g, m = row["gain_pct"], row["min_gain_pct"]
    if g < m:
        return f"validated gain {g:.1f} % < {m:.0f} %"
    if row.get("at_search_bound"):
        why = row.get("bound_test") or "a key parameter at its search bound"
    elif not row.get("effect_significant", True):
        why = "effect test failed: " + str(row.get("effect_test", ""))
    else:
        why = "refused on the other view of the data (band levels or the known waveform)"
    return f"validated gain {g:.1f} % reaches its {m:.0f} % threshold but not claimed: {why}"


def _summary(accepted, rep) -> str:
    if not accepted:
        best = next((r for r in (rep["rounds"][0] if rep["rounds"] else []) if not r.get("failed")), None)
        s = "none: no cause of the catalogue reduces the misfit on the validation data beyond its threshold"
        if best:
            s += f" (best: {best['cause']}, {_why_unclaimed(best)})"
        return s
    parts = []
    for r in accepted:
        P = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in r["parameters"].items())
        kb, ka = "validation_" + r["metric"] + "_before", "validation_" + r["metric"] + "_after"
        s = f"{r['cause']} ({P}): validated {r['metric']} misfit {r[kb]:.3g} -> {r[ka]:.3g}, gain {r['gain_pct']:.1f} %"
        if r.get("claim_basis") == "agreement":
            s += (f", claimed on the agreement of two independent fits (the gain below its {r['min_gain_pct']:.0f} % "
                  f"threshold; {r.get('agreement_reason', '')})")
        elif r.get("claim_basis") == "evidence":
            s += (f", claimed on its own evidence (the gain below its {r['min_gain_pct']:.0f} % threshold; "
                  f"{(r.get('evidence_claim') or {}).get('test', '')})")
        else:
            s += f", claimed on its gain (threshold {r['min_gain_pct']:.0f} %)"
        parts.append(s)
    return "; ".join(parts)


def diagnose(nominal: Scenario, passages, progress=None, options=None) -> Result:
    """Diagnose the discrepancy between measured passages and the nominal prediction.

    Parameters
    ----------
    nominal : Scenario
        The scenario the user believes describes the site.
    passages : list of MeasuredPassage or dict
        Each ``{records: [TimeSeries], reported_speed [m/s], first_axle_time [s] or None,
        rail_profile or None}``. Two or more passages: fit on the first, validate on the
        second; one passage: split in time (see ``result.diagnosis.split``).
    progress : callable(fraction, message), optional
        Progress callback; may raise to cancel.
    options : DiagnosisOptions or dict, optional

    Returns
    -------
    Result
        ``result.diagnosis`` (:class:`~solvers.diagnosis_report.DiagnosisReport`): ``verdict``,
        ``causes`` (ranked claimed causes, or ``['none']``/``['unexplained']``), ``findings``
        (every candidate with parameters, misfits before/after on calibration and validation
        data, gain [%], uncertainty), ``evidence``, ``unexplained_residual``,
        ``extended_scenario``; metrics and tables of the baseline and extended comparison;
        arrays in group 'diagnosis'. ``info`` holds a deprecated copy of the report's keys.
    """
    inp = _input(nominal, passages, options)
    rep = core.diagnose_input(inp, progress)
    return _finish(inp, rep)


# --------------------------------------------------------------------------- registry
def _input_from_scenario(scenario: Scenario) -> DiagnosisInput:
    a = scenario.analysis
    if not a.passages:
        raise ValueError("analysis.passages: a diagnosis needs at least one measured passage")
    opts = dict(getattr(a, "options", {}) or {})
    ps = []
    for i, p in enumerate(a.passages):
        p = dict(p)
        if "options" in p:
            opts = p.pop("options")
        ps.append(p)
    nominal = scenario.model_copy(update={"analysis": scenario.analysis.__class__()})
    return _input(nominal, ps, opts)


def run_diagnosis(scenario: Scenario, progress=None) -> Result:
    """Registry runner: the passages inline in ``scenario.analysis.passages``."""
    inp = _input_from_scenario(scenario)
    return _finish(inp, core.diagnose_input(inp, progress))


def _candidate_part(inp_json, cause, progress=None):
    return core.candidate_task(inp_json, cause, {})


def split(scenario: Scenario) -> list:
    """One independent part per candidate cause (first round of the search)."""
    inp = _input_from_scenario(scenario)
    js = inp.model_dump(mode="json")
    return [(_candidate_part, (js, c)) for c in inp.options.causes]


def merge(scenario: Scenario, rows: list) -> Result:
    """Combine the candidate rows: rank, claim, continue the greedy rounds, report."""
    inp = _input_from_scenario(scenario)
    return _finish(inp, core.diagnose_input(inp, None, round0=list(rows)))
