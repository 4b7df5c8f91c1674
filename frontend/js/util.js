// Small DOM and formatting helpers shared by the views and the forms (no HTTP here).

/** Create an element: el("button", {class: "x", onclick: f}, "text", child, ...). */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith("on") && typeof v === "function") node.addEventListener(k.slice(2), v);
    else if (k === "class") node.className = v;
    else if (k === "dataset") Object.assign(node.dataset, v);
    else if (k === "text") node.textContent = v;
    else if (v === true) node.setAttribute(k, "");
    else node.setAttribute(k, String(v));
  }
  for (const c of children.flat()) {
    if (c === undefined || c === null || c === false) continue;
    node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return node;
}

/**
 * A job's or result's metrics, the typed list the service sends
 * ([{key: "name [unit]", name, unit, value, description}], solvers.results.Metric), by key.
 */
export function metricsByKey(metrics) {
  const out = {};
  for (const m of metrics || []) out[m.key] = m;
  return out;
}

/** The metrics' values by key "name [unit]" (null when the value is not finite). */
export function metricValues(metrics) {
  const out = {};
  for (const m of metrics || []) out[m.key] = m.value;
  return out;
}

export function clear(node) { while (node.firstChild) node.removeChild(node.firstChild); return node; }

const SUP = { "2": "²", "3": "³", "4": "⁴", "-1": "⁻¹", "-2": "⁻²", "(2/3)": "^(2/3)" };

/** Pretty unit for display: "m/s^2" → "m/s²"; "-" or "" → "" (dimensionless). */
export function prettyUnit(unit) {
  if (!unit || unit === "-" || unit === "1") return "";
  return String(unit).replace(/\^(-?\d+|\(2\/3\))/g, (m, p) => SUP[p] ?? m).replace(/\bu(m|s)\b/g, "µ$1");
}

/** Axis title "Quantity [unit]" ("[–]" for dimensionless). */
export function axisTitle(quantity, unit) {
  const u = prettyUnit(unit);
  return `${quantity} [${u || "–"}]`;
}

/**
 * Split a schema description "Young's modulus [Pa] (note)" into label, unit and remark.
 * The unit is the first bracketed group, as DESIGN.md §3 prescribes.
 */
export function parseDescription(description) {
  const d = description || "";
  const m = d.match(/\[([^\]]*)\]/);
  if (!m) return { label: d.trim(), unit: null, remark: "" };
  const label = d.slice(0, m.index).trim().replace(/[,;:]$/, "");
  const remark = d.slice(m.index + m[0].length).replace(/^[\s;,.:]+/, "").trim();
  return { label, unit: m[1].trim(), remark };
}

/** Compact number formatting for tables: 3 significant digits, exponent for extremes. */
export function fmt(v, digits = 4) {
  if (v === null || v === undefined) return "–";
  if (typeof v === "boolean") return v ? "yes" : "no";
  if (typeof v !== "number") return String(v);
  if (!Number.isFinite(v)) return String(v);
  if (v === 0) return "0";
  const a = Math.abs(v);
  if (a >= 1e5 || a < 1e-3) return v.toExponential(digits - 1);
  return String(Number(v.toPrecision(digits)));
}

export function fmtTime(t) {
  if (!t) return "–";
  const d = typeof t === "number" ? new Date(t < 1e12 ? t * 1000 : t) : new Date(t);
  if (Number.isNaN(d.getTime())) return String(t);
  return d.toLocaleString();
}

/** Save a Blob or string as a file download. */
export function saveFile(name, content, type = "application/octet-stream") {
  const blob = content instanceof Blob ? content : new Blob([content], { type });
  const url = URL.createObjectURL(blob);
  const a = el("a", { href: url, download: name });
  document.body.append(a); a.click(); a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 5000);
}

export function escapeHtml(s) {
  return String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c]));
}

/** Announce a message to screen readers and show it in the status line. */
export function announce(msg, kind = "info") {
  const s = document.getElementById("status");
  if (!s) return;
  s.textContent = msg;
  s.dataset.kind = kind;
}
