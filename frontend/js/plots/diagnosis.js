// Diagnosis: measured against the nominal and the extended model (one panel each, so the
// eye compares each model with the same measurement), the residual of both, and the
// validated gain of every candidate cause (claimed ones highlighted, the rest with the
// reason they were not claimed).
import { draw, axis, axisTitle, colour } from "./common.js";

/** Colours shared by the diagnosis figures (Okabe–Ito): measured black, nominal orange, extended blue. */
export const DIAG_COLOURS = { measured: "#000000", nominal: "#E69F00", extended: "#0072B2", claimed: "#D55E00", other: "#9FB6C8" };

/**
 * @typedef {Object} BeforeAfter
 * @property {number[]} t            time [s]
 * @property {number[]} [measured]   measured record
 * @property {number[]} [before]     nominal model
 * @property {number[]} [after]      extended model
 * @property {string} unit           e.g. "m/s^2"
 * @property {number} [rmsdBefore]   RMSD of the nominal model on this record [-]
 * @property {number} [rmsdAfter]    RMSD of the extended model on this record [-]
 * @property {string} [passage]      which record, in words
 */

/** Residual over time: nominal (orange) and extended (blue) on the same axes. */
export function plotResidual(gd, { residual, title = "Residual (measured − model)" }) {
  const out = residual.map((r, i) => {
    const ext = /extended/i.test(r.label || "");
    const nom = /nominal|baseline/i.test(r.label || "");
    const c = ext ? DIAG_COLOURS.extended : nom ? DIAG_COLOURS.nominal : colour(i + 3);
    return { type: "scattergl", mode: "lines", name: r.label || "residual", x: r.t, y: r.y, line: { color: c, width: ext ? 1.2 : 1 }, opacity: ext ? 1 : 0.85 };
  });
  return draw(gd, out, { title: { text: title }, xaxis: axis(axisTitle("Time", "s")), yaxis: axis(axisTitle("Residual", residual[0]?.unit)), height: 320 }, { filename: "residual" });
}

const pct = (v) => `${v >= 0 ? "" : "−"}${Math.abs(v).toFixed(1)} %`;

/**
 * Validated gain of every candidate cause, sorted, claimed causes highlighted; the bar's text
 * says whether it was claimed and, if not, why. `threshold` draws each cause's minimum gain.
 * @param {{name: string, score: number, claimed?: boolean, metric?: string, threshold?: number, reason?: string}[]} evidence
 */
export function plotEvidence(gd, { evidence, cause, title = "Validated gain per candidate cause", axisLabel = "Validated gain [%]" }) {
  const sorted = [...evidence].sort((a, b) => a.score - b.score);
  const isClaimed = (e) => (e.claimed === undefined ? e.name === cause : e.claimed);
  const ylab = (e) => (e.metric ? `${e.name} <span style="color:#666">(${e.metric})</span>` : e.name);
  const short = (r) => (r || "").replace(/\s*\(needs .*$/, "");
  const thr = sorted.filter((e) => e.threshold !== undefined);
  const xs = sorted.map((e) => e.score);
  // large losses (a crude extension making things worse) would squash the rest: the axis
  // stops at −25 % and the bar's number is written beside the axis
  const lo = Math.max(-25, Math.min(0, ...xs)), hi = Math.max(10, ...xs, ...thr.map((e) => e.threshold));
  const out = [{
    type: "bar", orientation: "h", x: xs, y: sorted.map(ylab), name: "validated gain",
    hovertext: sorted.map((e) => `${e.name}: ${pct(e.score)}${e.threshold !== undefined ? ` (needs ≥ ${e.threshold} %)` : ""}${e.reason ? `; ${e.reason}` : ""}`), hoverinfo: "text",
    marker: { color: sorted.map((e) => (isClaimed(e) ? DIAG_COLOURS.claimed : DIAG_COLOURS.other)), line: { color: "#000", width: sorted.map((e) => (isClaimed(e) ? 2 : 0)) } },
  }];
  if (thr.length) {
    out.push({ type: "scatter", mode: "markers", name: "minimum gain to claim", x: thr.map((e) => e.threshold), y: thr.map(ylab),
      marker: { symbol: "line-ns-open", size: 16, color: "#000", line: { width: 2 } }, hovertemplate: "needs ≥ %{x} %<extra></extra>" });
  }
  // the verdict of each candidate in a column right of the bars
  const annotations = sorted.map((e) => ({
    xref: "paper", x: 1, xanchor: "right", y: ylab(e), yref: "y", showarrow: false, align: "right", font: { size: 12, color: isClaimed(e) ? DIAG_COLOURS.claimed : "#444" },
    text: isClaimed(e) ? `<b>${pct(e.score)} — claimed</b>` : `${pct(e.score)} — ${short(e.reason) || "not claimed"}`,
  }));
  return draw(gd, out, {
    title: { text: cause ? `${title} — named cause: <b>${cause}</b>` : title },
    xaxis: axis(axisLabel, { range: [lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)], zeroline: true, zerolinecolor: "#888", domain: [0, 0.68] }),
    yaxis: axis("", { automargin: true }), height: 150 + 34 * sorted.length, showlegend: thr.length > 0, bargap: 0.35, annotations,
  }, { filename: "candidate-causes" });
}

/**
 * Measured against the nominal model (top panel) and against the extended model (bottom
 * panel), on matched time axes, each panel with its RMSD; the title names the record.
 * @param {HTMLElement} gd @param {{beforeAfter: BeforeAfter, gain?: number, gainLabel?: string}} data
 */
export function plotBeforeAfter(gd, { beforeAfter, gain, gainLabel = "validated gain" }) {
  const b = beforeAfter;
  const rows = [];
  if (b.before) rows.push({ key: "before", name: "nominal model", y: b.before, colour: DIAG_COLOURS.nominal, rmsd: b.rmsdBefore });
  if (b.after) rows.push({ key: "after", name: "extended model", y: b.after, colour: DIAG_COLOURS.extended, rmsd: b.rmsdAfter });
  if (!rows.length) rows.push({ key: "measured", name: "measured", y: null });
  const n = rows.length, gap = 0.12, h = (1 - gap * (n - 1)) / n;
  const layout = { height: 230 * n + 130, showlegend: true, annotations: [], margin: { l: 70, r: 20, t: 75, b: 55 } };
  const out = [];
  const yq = axisTitle(b.quantity || "Acceleration", b.unit);
  rows.forEach((r, i) => {
    const ax = i === 0 ? "" : String(i + 1);
    const top = 1 - i * (h + gap);
    layout[`yaxis${ax}`] = axis(yq, { domain: [top - h, top], anchor: `x${ax}`, matches: i ? "y" : undefined });
    layout[`xaxis${ax}`] = axis(i === n - 1 ? axisTitle(b.axisLabel || "Time", b.axisUnit || "s") : "", { anchor: `y${ax}`, matches: i ? "x" : undefined });
    const rm = Number.isFinite(r.rmsd) ? ` — RMSD ${r.rmsd.toPrecision(3)}` : "";
    layout.annotations.push({ text: `<b>measured vs ${r.name}</b>${rm}`, xref: "paper", yref: `y${ax} domain`, x: 0, y: 1.02, xanchor: "left", yanchor: "bottom", showarrow: false, font: { size: 13, color: r.colour || "#000" } });
    // the model below, the measurement thin and black on top: where they agree the colour hides
    if (r.y) out.push({ type: "scattergl", mode: "lines", name: r.name, x: b.t, y: r.y, xaxis: `x${ax}`, yaxis: `y${ax}`, line: { color: r.colour, width: 2 }, opacity: 0.9, meta: { model: r.key } });
    if (b.measured) out.push({ type: "scattergl", mode: "lines", name: "measured", legendgroup: "measured", showlegend: i === 0, x: b.t, y: b.measured, xaxis: `x${ax}`, yaxis: `y${ax}`, line: { color: DIAG_COLOURS.measured, width: 0.9 }, opacity: 0.8, meta: { measured: true } });
  });
  const g = gain === undefined || gain === null ? "" : ` — ${gainLabel}: <b>${Number(gain).toFixed(1)} %</b>`;
  layout.title = { text: `${b.passage ? `${b.passage}: ` : ""}measured vs models${g}<br><span style="font-size:11px;color:#666">drag to zoom; both panels follow</span>`, font: { size: 15 } };
  layout.legend = { orientation: "h", y: -0.12 };
  return draw(gd, out, layout, { filename: "before-after" });
}

/** The role of a diagnosis series from its name or label: measured, nominal or extended model. */
export function roleOf(name = "", label = "") {
  const s = `${name} ${label}`;
  if (/measured/i.test(s)) return "measured";
  if (/extended/i.test(s)) return "extended";
  if (/baseline|nominal/i.test(s)) return "nominal";
  return "";
}
const ROLE_NAMES = { measured: "measured", nominal: "nominal model", extended: "extended model" };

/**
 * Secondary diagnosis figures (band levels, coherence, evidence spectra) with the colours of
 * the before/after figure: measured black, nominal orange dashed, extended blue.
 * @param {{traces: {name: string, label?: string, x: number[], y: number[]}[], xTitle: string, yTitle: string, title?: string, xType?: string}} data
 */
export function plotDiagnosisLines(gd, { traces, xTitle, yTitle, title = "", xType = "linear" }) {
  const style = { measured: { color: DIAG_COLOURS.measured, width: 1.5 }, nominal: { color: DIAG_COLOURS.nominal, dash: "dash", width: 2 }, extended: { color: DIAG_COLOURS.extended, width: 2 } };
  const out = traces.map((t, i) => {
    const r = roleOf(t.name, t.label);
    return {
      type: t.x.length > 5000 ? "scattergl" : "scatter", mode: t.x.length < 60 ? "lines+markers" : "lines",
      name: r ? ROLE_NAMES[r] : t.label || t.name, x: t.x, y: t.y, line: style[r] || { color: colour(i + 4), dash: i ? "dash" : "solid" },
    };
  });
  return draw(gd, out, { title: { text: title }, xaxis: axis(xTitle, { type: xType }), yaxis: axis(yTitle), height: 340 }, { filename: "diagnosis" });
}
