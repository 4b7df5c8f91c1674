// From a result manifest (GET /jobs/{id}/result) to the typed data each plot takes.
// The manifest lists every array with its quantity, unit, abscissa (`axis`) and plot
// `group`; arrays that only serve as another's abscissa are not plotted on their own.
import * as api from "../api.js";
import { prettyUnit, metricValues } from "../util.js";
import { plotAccelerogram } from "../plots/accelerogram.js";
import { plotSpectrum } from "../plots/spectrum.js";
import { plotThirdOctave, referenceOf } from "../plots/third_octave.js";
import { plotAttenuation } from "../plots/attenuation.js";
import { plotTransfer } from "../plots/transfer.js";
import { plotResidual, plotEvidence, plotBeforeAfter, plotDiagnosisLines } from "../plots/diagnosis.js";
import { plotLines } from "../plots/lines.js";
import { notClaimedReason, diagnosisOf } from "./diagnosis.js";

export const GROUP_ORDER = ["accelerogram", "velocity", "displacement", "force", "spectrum", "third_octave", "attenuation", "transfer", "diagnosis", "sweep"];
export const GROUP_TITLES = {
  accelerogram: "Accelerograms", velocity: "Velocities", displacement: "Displacements", force: "Wheel–rail force",
  spectrum: "Amplitude spectra", third_octave: "One-third-octave band levels", attenuation: "Attenuation with depth",
  transfer: "Transfer functions", diagnosis: "Diagnosis", sweep: "Parameter sweep", decay: "Track decay rate (EN 15461)", force_spectrum: "Hammer force autospectrum",
};
const cap = (s) => (s ? s[0].toUpperCase() + s.slice(1) : s);

/** Series that are plotted (those with an abscissa, or not used as one), by group, in display order. */
export function plotGroups(manifest) {
  const all = manifest.series || [];
  const byName = new Map(all.map((s) => [s.name, s]));
  const axes = new Set(all.map((s) => s.axis).filter(Boolean));
  const groups = new Map();
  for (const s of all) {
    if (!s.axis && axes.has(s.name)) continue; // an abscissa only
    const g = s.group || "other";
    if (!groups.has(g)) groups.set(g, []);
    groups.get(g).push({ ...s, axisMeta: s.axis ? byName.get(s.axis) : null });
  }
  const order = (g) => { const i = GROUP_ORDER.indexOf(g); return i < 0 ? 99 : i; };
  return [...groups.entries()].sort((a, b) => order(a[0]) - order(b[0]));
}

export const isTimeGroup = (metas) => metas.every((m) => (m.axisMeta?.quantity || "") === "time" || /^t$|time/.test(m.axis || ""));

/** Groups drawn on a logarithmic frequency axis. */
export const LOG_X_GROUPS = new Set(["spectrum", "transfer"]);
const FULL = 200_000; // the service's largest max_points

/**
 * Keep the minimum and maximum of `y` in each of `nbins` bins equally wide in log10(x)
 * (x > 0 only). The service decimates in equal index buckets, which on a log axis leaves
 * the first decades almost empty; this keeps every decade equally resolved.
 */
export function logDecimate(x, y, nbins = 1500) {
  const idx = [];
  for (let k = 0; k < x.length; k++) if (x[k] > 0 && y[k] !== null && Number.isFinite(y[k])) idx.push(k);
  if (idx.length <= 2 * nbins) return { x: idx.map((k) => x[k]), y: idx.map((k) => y[k]) };
  const l0 = Math.log10(x[idx[0]]), l1 = Math.log10(x[idx[idx.length - 1]]);
  const w = (l1 - l0) / nbins || 1;
  const keep = [];
  let b = -1, lo = -1, hi = -1;
  const flush = () => { if (lo >= 0) keep.push(...(lo === hi ? [lo] : lo < hi ? [lo, hi] : [hi, lo])); };
  for (const k of idx) {
    const bk = Math.min(nbins - 1, Math.floor((Math.log10(x[k]) - l0) / w));
    if (bk !== b) { flush(); b = bk; lo = hi = k; continue; }
    if (y[k] < y[lo]) lo = k;
    if (y[k] > y[hi]) hi = k;
  }
  flush();
  return { x: keep.map((k) => x[k]), y: keep.map((k) => y[k]) };
}

/** Fetch the arrays of one group (decimated for display; log-frequency groups in log bins). */
export async function fetchGroup(jobId, metas, opts = {}, group = "") {
  const logx = LOG_X_GROUPS.has(group) && opts.t0 === undefined && (opts.maxPoints ?? 0) < FULL;
  const data = await Promise.all(metas.map((m) => api.series(jobId, m.name, logx ? { ...opts, maxPoints: FULL } : opts)));
  return metas.map((m, i) => {
    let s = data[i];
    if (logx && s.y.length > 2 * 1500) {
      const d = logDecimate(s.x, s.y);
      s = { ...s, x: d.x, y: d.y, decimated: true };
    }
    return { meta: m, s };
  });
}

const label = (m) => m.label || m.name;
const isMeasured = (m) => /measured/i.test(m.name) || /measured/i.test(m.label || "");
const xUnit = (m, s) => s.axisUnit || m.axisMeta?.unit || "";

/**
 * The plot of one group: {draw(gd) → Promise, kind} built from fetched arrays.
 * `extra.overlay` adds measured traces to accelerograms: [{sensor, label, t, y, unit}].
 */
export function buildPlot(group, items, manifest, extra = {}) {
  const metas = items.map((x) => x.meta);
  const quantity = cap(metas[0]?.quantity || group);
  if (group === "third_octave") {
    const ref = referenceOf(metas[0]?.unit);
    return { kind: "third_octave", draw: (gd) => plotThirdOctave(gd, { traces: items.map(({ meta, s }) => ({ label: label(meta), fc: s.x, level: s.y })), reference: ref, quantity }) };
  }
  if (group === "spectrum") {
    // one figure per unit: a rig result holds PSDs of forces, displacements and accelerations
    const units = [...new Set(metas.map((m) => m.unit))];
    const figs = units.map((u) => (gd) => plotSpectrum(gd, {
      traces: items.filter(({ meta }) => meta.unit === u).map(({ meta, s }) => ({ label: label(meta), f: s.x, y: s.y, unit: meta.unit, measured: isMeasured(meta) })),
      quantity, title: units.length > 1 ? `${quantity} [${prettyUnit(u)}]` : "",
    }));
    if (figs.length === 1) return { kind: "spectrum", draw: figs[0] };
    return { kind: "spectrum", parts: figs, draw: (gd) => drawParts(gd, figs) };
  }
  if (group === "attenuation") {
    return { kind: "attenuation", draw: (gd) => plotAttenuation(gd, { traces: items.map(({ meta, s }) => ({ label: label(meta), depth: s.x, y: s.y, unit: meta.unit })), quantity }) };
  }
  if (group === "transfer") {
    // "<base>.magnitude" pairs with "<base>.phase" and "<base>.coherence"; one figure per unit
    const base = (m) => m.name.replace(/[._](magnitude|mag|abs|phase|coherence|coh)$/i, "");
    const part = (m) => (/phase/i.test(m.quantity) || /[._]phase$/i.test(m.name) ? "phase" : /coherence/i.test(m.quantity) || /[._]coh(erence)?$/i.test(m.name) ? "coherence" : "magnitude");
    const byBase = new Map();
    for (const it of items) {
      const b = base(it.meta);
      if (!byBase.has(b)) byBase.set(b, {});
      byBase.get(b)[part(it.meta)] = it;
    }
    const byUnit = new Map();
    for (const p of byBase.values()) {
      if (!p.magnitude) continue;
      const u = p.magnitude.meta.unit;
      if (!byUnit.has(u)) byUnit.set(u, []);
      byUnit.get(u).push({
        label: label(p.magnitude.meta).replace(/\s*\|H\|\s*$/, ""), f: p.magnitude.s.x, magnitude: p.magnitude.s.y, unit: u,
        phase: p.phase?.s.y, coherence: p.coherence?.s.y,
        // a measured hammer test's per-hit FRFs (hammer_record): thin, the rejected ones marked
        hit: /^(hit\d+|laser\.sleeper-?\d+)\./.test(p.magnitude.meta.name), rejected: /REJECTED/.test(p.magnitude.meta.label || ""),
      });
    }
    const figs = [...byUnit.entries()].map(([u, traces]) => {
      const first = traces[0].label.split(/[\s.]/)[0];
      const q = /^(receptance|mobility|accelerance|dynamic)/i.test(first) ? cap(first) : cap(byBase.size ? "Magnitude" : "Magnitude");
      return (gd) => plotTransfer(gd, { traces, quantity: q, title: byUnit.size > 1 ? `${q} [${u}]` : "" });
    });
    if (figs.length === 1) return { kind: "transfer", draw: figs[0] };
    return { kind: "transfer", parts: figs, draw: (gd) => drawParts(gd, figs) };
  }
  if (group === "diagnosis") return buildDiagnosis(items, manifest);
  if (isTimeGroup(metas)) {
    // one panel per series; when a group holds a measured record, all share one panel
    const shared = metas.some(isMeasured);
    const traces = items.map(({ meta, s }) => ({
      label: label(meta), sensor: shared ? quantity : label(meta), t: s.x, y: s.y, unit: meta.unit, measured: isMeasured(meta), name: meta.name,
      peak: s.peak, rms: s.rms,
    }));
    for (const o of extra.overlay || []) {
      const target = traces.find((t) => t.label === o.sensor || t.name === o.sensor) || traces[0];
      traces.push({ label: o.label, sensor: target ? target.sensor : o.sensor, t: o.t, y: o.y, unit: o.unit, measured: true });
    }
    return { kind: "time", draw: (gd) => plotAccelerogram(gd, { traces, quantity, timeUnit: xUnit(metas[0], items[0].s) || "s" }) };
  }
  return {
    kind: "lines",
    draw: (gd) => plotLines(gd, {
      traces: items.map(({ meta, s }) => ({ label: label(meta), x: s.x, y: s.y })),
      xTitle: items[0] ? `${cap(items[0].meta.axisMeta?.quantity || items[0].meta.axis || "index")} [${xUnit(items[0].meta, items[0].s) || "–"}]` : "",
      yTitle: `${quantity} [${metas[0]?.unit || "–"}]`,
    }),
  };
}

/** Titles of the diagnosis' secondary figures, by the abscissa they share. */
function diagnosisTitle(axisName, role) {
  if (/third_octave_f$/.test(axisName)) return `One-third-octave levels, ${role}: measured, nominal, extended`;
  if (/coherence_f$/.test(axisName)) return `Coherence of measured and model, ${role}`;
  if (/^evidence\.spectrum/.test(axisName)) return "Evidence: level difference measured − nominal model";
  if (/^passage\d+\.time$/.test(axisName)) return "Evidence: impulses in the residual (high-passed envelope, calibration passage)";
  return axisName;
}

function buildDiagnosis(items, manifest) {
  const info = diagnosisOf(manifest);  // the typed report (or, stored before it, info)
  const metrics = metricValues(manifest.metrics);
  const timeOf = (it) => (it.meta.axisMeta?.quantity || "") === "time" || /time$/.test(it.meta.axis || "");
  const timed = items.filter(timeOf);
  // the before/after is shown on the last passage: with two or more, the one the fit did not see
  const bases = [...new Set(timed.filter(({ meta }) => !/^evidence\./.test(meta.name)).map(({ meta }) => meta.axis))].sort();
  const first = bases[bases.length - 1];
  const prefix = first ? first.split(".")[0] : "";
  const role = bases.length > 1 ? `validation ${prefix.replace(/(\d+)$/, " $1")} (not used in the fit)` : `${prefix.replace(/(\d+)$/, " $1")}`;
  const onFirst = timed.filter((it) => it.meta.axis === first);
  const residual = onFirst.filter(({ meta }) => /residual/i.test(meta.name)).map(({ meta, s }) => ({ t: s.x, y: s.y, unit: meta.unit, label: label(meta) }));
  const pick = (re) => onFirst.find(({ meta }) => !/residual|envelope/i.test(meta.name) && re.test(`${meta.name} ${meta.label || ""}`));
  const measured = pick(/measured/i), before = pick(/baseline|before|nominal/i), after = pick(/extended|after|calibrated/i);
  // every candidate cause with its validated gain on its own misfit, claimed or not and why
  let evidence = (info.findings || []).map((f) => ({
    name: f.cause, score: Number(f.gain_pct ?? f.combined_gain_pct ?? 0), claimed: Boolean(f.claimed), metric: f.metric,
    threshold: Number.isFinite(f.min_gain_pct) ? f.min_gain_pct : undefined, reason: notClaimedReason(f),
  }));
  let evidenceLabel = "Validated gain on the cause's own misfit [%]";
  if (!evidence.length && info.evidence && typeof info.evidence === "object") {
    evidence = Object.entries(info.evidence).filter(([, v]) => v && typeof v.score === "number").map(([name, v]) => ({ name, score: v.score }));
    evidenceLabel = "Evidence score [–]";
  }
  const cause = info.top_cause ?? (info.causes || [])[0];
  const acc = (info.accepted || [])[0];
  const gain = acc ? acc.gain_pct : undefined;
  const m = (k) => (Number.isFinite(metrics[k]) ? metrics[k] : undefined);
  const parts = [];
  if (measured || before || after) {
    const ref = (measured || before || after).s;
    parts.push((gd) => plotBeforeAfter(gd, {
      beforeAfter: {
        t: ref.x, measured: measured?.s.y, before: before?.s.y, after: after?.s.y, unit: (measured || before || after).meta.unit, quantity: "Acceleration", axisUnit: ref.axisUnit || "s",
        rmsdBefore: m(`${prefix}.baseline.rmsd [-]`), rmsdAfter: m(`${prefix}.extended.rmsd [-]`), passage: role[0].toUpperCase() + role.slice(1),
      },
      gain, gainLabel: "validated gain",
    }));
  }
  if (residual.length) parts.push((gd) => plotResidual(gd, { residual, title: `Residual (measured − model, band-passed), ${role}` }));
  if (evidence.length) parts.push((gd) => plotEvidence(gd, { evidence, cause, axisLabel: evidenceLabel }));
  // the rest (band levels, coherence, evidence spectra): one line plot per abscissa
  const used = new Set([...onFirst.filter(({ meta }) => /residual/i.test(meta.name)), measured, before, after].filter(Boolean));
  const rest = new Map();
  for (const it of items) {
    const mine = it.meta.name.startsWith(`${prefix}.`) || /^evidence\./.test(it.meta.name);
    if (used.has(it) || !mine) continue;
    const key = `${it.meta.axis}|${it.meta.unit}`;
    if (!rest.has(key)) rest.set(key, []);
    rest.get(key).push(it);
  }
  for (const group of rest.values()) {
    const mt = group[0].meta;
    const freq = (mt.axisMeta?.quantity || "") === "frequency";
    parts.push((gd) => plotDiagnosisLines(gd, {
      traces: group.map(({ meta, s }) => ({ name: meta.name, label: meta.label || (/^evidence\./.test(meta.name) ? meta.name.replace(/^evidence\./, "").replace(/_/g, " ") : ""), x: s.x, y: s.y })),
      xTitle: `${cap(mt.axisMeta?.quantity || mt.axis || "index")} [${prettyUnitLocal(mt.axisMeta?.unit)}]`,
      yTitle: `${cap(mt.quantity)} [${mt.unit && mt.unit !== "-" ? mt.unit : "–"}]`,
      title: mt.axis ? diagnosisTitle(mt.axis, role) : "", xType: freq ? "log" : "linear",
    }));
  }
  return { kind: "diagnosis", parts, cause, gain, summary: info.summary, draw: (gd) => drawParts(gd, parts) };
}

const prettyUnitLocal = (u) => (!u || u === "-" ? "–" : u.replace("^2", "²"));

/** Several figures in one container: one child div each (purged and rebuilt on redraw). */
async function drawParts(gd, parts) {
  if (window.Plotly) for (const d of gd.querySelectorAll(".js-plotly-plot")) window.Plotly.purge(d);
  gd.replaceChildren();
  for (const p of parts) { const d = document.createElement("div"); d.className = "plot sub"; gd.append(d); await p(d); }
  gd.classList.add("plotted");
  gd.dataset.points = String([...gd.querySelectorAll(".js-plotly-plot")].reduce((n, d) => n + Number(d.dataset.points || 0), 0));
}
