// The result of one job: metrics, tables, provenance, downloads, and one figure per
// plot group (accelerograms with measured overlays, spectra, 1/3 octaves, attenuation,
// transfer functions, diagnosis).
import * as api from "../api.js";
import { el, clear, fmt, saveFile, prettyUnit, announce } from "../util.js";
import { plotly } from "../plotly-loader.js";
import { plotGroups, fetchGroup, buildPlot, GROUP_TITLES, isTimeGroup } from "./resultdata.js";
import { buildReport } from "./report.js";
import { measuredChannels } from "./uploads.js";
import { diagnosisHeadline } from "./diagnosis.js";
import { measuredVsPredictedCard, derivedSpectra } from "./measured.js";

const DISPLAY_POINTS = 4000;
const FULL_POINTS = 200_000; // the service's largest max_points

export function tableOf(rows, { caption } = {}) {
  const cols = [...new Set(rows.flatMap((r) => Object.keys(r)))];
  return el("table", { class: "data" },
    caption ? el("caption", {}, caption) : null,
    el("thead", {}, el("tr", {}, cols.map((c) => el("th", { scope: "col" }, c)))),
    el("tbody", {}, rows.map((r) => el("tr", {}, cols.map((c) => el("td", {}, typeof r[c] === "object" && r[c] !== null ? JSON.stringify(r[c]) : fmt(r[c])))))));
}

/** CSV text of fetched series: wide when they share one abscissa, long otherwise. */
export function toCsv(items) {
  const q = (s) => (/[",\n]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s);
  const sameAxis = items.every((it) => it.s.x.length === items[0].s.x.length && it.meta.axis === items[0].meta.axis);
  const lines = [];
  if (sameAxis && items.length) {
    const ax = items[0].meta.axisMeta;
    lines.push([q(`${items[0].meta.axis || "index"} [${items[0].s.axisUnit || ax?.unit || "-"}]`), ...items.map((it) => q(`${it.meta.name} [${it.meta.unit || "-"}]`))].join(","));
    for (let k = 0; k < items[0].s.x.length; k++) lines.push([items[0].s.x[k], ...items.map((it) => it.s.y[k] ?? "")].join(","));
  } else {
    lines.push("series,x,x_unit,y,y_unit");
    for (const it of items) for (let k = 0; k < it.s.x.length; k++) lines.push([q(it.meta.name), it.s.x[k], q(it.s.axisUnit || ""), it.s.y[k] ?? "", q(it.meta.unit || "")].join(","));
  }
  return lines.join("\n") + "\n";
}

export async function renderResult(box, job, manifest) {
  clear(box);
  const groups = plotGroups(manifest);
  const prov = manifest.provenance || {};
  const provLine = `${prov.model || manifest.kind} · TrackVib ${prov.package_version || "?"} · scenario ${String(prov.scenario_hash || job.scenario_hash || "").slice(0, 12)}`;
  const figures = []; // {title, gd}
  // a full-resolution file prepared by the service; `fallback` builds one here if it cannot
  const serverDownload = async (opts, fallback) => {
    try { const { blob, filename } = await api.download(job.id, opts); saveFile(filename, blob); } catch (err) {
      announce(`The service could not prepare the file (${err.message}); saving what the page holds.`, "warn");
      await fallback();
    }
  };

  // ---------------------------------------------------------------- downloads
  const reportBtn = el("button", { type: "button", class: "secondary", id: "download-report" }, "HTML report");
  box.append(el("div", { class: "toolbar downloads", role: "group", "aria-label": "Downloads" },
    el("span", { class: "tb-label" }, "Download:"),
    el("button", { type: "button", class: "secondary", id: "download-json", onclick: () => serverDownload({ format: "json" }, () => saveFile(`trackvib-${job.id}-result.json`, JSON.stringify(manifest, null, 2), "application/json")) }, "Result JSON (all arrays)"),
    el("button", { type: "button", class: "secondary", onclick: () => serverDownload({ format: "csv" }, () => saveFile(`trackvib-${job.id}-metrics.csv`, "metric,value,unit\n" + (manifest.metrics || []).map((m) => `"${m.name}",${m.value ?? ""},"${m.unit}"`).join("\n") + "\n", "text/csv")) }, "Metrics CSV"),
    el("button", { type: "button", class: "secondary", onclick: () => saveFile(`trackvib-${job.id}-scenario.json`, JSON.stringify(manifest.scenario || {}, null, 2), "application/json") }, "Scenario JSON"),
    reportBtn,
    el("a", { href: `#/compare?ids=${encodeURIComponent(job.id)}`, class: "button-link" }, "Compare with other runs…")));
  reportBtn.addEventListener("click", async () => {
    reportBtn.disabled = true;
    announce("Building the report…");
    try {
      saveFile(`trackvib-${job.id}-report.html`, await buildReport(job, manifest, figures, { headline }), "text/html");
      announce("Report saved.");
    } catch (err) { announce(`Report failed: ${err.message}`, "bad"); }
    reportBtn.disabled = false;
  });

  // ---------------------------------------------------------------- numbers
  const info = manifest.info || {};
  let headline = null;
  if (manifest.kind === "diagnose") {
    // what was wrong and how much better the extended model is, before anything else
    headline = diagnosisHeadline(manifest, { jobId: job.id });
    box.prepend(headline);
  } else if (typeof info.summary === "string" && info.summary) {
    box.append(el("div", { class: "card finding", id: "summary", role: "note" },
      el("strong", {}, "Summary: "), info.summary));
  }
  const warn = manifest.warnings || [];
  if (warn.length) box.append(el("div", { class: "warning", role: "note" }, el("strong", {}, "Warnings of the run"), el("ul", {}, warn.map((w) => el("li", {}, w)))));
  const metrics = manifest.metrics || [];  // typed: {key, name, unit, value, description}
  // figures first (what a user comes for), then the numbers; a long metrics list starts folded
  const figBox = el("div", { class: "figures" });
  const numbers = el("details", { class: "card", id: "numbers", open: metrics.length <= 12 ? true : undefined },
    el("summary", {}, el("h3", {}, `Metrics (${metrics.length}), tables and provenance`)));
  if (metrics.length) {
    numbers.append(el("table", { class: "data metrics", id: "metrics" },
      el("thead", {}, el("tr", {}, el("th", { scope: "col" }, "Metric"), el("th", { scope: "col" }, "Value"), el("th", { scope: "col" }, "Unit"))),
      el("tbody", {}, metrics.map((m) => el("tr", { dataset: { metric: m.key } }, el("td", { title: m.description || undefined }, m.name), el("td", { class: "num" }, fmt(m.value)), el("td", {}, prettyUnit(m.unit) || "–"))))));
  }
  numbers.append(el("p", { class: "provenance" }, el("strong", {}, "Provenance: "), provLine, prov.created ? ` · created ${prov.created}` : ""));
  if ((prov.steps || []).length) numbers.append(tableOf(prov.steps.map((s) => ({ step: s.name, parameters: s.parameters })), { caption: "Processing steps" }));
  for (const t of manifest.tables || []) if (t.rows.length) numbers.append(tableOf(t.rows, { caption: t.name }));
  box.append(figBox, numbers);

  // ---------------------------------------------------------------- overlay of uploads
  const overlays = [];
  const timeGroups = groups.filter(([g, metas]) => isTimeGroup(metas) && !["force", "diagnosis"].includes(g));
  let redrawTime = async () => {};
  if (timeGroups.length) {
    const ov = el("details", { class: "card overlay", id: "overlay" }, el("summary", {}, el("h3", {}, "Overlay a measured record")));
    const mSel = el("select", { id: "overlay-measurement" });
    const sSel = el("select", { id: "overlay-sensor" });
    const addBtn = el("button", { type: "button", class: "secondary", id: "overlay-add" }, "Overlay");
    const clearBtn = el("button", { type: "button", class: "secondary" }, "Remove overlays");
    const ovMsg = el("p", { class: "hint", role: "status" });
    for (const m of timeGroups[0][1]) sSel.append(el("option", { value: m.name }, m.label || m.name));
    ov.append(el("div", { class: "toolbar" },
      el("span", {}, el("label", { for: "overlay-measurement" }, "Measured channel "), mSel),
      el("span", {}, el("label", { for: "overlay-sensor" }, "on sensor "), sSel), addBtn, clearBtn,
      el("a", { href: "#/uploads" }, "Upload a record…")), ovMsg);
    figBox.before(ov);
    try {
      const list = (await api.measurements()).filter((m) => m.kind !== "profile");
      for (const m of list) for (const c of m.channels || []) mSel.append(el("option", { value: `${m.id}::${c.channel}` }, `${m.filename} · ${c.channel} (${prettyUnit(c.unit)}, ${fmt(c.fs)} Hz)`));
      if (!mSel.options.length) { mSel.append(el("option", { value: "" }, "no uploads yet")); addBtn.disabled = true; }
      if (list.length) ov.open = true;
    } catch (err) { ovMsg.textContent = err.message; }
    addBtn.addEventListener("click", async () => {
      const [mid, ch] = mSel.value.split("::");
      if (!mid) return;
      ovMsg.textContent = "Loading the record…";
      try {
        const chans = await measuredChannels(mid);
        const c = chans.find((x) => x.channel === ch) || chans[0];
        overlays.push({ sensor: sSel.value, label: `measured: ${c.label}`, t: c.x, y: c.y, unit: c.unit });
        await redrawTime();
        ovMsg.textContent = `Overlaid ${c.label} on ${sSel.selectedOptions[0].textContent}.`;
      } catch (err) { ovMsg.textContent = `Could not overlay: ${err.message}`; }
    });
    clearBtn.addEventListener("click", async () => { overlays.length = 0; await redrawTime(); ovMsg.textContent = "Overlays removed."; });
  }

  // measured against predicted: any plotted time history (force included)
  const timeMetas = groups.filter(([g, metas]) => isTimeGroup(metas) && g !== "diagnosis").flatMap(([, metas]) => metas);
  if (timeMetas.length && manifest.kind !== "diagnose") figBox.before(measuredVsPredictedCard(job, timeMetas));

  // ---------------------------------------------------------------- figures
  for (const [group, metas] of groups) {
    const title = GROUP_TITLES[group] || group[0].toUpperCase() + group.slice(1);
    const gd = el("div", { class: "plot", id: `plot-${group}`, dataset: { group }, role: "group", "aria-label": `${title}: ${metas.map((m) => m.label || m.name).join(", ")}` });
    const note = el("span", { class: "hint" });
    const fig = el("figure", { class: "card plot-card" },
      el("h3", {}, title), gd,
      el("figcaption", {}, el("span", { class: "provenance" }, provLine), " ", note));
    const actions = el("div", { class: "toolbar plot-actions", role: "group", "aria-label": `${title} downloads` });
    fig.append(actions);
    figBox.append(fig);
    let items = [];
    const render = async (opts = {}) => {
      items = await fetchGroup(job.id, metas, { maxPoints: DISPLAY_POINTS, ...opts }, group);
      const plot = buildPlot(group, items, manifest, { overlay: group === timeGroups[0]?.[0] ? overlays : [] });
      await plot.draw(gd);
      const dec = items.filter((it) => it.s.decimated);
      note.textContent = dec.length ? `Display decimated on the server (${dec[0].s.y.length} of ${dec[0].s.nTotal} points); zoom in for full resolution, CSV gives every sample.` : "";
      return plot;
    };
    try {
      await render();
      const subs = gd.classList.contains("js-plotly-plot") ? [gd] : [...gd.querySelectorAll(".js-plotly-plot")];
      subs.forEach((g, i) => figures.push({ title: subs.length > 1 ? `${title} (${i + 1})` : title, gd: g }));
      actions.append(
        el("button", { type: "button", class: "secondary small", onclick: async () => {
          // one abscissa shared by the group: the service writes the table at full resolution;
          // otherwise (one axis per sensor) a long-format CSV is written here
          const local = async () => {
            let full = items;
            try { full = await fetchGroup(job.id, metas, { maxPoints: FULL_POINTS }); } catch { /* keep displayed data */ }
            saveFile(`trackvib-${job.id}-${group}.csv`, toCsv(full), "text/csv");
          };
          if (metas.every((m) => m.axis && m.axis === metas[0].axis)) await serverDownload({ format: "csv", series: metas.map((m) => m.name) }, local);
          else await local();
        } }, "CSV"),
        ...["png", "svg"].flatMap((fmtName) => subs.map((g, i) => el("button", {
          type: "button", class: "secondary small",
          onclick: async () => (await plotly()).downloadImage(g, { format: fmtName, filename: `trackvib-${job.id}-${group}${subs.length > 1 ? `-${i + 1}` : ""}`, width: g.clientWidth || 900, height: g.clientHeight || 450 }),
        }, fmtName.toUpperCase() + (subs.length > 1 ? ` ${i + 1}` : "")))));
      if (isTimeGroup(metas) && group !== "diagnosis") {
        // full resolution on zoom: refetch the visible window from the server
        let timer = null;
        gd.on("plotly_relayout", (ev) => {
          const r0 = ev["xaxis.range[0]"] ?? ev["xaxis.range"]?.[0];
          const r1 = ev["xaxis.range[1]"] ?? ev["xaxis.range"]?.[1];
          const auto = ev["xaxis.autorange"];
          if (r0 === undefined && !auto) return;
          if (!items.some((it) => it.s.decimated) && !auto) return;
          clearTimeout(timer);
          timer = setTimeout(() => render(auto ? {} : { t0: r0, t1: r1 }).catch(() => {}), 250);
        });
        if (group === timeGroups[0]?.[0]) redrawTime = () => render();
      }
    } catch (err) {
      gd.append(el("p", { class: "error" }, `Could not draw ${title}: ${err.message}`));
    }
  }
  // accelerograms without spectra of their own (time_domain, hammer): the service computes them
  const names = new Set(groups.map(([g]) => g));
  const acc = groups.find(([g, metas]) => g === "accelerogram" && isTimeGroup(metas));
  if (acc && !names.has("spectrum") && !names.has("third_octave")) {
    await derivedSpectra(figBox, job, acc[1]);
    for (const id of ["plot-derived-spectrum", "plot-derived-third_octave"]) {
      const g = figBox.querySelector(`#${id}`);
      if (g && g.classList.contains("js-plotly-plot")) figures.push({ title: g.closest("figure").querySelector("h3").textContent, gd: g });
    }
  }
  if (!groups.length) figBox.append(el("p", {}, "This result has no arrays to plot."));
  return { figures };
}
