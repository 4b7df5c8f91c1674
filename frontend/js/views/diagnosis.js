// The headline of a diagnosis result: what was wrong (the cause in words with its fitted
// parameters), how much better the extended model is (the validated gain, RMSD before/after
// on the calibration and the validation passage), what is still unexplained, and the
// extended scenario to download. Everything comes from the result's typed report
// `diagnosis` (solvers/diagnosis_report.py: DiagnosisReport, in the OpenAPI of
// GET /jobs/{id}/result) and `metrics`; nothing is computed here but formatting. A result
// from before the typed report has the same keys in `info` only: `diagnosisOf` reads either.
import { el, fmt, saveFile, metricValues } from "../util.js";

/** The catalogue of issue 6 in words: [title, what the data show]. */
export const CAUSE_WORDS = {
  wheel_flat: ["Wheel flat", "impacts repeating every wheel revolution of travel"],
  rail_joint: ["Dipped rail joint", "impacts at a fixed position along the track, the same for every axle"],
  corrugation: ["Rail corrugation", "narrow-band energy at speed / wavelength, moving with the speed"],
  unmodelled_resonance: ["Unmodelled component resonance", "a peak at a frequency that does not move with the speed"],
  sensor_bandwidth: ["Recording chain cuts the high frequencies", "measured levels fall below the prediction above a corner frequency"],
  foundation_stiffness: ["Support stiffness differs from the nominal value", "the track resonance sits at another frequency"],
  layer_damping: ["Track damping differs from the nominal value", "decay and peak levels off while the frequencies are right"],
  hanging_sleeper: ["Hanging (voided) sleeper", "asymmetric, amplified response at the sensor sleeper"],
  speed_error: ["Reported train speed is wrong", "axle-passage timing stretched or compressed"],
  none: ["Nothing beyond the noise", "no cause of the catalogue improves the fit on the validation data"],
  unexplained: ["Unexplained", "the model does not explain the measurement, and no cause of the catalogue does"],
};

/** Colour and kicker of the headline by verdict (Okabe–Ito: vermilion, amber, green). */
const VERDICT_STYLE = {
  explained: { border: "#D55E00", kicker: "What was wrong" },
  unexplained: { border: "#E69F00", kicker: "Not explained" },
  none: { border: "#009E73", kicker: "Diagnosis" },
};

export const causeTitle = (c) => (CAUSE_WORDS[c] || [c])[0];

/** The diagnosis report of a result: the typed `diagnosis`, else (a result stored before it
 * was typed, served by an older service) the same keys in `info`. */
export const diagnosisOf = (manifest) => manifest.diagnosis || manifest.info || {};

const ORD = (n) => `${n}${n % 100 >= 11 && n % 100 <= 13 ? "th" : ["th", "st", "nd", "rd"][n % 10] || "th"}`;
const num = (v, d = 3) => (Number.isFinite(v) ? Number(v.toPrecision(d)).toString() : "–");

/** The parameter uncertainty the solver reports for `key`, if any (1 σ, same unit). */
function sigmaOf(row, key) {
  const u = row.uncertainty || row.parameters_uncertainty || row.parameter_uncertainty || row.parameters_sigma || {};
  const v = u[key];
  return Number.isFinite(v) ? v : null;
}

/** One fitted parameter in words: value × scale with unit, ± σ when the solver gives one. */
function pv(row, key, scale, unit, d = 3) {
  const v = row.parameters?.[key];
  if (!Number.isFinite(v)) return "–";
  const s = sigmaOf(row, key);
  return `${num(v * scale, d)}${s !== null ? ` ± ${num(s * scale, 2)}` : ""}${unit ? ` ${unit}` : ""}`;
}

/** The fitted parameters of a finding as one sentence. */
export function parameterWords(row) {
  const P = row.parameters || {};
  switch (row.cause) {
    case "wheel_flat": return `flat of ${pv(row, "length_m", 1e3, "mm")} on the ${ORD((P.axle ?? 0) + 1)} axle from the front (axle index ${P.axle}), depth ${pv(row, "depth_m", 1e3, "mm", 2)}`;
    case "rail_joint": return `dipped joint ${pv(row, "position_m", 1, "m")} from the sensor sleeper, depth ${pv(row, "depth_m", 1e3, "mm", 2)}, half-length ${pv(row, "half_length_m", 1, "m", 2)}${Number.isFinite(P.spacing_m) ? `; jointed track, one joint every ${pv(row, "spacing_m", 1, "m", 2)}` : ""}`;
    case "corrugation": return `wavelength ${pv(row, "wavelength_m", 1e3, "mm")}, amplitude ${pv(row, "amplitude_m", 1e6, "µm", 2)} (${pv(row, "frequency_at_speed_hz", 1, "Hz")} at the calibration speed)`;
    case "unmodelled_resonance": return `resonance at ${pv(row, "frequency_hz", 1, "Hz")}, damping ratio ${pv(row, "damping_ratio", 1, "", 2)}, peak amplification ×${pv(row, "peak_amplification", 1, "", 2)}`;
    case "sensor_bandwidth": return `low-pass corner at ${pv(row, "corner_frequency_hz", 1, "Hz")}, order ${P.order}`;
    case "foundation_stiffness": return `ballast stiffness × ${pv(row, "ballast_stiffness_factor", 1, "", 3)} (${num((P.ballast_stiffness_factor - 1) * 100, 2)} % against the nominal)`;
    case "layer_damping": return `damping × ${pv(row, "damping_factor", 1, "", 3)} against the nominal`;
    case "hanging_sleeper": return `void of ${pv(row, "gap_m", 1e3, "mm", 2)} under sleeper ${P.sleeper}`;
    case "speed_error": return `true speed ${pv(row, "true_speed_m_s", 1, "m/s")} (reported × ${pv(row, "speed_factor", 1, "", 4)})`;
    // a cause without words of its own: the typed table gives each parameter's unit
    default: return (row.parameter_table || Object.entries(P).map(([name, value]) => ({ name, value, unit: "" })))
      .map((p) => `${p.name} = ${fmt(p.value)}${p.unit && p.unit !== "-" ? ` ${p.unit}` : ""}${Number.isFinite(p.uncertainty) ? ` ± ${num(p.uncertainty, 2)}` : ""}`).join(", ");
  }
}

/** Why a candidate was not claimed, in a few words (from the finding row). */
export function notClaimedReason(row) {
  if (row.claimed) return "";
  if (row.failed) return `fit failed: ${row.failure || "numerical failure"}`;
  if (Number.isFinite(row.gain_pct) && Number.isFinite(row.min_gain_pct) && row.gain_pct < row.min_gain_pct) return `gain below ${row.min_gain_pct} %`;
  if (row.effect_significant === false) return `effect too small${row.effect_test ? ` (needs ${row.effect_test})` : ""}`;
  return "not claimed";
}

const S = {
  card: "border-left: 6px solid #D55E00; padding: 1rem 1.3rem;",
  none: "border-left: 6px solid #009E73; padding: 1rem 1.3rem;",
  kicker: "margin: 0 0 .2rem; font-size: .8rem; letter-spacing: .06em; text-transform: uppercase; color: #5a5a5f;",
  cause: "margin: 0 0 .15rem; font-size: 1.6rem; line-height: 1.25;",
  params: "margin: 0 0 .3rem; font-size: 1.1rem;",
  sign: "margin: 0 0 .8rem; color: #5a5a5f;",
  row: "display: flex; flex-wrap: wrap; gap: 1.2rem 2rem; align-items: flex-start; margin: .6rem 0;",
  gain: "font-size: 2.6rem; font-weight: 700; line-height: 1; color: #0072B2; margin: 0;",
  gainText: "margin: .3rem 0 0; max-width: 20rem;",
  table: "border-collapse: collapse; font-variant-numeric: tabular-nums;",
  th: "text-align: left; padding: .25rem .7rem; border-bottom: 1px solid #d6d6dc; font-weight: 600;",
  td: "padding: .25rem .7rem; border-bottom: 1px solid #d6d6dc;",
  num: "padding: .25rem .7rem; border-bottom: 1px solid #d6d6dc; text-align: right;",
  small: "margin: .4rem 0 0; color: #5a5a5f; font-size: .9rem;",
};

const mval = (metrics, k) => { const v = metrics[k]; return Number.isFinite(v) ? v : null; };

/** Rows of the RMSD table: one per passage of the result, nominal → extended, change. */
export function rmsdRows(manifest) {
  const metrics = metricValues(manifest.metrics);
  const info = diagnosisOf(manifest);
  const n = new Set((manifest.metrics || []).map((m) => (m.name.match(/^passage(\d+)\.baseline\.rmsd$/) || [])[1]).filter(Boolean)).size;
  const split = String(info.split || "");
  const rows = [];
  for (let i = 0; i < n; i++) {
    const before = mval(metrics, `passage${i}.baseline.rmsd [-]`), after = mval(metrics, `passage${i}.extended.rmsd [-]`);
    if (before === null || after === null) continue;
    const role = n > 1 ? (i === 0 ? "calibration (the fit saw it)" : "validation (not used in the fit)") : "whole passage (split in time for the fit)";
    rows.push({ passage: i, role, before, after, change: 100 * (after / before - 1) });
  }
  return { rows, split };
}

/**
 * The headline card of a diagnosis result.
 * @param {object} manifest  result manifest (kind "diagnose")
 * @param {{jobId?: string}} opts
 */
export function diagnosisHeadline(manifest, { jobId = "" } = {}) {
  const info = diagnosisOf(manifest);
  const accepted = info.accepted || [];
  const top = info.top_cause ?? (info.causes || [])[0] ?? "none";
  // the solver's verdict decides the colour and the words; a result from before verdicts: by claims
  const verdict = info.verdict || (accepted.length ? "explained" : "none");
  const vs = VERDICT_STYLE[verdict] || VERDICT_STYLE.none;
  const box = el("section", { class: "card finding diagnosis-headline", id: "diagnosis-headline", style: `border-left: 6px solid ${vs.border}; padding: 1rem 1.3rem;`, "aria-labelledby": "diag-cause", dataset: { cause: top, verdict } });
  box.append(el("p", { style: S.kicker }, vs.kicker));
  if (!accepted.length) {
    const key = verdict === "unexplained" ? "unexplained" : "none";
    box.append(el("h2", { id: "diag-cause", style: S.cause }, causeTitle(key)),
      el("p", { style: S.sign }, verdict === "unexplained" ? (info.headline || CAUSE_WORDS.unexplained[1]) : (info.summary || CAUSE_WORDS.none[1])));
  }
  const reasons = info.verdict_reasons || [];
  if (verdict === "unexplained" && reasons.length) {
    box.append(el("div", { id: "diag-verdict-reasons" },
      el("p", { style: `${S.small} font-weight: 600; color: #5a5a5f;` }, accepted.length ? "What the extended model still does not explain:" : "Why the measurement is not explained:"),
      el("ul", { style: "margin: .2rem 0 .4rem 1.2rem;" }, reasons.map((r) => el("li", {}, r)))));
  }
  const warns = manifest.warnings || [];
  if (warns.length) {
    box.append(el("details", { id: "diag-warnings", style: "margin: .3rem 0 .5rem;" },
      el("summary", { style: "cursor: pointer; color: #8a5a00; font-weight: 600;" }, `Read with ${warns.length} warning${warns.length === 1 ? "" : "s"} about the input`),
      el("ul", { style: "margin: .2rem 0 0 1.2rem;" }, warns.map((w) => el("li", {}, w)))));
  }
  accepted.forEach((r, i) => {
    const [title, sign] = CAUSE_WORDS[r.cause] || [r.cause, ""];
    box.append(
      el(i ? "h3" : "h2", { id: i ? `diag-cause-${i}` : "diag-cause", class: "diag-cause", style: i ? S.cause.replace("1.6rem", "1.25rem") : S.cause, dataset: { cause: r.cause } },
        i ? `and: ${title}` : title, " ", el("code", { style: "font-size: .8em; color: #5a5a5f;" }, r.cause)),
      el("p", { class: "diag-params", style: S.params }, parameterWords(r),
        Object.keys(r.parameters || {}).some((k) => sigmaOf(r, k) !== null) ? "" : el("span", { style: "color: #5a5a5f; font-size: .85em;" }, " (no uncertainty estimate in this result)")),
      el("p", { style: S.sign }, `Signature: ${sign}.${r.nuisance ? ` Per run: ${r.nuisance}.` : ""}`));
  });

  // ---- how much better: the validated gain and the RMSD table
  if (accepted.length) {
    // with several causes of the same misfit kind, the gain of all of them together
    // (first cause's "before" to the last one's "after"); otherwise the first cause's own
    const first = accepted[0];
    const m = first.metric || "time";
    const last = accepted.every((r) => (r.metric || "time") === m) ? accepted[accepted.length - 1] : first;
    const vb = first[`validation_${m}_before`], va = last[`validation_${m}_after`];
    const total = Number.isFinite(vb) && Number.isFinite(va) && vb > 0 ? 100 * (1 - va / vb) : first.gain_pct;
    const misfit = { time: "time-record misfit (RMSD, paper 000 eq 24)", impact: "impact-envelope misfit (dB, 10 ms above 150 Hz)",
      envelope: "power-envelope misfit (dB, 50 ms)" }[m] || "band-level misfit after the roughness fit (dB)";
    // a claim below the gain threshold rests on something else: say what
    const basis = first.claim_basis === "evidence" ? `Claimed on its own evidence, not on this gain: ${(first.evidence_claim || {}).test || "the cause's evidence test on the validation data"}.`
      : first.claim_basis === "agreement" ? `Claimed on the agreement of two independent fits, not on this gain alone: ${first.agreement_reason || "the fit on the validation data agrees with the calibration fit"}.` : "";
    const gainBox = el("div", { id: "diag-gain", style: "flex: 0 1 22rem;", dataset: { gain: String(total) } },
      el("p", { style: S.kicker }, "How much better the extended model is"),
      el("p", { style: S.gain }, `${Math.abs(total).toFixed(1)} % ${total >= 0 ? "better" : "worse"}`),
      el("p", { style: S.gainText }, `Validated gain: ${misfit} on the validation data, which the fit did not see: `,
        el("strong", {}, `${num(vb)} → ${num(va)}`)),
      basis ? el("p", { style: S.small, id: "diag-basis" }, basis) : null);
    const { rows, split } = rmsdRows(manifest);
    const tbl = el("table", { id: "diag-rmsd", style: S.table },
      el("caption", { style: "text-align: left; font-weight: 600; padding-bottom: .2rem;" }, "RMSD of the band-passed record, nominal → extended model"),
      el("thead", {}, el("tr", {}, ["passage", "role", "nominal", "extended", "change"].map((c) => el("th", { scope: "col", style: S.th }, c)))),
      el("tbody", {}, rows.map((r) => el("tr", { dataset: { passage: String(r.passage), before: String(r.before), after: String(r.after) } },
        el("td", { style: S.td }, `passage ${r.passage}`), el("td", { style: S.td }, r.role),
        el("td", { style: S.num }, num(r.before)), el("td", { style: S.num }, num(r.after)),
        el("td", { style: `${S.num} font-weight: 600; color: ${r.change <= 0 ? "#0072B2" : "#D55E00"};` }, `${r.change <= 0 ? "−" : "+"}${Math.abs(r.change).toFixed(1)} %`)))));
    box.append(el("div", { style: S.row }, gainBox, el("div", { style: "flex: 1 1 28rem; min-width: 0;" }, tbl, split ? el("p", { style: S.small, id: "diag-split" }, `How the gain is measured: ${split}.`) : null)));
  }

  // ---- what the extended model still does not explain
  const un = info.unexplained_residual;
  if (un && typeof un === "object") {
    const ev = (un.per_data_set || []).flatMap((d) => (d.events || []).map((e) => ({ data: d.data, ...e })));
    const t0 = (e) => (Number.isFinite(e.t_s) ? e.t_s : e.t_start_s);
    const txt = un.n_events
      ? `Unexplained events: ${un.n_events} (${un.note || "energy the model has no account of"})${ev.length ? `; first: ${ev[0].data}, ${num(t0(ev[0]), 3)} s` : ""}.`
      : `Unexplained events: none — ${un.note || "no window with energy the model has no account of"}.`;
    box.append(el("p", { id: "diag-unexplained", style: `${S.small} ${un.unexplained ? "color: #D55E00; font-weight: 600;" : ""}` }, txt));
  }

  // ---- the extended scenario
  const ext = info.extended_scenario;
  if (ext && accepted.length) {
    const what = [];
    const d = ext.defects || {};
    for (const k of ["wheel_flats", "rail_joints", "corrugation", "hanging_sleepers"]) if ((d[k] || []).length) what.push(`defects.${k}`);
    const nom = manifest.scenario || {};
    if (ext.speed !== nom.speed) what.push("speed");
    if (JSON.stringify(ext.track) !== JSON.stringify(nom.track)) what.push("track");
    if (JSON.stringify(ext.sensors) !== JSON.stringify(nom.sensors)) what.push("sensors");
    if (ext.description !== nom.description) what.push("description");
    const name = `${String(ext.name || "scenario").replace(/[^\w.-]+/g, "_")}-extended${jobId ? `-${jobId}` : ""}.json`;
    box.append(el("p", { style: "margin: .8rem 0 0;" },
      el("button", { type: "button", class: "primary", id: "download-extended", onclick: () => saveFile(name, JSON.stringify(ext, null, 2), "application/json") }, "Download the extended scenario (JSON)"),
      " ", el("span", { class: "hint" }, what.length ? `the nominal scenario with ${what.join(", ")} set from the fit; open it on the Run page to rerun` : "")));
  }
  if (info.summary) box.append(el("details", { style: "margin-top: .6rem;" }, el("summary", { style: "color: #5a5a5f;" }, "The diagnosis in one line"), el("p", { style: S.small, id: "summary" }, info.summary)));
  return box;
}
