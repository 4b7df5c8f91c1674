// Compare two or more runs side by side: what differs in their scenarios, their metrics,
// and one row of panels per plot group with synchronised axes.
import * as api from "../api.js";
import { el, clear, fmt, prettyUnit, metricsByKey } from "../util.js";
import { plotComparison } from "../plots/comparison.js";
import { plotOverlay } from "../plots/overlay.js";
import { legendWithStats } from "../plots/accelerogram.js";
import { WEIGHTINGS, weightingFor } from "../weightings.js";
import { nominalBand } from "../plots/third_octave.js";
import { plotGroups, fetchGroup, GROUP_TITLES, isTimeGroup } from "./resultdata.js";

/** Flatten JSON to {"track.ballast.stiffness": 7e7, ...}. */
export function flatten(x, prefix = "", out = {}) {
  if (x && typeof x === "object") {
    const entries = Array.isArray(x) ? x.map((v, i) => [String(i), v]) : Object.entries(x);
    if (!entries.length) out[prefix] = Array.isArray(x) ? "[]" : "{}";
    for (const [k, v] of entries) flatten(v, prefix ? `${prefix}.${k}` : k, out);
  } else out[prefix] = x;
  return out;
}

const cap = (s) => (s ? s[0].toUpperCase() + s.slice(1) : s);

/** A value as a person writes it: 4e+8 → "4e8", 0.30000000000000004 → "0.3", true → "yes". */
export function shortValue(v) {
  if (typeof v !== "number") return fmt(v);
  if (!Number.isFinite(v) || v === 0) return String(v);
  const a = Math.abs(v);
  if (a >= 1e5 || a < 1e-3) {
    const [m, e] = v.toExponential(2).split("e");
    return `${String(Number(m))}e${Number(e)}`;
  }
  return String(Number(v.toPrecision(4)));
}

/**
 * A scenario path in words: "track.layers.2.element_stiffness" → "layer 3 element stiffness",
 * "vehicle.wheels.0.mass" → "wheel 1 mass", "speed" → "speed" (list items numbered from 1,
 * as the form shows them).
 */
export function fieldLabel(path) {
  const parts = path.split(".");
  const leaf = parts[parts.length - 1];
  const words = (s) => s.replace(/_/g, " ");
  if (/^\d+$/.test(leaf) && parts.length > 1) return `${words(parts[parts.length - 2]).replace(/s$/, "")} ${Number(leaf) + 1}`;
  const prev = parts[parts.length - 2];
  if (prev !== undefined && /^\d+$/.test(prev) && parts.length > 2) {
    return `${words(parts[parts.length - 3]).replace(/s$/, "")} ${Number(prev) + 1} ${words(leaf)}`;
  }
  return prev && !/^(analysis|track|vehicle|soil)$/.test(prev) ? `${words(prev)} ${words(leaf)}` : words(leaf);
}

/** Scenario fields whose shown value differs between runs (a field missing in one run and null
 * in another is the same "–" to a reader, so it is not a difference). */
export function differingFields(flats) {
  const keys = [...new Set(flats.flatMap((f) => Object.keys(f)))];
  return keys.filter((k) => !/^(name|description)$/.test(k)
    && new Set(flats.map((f) => shortValue(f[k] === undefined ? null : f[k]))).size > 1);
}

function axesFor(group, metas) {
  const m = metas[0] || {};
  const xu = prettyUnit(m.axisMeta?.unit) || "–";
  const yu = prettyUnit(m.unit) || "–";
  const q = cap(m.quantity || group);
  switch (group) {
    case "spectrum": return { xTitle: "Frequency [Hz]", yTitle: `${q} [${yu}]`, xType: "log", yType: "log" };
    case "third_octave": return { xTitle: "1/3-octave band centre frequency [Hz]", yTitle: `${q} [${m.unit || "dB"}]`, xType: "category", bar: true };
    case "attenuation": return { xTitle: "Depth below sleeper top [m]", yTitle: `${q} [${yu}]`, yType: "log" };
    case "transfer": return { xTitle: "Frequency [Hz]", yTitle: `${q} [${yu}]`, xType: "log", yType: "log" };
    default: return { xTitle: isTimeGroup(metas) ? "Time [s]" : `${cap(m.axisMeta?.quantity || m.axis || "index")} [${xu}]`, yTitle: `${q} [${yu}]` };
  }
}

/** A relative change in words: +12 %, −3.4 %, ±0 %; "" when the baseline is 0. */
export function pctChange(v0, v) {
  if (!Number.isFinite(v0) || !Number.isFinite(v) || v0 === 0) return "";
  const p = (100 * (v - v0)) / Math.abs(v0);
  if (Math.abs(p) < 0.05) return "±0 %";
  const r = Math.abs(p) >= 10 ? Math.round(p) : Number(p.toFixed(1));
  return `${r > 0 ? "+" : "−"}${Math.abs(r)} %`;
}

/** "sleeper acceleration RMS +12 % (0.83 → 0.93 m/s²)" */
export function changeInWords(what, v0, v, unit) {
  const u = prettyUnit(unit);
  const pct = pctChange(v0, v);
  return `${what} ${pct || "changed"} (${fmt(v0, 3)} → ${fmt(v, 3)}${u ? ` ${u}` : ""})`;
}

/** The largest band-level difference of `levels` against `base` on the same bands, or null. */
export function largestBandDifference(centre, base, levels) {
  let best = null;
  centre.forEach((c, k) => {
    const a = base[k], b = levels[k];
    if (!Number.isFinite(a) || !Number.isFinite(b)) return;
    if (!best || Math.abs(b - a) > Math.abs(best.d)) best = { d: b - a, fc: c, a, b };
  });
  return best;
}

const VIBRATION = new Set(["acceleration", "velocity"]);


export async function compareView(main, { query }) {
  main.append(el("h1", {}, "Compare runs"));
  const pre = new Set((query.get("ids") || "").split(",").filter(Boolean));
  const state = { mode: query.get("mode") === "side" ? "side" : "overlay", baseline: query.get("baseline") || "",
    weighting: WEIGHTINGS[query.get("weighting")] ? query.get("weighting") : "" };
  const pick = el("fieldset", { class: "card pick", id: "compare-pick" }, el("legend", {}, "Runs to compare (succeeded jobs)"));
  const go = el("button", { type: "button", class: "primary", id: "compare-go" }, "Compare");
  const out = el("section", { id: "compare-out", "aria-live": "polite" });
  main.append(pick, out);

  let list = [];
  try { list = await api.jobs({ state: "succeeded" }); } catch (err) { pick.append(el("div", { class: "error" }, err.message)); return; }
  list = list.filter((j) => j.kind !== "validation");
  if (!list.length) { pick.append(el("p", {}, "No succeeded runs yet. ", el("a", { href: "#/" }, "Run one"), ".")); return; }
  for (const j of list) {
    const id = `cmp-${j.id}`;
    pick.append(el("div", { class: "toggle" }, el("input", { type: "checkbox", id, value: j.id, checked: pre.has(j.id) }),
      el("label", { for: id }, `${j.name || j.id} · ${j.kind} · ${j.finished_at || j.created_at || ""}`)));
  }
  pick.append(go);

  const remember = (ids) => {
    const q = new URLSearchParams({ ids: ids.join(",") });
    if (state.mode === "side") q.set("mode", "side");
    if (state.baseline) q.set("baseline", state.baseline);
    if (state.weighting) q.set("weighting", state.weighting);
    history.replaceState(null, "", `#/compare?${q.toString().replace(/%2C/g, ",")}`);
  };

  const compare = async () => {
    // the runs in the order the address names them, then the ones ticked since
    const checked = [...pick.querySelectorAll("input:checked")].map((x) => x.value);
    const ids = [...[...pre].filter((id) => checked.includes(id)), ...checked.filter((id) => !pre.has(id))];
    clear(out);
    delete out.dataset.done;
    if (ids.length < 2) { out.append(el("p", { class: "error", role: "alert" }, "Pick at least two runs.")); return; }
    if (!ids.includes(state.baseline)) state.baseline = ids[0];
    remember(ids);
    out.append(el("p", {}, "Loading…"));
    const runs = await Promise.all(ids.map(async (id) => ({ id, job: list.find((j) => j.id === id), manifest: await api.result(id) })));
    // run labels: the job name, made unique by what differs in the scenarios
    const flats = runs.map((r) => flatten(r.manifest.scenario || {}));
    const differing = differingFields(flats);
    const names = runs.map((r) => r.job?.name || r.job?.id);
    const namesUnique = new Set(names).size === names.length;
    runs.forEach((r, i) => {
      // a unique job name is label enough; otherwise the first difference, in words
      const diff = namesUnique ? "" : differing.slice(0, 1).map((k) => `${fieldLabel(k)} ${shortValue(flats[i][k])}`).join("");
      r.label = `${names[i]}${diff ? ` (${diff})` : ""}`;
    });

    // plot groups present in every run
    const perRun = runs.map((r) => new Map(plotGroups(r.manifest)));
    const groups = [...perRun[0].keys()].filter((g) => perRun.every((m) => m.has(g)) && g !== "diagnosis");
    // one quantity per panel: transfer magnitudes only, and only the first series' unit
    const comparable = (g, metas) => {
      let m = metas;
      if (g === "transfer") m = m.filter((x) => !/phase|coherence/i.test(`${x.quantity} ${x.name}`));
      return m.filter((x) => x.unit === m[0]?.unit);
    };
    // time histories of several sensors differ by orders of magnitude: one figure per
    // series there; spectra, band levels and transfer functions keep a group together
    const figures = [];
    const timed = []; // time histories present in every run: their RMS, peak, spectrum, bands
    for (const g of groups) {
      const metas0 = comparable(g, perRun[0].get(g));
      if (isTimeGroup(metas0)) {
        for (const m of metas0) {
          const inAll = perRun.every((pr) => pr.get(g).some((x) => x.name === m.name));
          if (!inAll) continue;
          figures.push({ g, id: `compare-${g}-${m.name}`.replace(/[^\w-]/g, "_"), title: `${GROUP_TITLES[g] || g}: ${m.label || m.name}`, pick: (metas) => metas.filter((x) => x.name === m.name), series: m });
          timed.push(m);
        }
      } else figures.push({ g, id: `compare-${g}`, title: GROUP_TITLES[g] || g, pick: (metas) => metas });
    }
    // everything fetched once; the display mode and the baseline only redraw
    for (const f of figures) {
      try {
        const metasOf = (i) => f.pick(comparable(f.g, perRun[i].get(f.g)));
        const fetched = await Promise.all(runs.map((r, i) => fetchGroup(r.id, metasOf(i), { maxPoints: 3000 }, f.g)));
        f.ax = axesFor(f.g, metasOf(0));
        f.perRun = fetched.map((items) => items.map(({ meta, s }) => ({
          label: meta.label || meta.name, unit: meta.unit, peak: s.peak, rms: s.rms,
          x: f.g === "third_octave" ? s.x.map(nominalBand) : s.x, y: s.y,
        })));
      } catch (err) { f.error = err.message; }
    }
    // spectra and 1/3-octave levels of the vibration records, computed by the service from the
    // whole record (results without spectra of their own: time_domain, hammer)
    const hasOwn = groups.includes("spectrum") || groups.includes("third_octave");
    const baseFigures = figures.slice();
    const stats = new Map(); // series name → per run signal analysis (or null)
    // (re)load the service's analyses of the records, weighted as chosen, and the figures made of them
    const loadStats = async () => {
      stats.clear();
      await Promise.all(timed.map(async (m) => {
        const weighting = weightingFor(state.weighting, m.quantity);
        stats.set(m.name, await Promise.all(runs.map((r) => api.signal(r.id, m.name, { maxPoints: 2, weighting }).catch(() => null))));
      }));
      figures.length = 0;
      figures.push(...baseFigures);
      if (hasOwn) return;
      for (const m of timed) {
        const sig = stats.get(m.name);
        if (!VIBRATION.has(m.quantity) || sig.some((x) => !x)) continue;
        const what = m.label || m.name;
        const u = prettyUnit(m.unit);
        const w = sig[0].weighting;
        // the quantity is in the figure's title; a weighted axis title stays short enough to fit
        const wq = w ? `${w}-weighted` : cap(m.quantity);
        const wt = w ? `, weighted ${WEIGHTINGS[w]?.text || w}` : "";
        figures.push({
          g: "spectrum", id: `compare-spectrum-${m.name}`.replace(/[^\w-]/g, "_"), title: `Amplitude spectrum${w ? `, ${w} weighted` : ""}: ${what}`, weighting: w,
          ax: { xTitle: "Frequency [Hz]", yTitle: `${wq} amplitude [${u}]`, xType: "log", yType: "log" },
          perRun: sig.map((x) => [{ label: what, unit: m.unit, x: x.spectrum.predicted.x, y: x.spectrum.predicted.y }]),
        });
        const ref = `${shortValue(sig[0].bands.reference)} ${prettyUnit(sig[0].bands.reference_unit)}`;
        // one category axis: the union of the bands, in frequency order
        const all = [...new Set(sig.flatMap((x) => x.bands.centre.map((c) => Math.round(10 * Math.log10(c / 1000)))))].sort((a, b) => a - b);
        figures.push({
          g: "third_octave", id: `compare-bands-${m.name}`.replace(/[^\w-]/g, "_"), title: `One-third-octave band levels${wt}: ${what}`, bands: m, weighting: w,
          ax: { xTitle: "1/3-octave band centre frequency [Hz]", yTitle: `${wq} level [dB re ${ref}]`, xType: "category", bar: true },
          perRun: sig.map((x) => {
            const at = new Map(x.bands.centre.map((c, k) => [Math.round(10 * Math.log10(c / 1000)), x.bands.levels.predicted[k]]));
            return [{ label: what, unit: "dB", fc: all.map((n) => 1000 * 10 ** (n / 10)), x: all.map((n) => nominalBand(1000 * 10 ** (n / 10))), y: all.map((n) => (at.has(n) ? at.get(n) : null)) }];
          }),
        });
      }
    };
    await loadStats();
    clear(out);

    // display controls: overlay or side by side, and the baseline run
    const radio = (value, text) => el("span", { class: "toggle" },
      el("input", { type: "radio", name: "compare-mode", id: `compare-mode-${value}`, value, checked: state.mode === value }),
      el("label", { for: `compare-mode-${value}` }, text));
    const baseSel = el("select", { id: "compare-baseline" }, runs.map((r) => el("option", { value: r.id, selected: r.id === state.baseline }, r.label)));
    // a weighting is offered when some record of the runs has the quantity it weights
    const quantities = new Set(timed.map((m) => m.quantity));
    const wSel = el("select", { id: "compare-weighting" }, el("option", { value: "" }, "none"),
      Object.entries(WEIGHTINGS).map(([k, v]) => el("option", { value: k, selected: k === state.weighting, disabled: !quantities.has(v.quantity) }, v.text)));
    out.append(el("fieldset", { class: "card controls", id: "compare-controls" }, el("legend", {}, "Display"),
      el("span", { class: "ctl" }, radio("overlay", "Overlay on shared axes"), radio("side", "Side by side")),
      el("span", { class: "ctl" }, el("label", { for: "compare-baseline" }, "Baseline run"), baseSel),
      el("span", { class: "ctl", title: "applied by the service to the records before their RMS, peak, spectra and band levels" },
        el("label", { for: "compare-weighting" }, "Frequency weighting"), wSel),
      el("p", { class: "clones" }, "Clone and edit: ", runs.flatMap((r, i) => [i ? " · " : "",
        el("a", { href: `#/?clone=${encodeURIComponent(r.id)}`, class: "clone", dataset: { id: r.id }, "aria-label": `Clone ${r.label} and edit` }, r.label)]))));

    if (differing.length) {
      out.append(el("section", { class: "card" }, el("h2", {}, "What differs"),
        el("table", { class: "data" },
          el("thead", {}, el("tr", {}, el("th", { scope: "col" }, "Scenario field"), runs.map((r) => el("th", { scope: "col" }, r.job?.name || r.job?.id)))),
          el("tbody", {}, differing.slice(0, 40).map((k) => el("tr", { dataset: { field: k } },
            el("td", {}, fieldLabel(k), " ", el("code", { class: "hint" }, k)),
            flats.map((f) => el("td", { class: "num" }, shortValue(f[k] === undefined ? null : f[k])))))))));
    }
    const diffs = el("section", { class: "card", id: "compare-diffs" });
    const metricsBox = el("div");
    out.append(diffs, metricsBox);
    const figBox = el("div", { id: "compare-figures" });
    out.append(figBox);
    const byKey = runs.map((r) => metricsByKey(r.manifest.metrics));  // typed metrics of each run, by "name [unit]"
    const mkeys = [...new Set(byKey.flatMap((m) => Object.keys(m)))];
    const meta = Object.assign({}, ...byKey.slice().reverse());  // name and unit of each key

    const render = async () => {
      delete out.dataset.done;
      const b = Math.max(0, runs.findIndex((r) => r.id === state.baseline));
      const base = runs[b];
      out.dataset.baseline = base.id;
      out.dataset.mode = state.mode;
      out.dataset.weighting = state.weighting;
      remember(ids);
      // differences in words and units, each run against the baseline
      clear(diffs).append(el("h2", {}, `Differences from the baseline: ${base.label}`));
      const ul = el("ul", { class: "diffs" });
      runs.forEach((r, i) => {
        if (i === b) return;
        const items = [];
        for (const m of timed) {
          const sig = stats.get(m.name);
          const s0 = sig?.[b], s1 = sig?.[i];
          if (!s0 || !s1 || !Number.isFinite(s0.rms) || !Number.isFinite(s1.rms)) continue;
          const what = `${m.label || m.name}${s0.weighting ? ` (${s0.weighting} weighted)` : ""}`;
          // a record the runs share unchanged (the hammer's force) is said once, not as ±0 %
          if (s0.rms === s1.rms && s0.peak === s1.peak) { items.push(el("li", { dataset: { run: r.id, series: m.name, kind: "same" } }, `${what}: the same`)); continue; }
          items.push(el("li", { dataset: { run: r.id, series: m.name, kind: "rms" } }, changeInWords(`${what} RMS`, s0.rms, s1.rms, m.unit)));
          items.push(el("li", { dataset: { run: r.id, series: m.name, kind: "peak" } }, changeInWords(`${what} peak`, s0.peak, s1.peak, m.unit)));
          if (VIBRATION.has(m.quantity) && s0.bands && s1.bands) {
            const at = new Map(s1.bands.centre.map((c, k) => [Math.round(10 * Math.log10(c / 1000)), s1.bands.levels.predicted[k]]));
            const d = largestBandDifference(s0.bands.centre, s0.bands.levels.predicted, s0.bands.centre.map((c) => at.get(Math.round(10 * Math.log10(c / 1000)))));
            if (d) items.push(el("li", { dataset: { run: r.id, series: m.name, kind: "bands" } },
              `${what} 1/3-octave levels: largest difference ${d.d >= 0 ? "+" : "−"}${Math.abs(d.d).toFixed(1)} dB in the ${nominalBand(d.fc)} Hz band (${d.a.toFixed(1)} → ${d.b.toFixed(1)} dB)`));
          }
        }
        for (const k of mkeys) {
          const v0 = byKey[b][k]?.value, v = byKey[i][k]?.value;
          if (typeof v0 !== "number" || typeof v !== "number" || v0 === v || fmt(v0, 3) === fmt(v, 3)) continue;
          items.push(el("li", { dataset: { run: r.id, metric: k, kind: "metric" } }, changeInWords(meta[k].name, v0, v, meta[k].unit)));
        }
        ul.append(el("li", { dataset: { run: r.id } }, el("strong", {}, r.label), items.length ? el("ul", {}, items) : " — no difference in its records or metrics"));
      });
      diffs.append(ul, el("p", { class: "hint" }, "RMS and peak of each whole record at full resolution, computed by the service",
        state.weighting ? `, ${WEIGHTINGS[state.weighting].quantity} records ${state.weighting} weighted` : "", "; percentages relative to the baseline."));
      // metrics, relative to the baseline
      clear(metricsBox);
      if (mkeys.length) {
        metricsBox.append(el("section", { class: "card" }, el("h2", {}, "Metrics"),
          el("table", { class: "data", id: "compare-metrics" },
            el("thead", {}, el("tr", {}, el("th", { scope: "col" }, "Metric"), el("th", { scope: "col" }, "Unit"), runs.map((r, i) => el("th", { scope: "col" }, r.label, i === b ? " (baseline)" : " (vs baseline)")))),
            el("tbody", {}, mkeys.map((k) => {
              const m = meta[k];
              const v0 = byKey[b][k]?.value;
              return el("tr", {}, el("td", { title: m.description || undefined }, m.name), el("td", {}, prettyUnit(m.unit) || "–"), runs.map((r, i) => {
                const v = byKey[i][k]?.value;
                const rel = i !== b && typeof v === "number" && typeof v0 === "number" ? pctChange(v0, v) : "";
                return el("td", { class: "num" }, fmt(v), rel ? ` (${rel})` : "");
              }));
            })))));
      }
      if (window.Plotly) for (const d of figBox.querySelectorAll(".js-plotly-plot")) window.Plotly.purge(d);
      clear(figBox);
      for (const f of figures) {
        const gd = el("div", { class: "plot", id: f.id, role: "group", "aria-label": `${f.title}, ${runs.length} runs ${state.mode === "side" ? "side by side" : "overlaid"}` });
        const caption = state.mode === "side" ? "Axes are synchronised: zoom or pan one panel and the others follow."
          : `${runs.length} runs on shared axes; the baseline (${base.label}) is drawn ${f.ax?.bar ? "outlined" : "thicker"}.`;
        figBox.append(el("figure", { class: "card plot-card" }, el("h2", {}, f.title), gd, el("figcaption", { class: "hint" }, caption)));
        if (f.error || !f.perRun) { gd.append(el("p", { class: "error" }, `Could not draw: ${f.error || "no data"}`)); continue; }
        try {
          if (state.mode === "side") {
            await plotComparison(gd, { panels: runs.map((r, i) => ({ run: r.label, traces: f.perRun[i] })), ...f.ax });
          } else {
            const traces = [];
            runs.forEach((r, i) => f.perRun[i].forEach((t, k) => traces.push({
              label: f.perRun[i].length > 1 ? `${r.label} · ${t.label}` : r.label, run: i, series: k, baseline: i === b, x: t.x, y: t.y,
              // time histories: the record's max and RMS in the legend, the value and unit on hover
              suffix: f.series ? legendWithStats("", t) : "", hover: f.series ? `%{y:.4g} ${prettyUnit(t.unit)}` : undefined,
            })));
            await plotOverlay(gd, { traces, ...f.ax, unified: Boolean(f.series) });
          }
        } catch (err) { gd.append(el("p", { class: "error" }, `Could not draw: ${err.message}`)); }
      }
      out.dataset.done = "true";
    };
    baseSel.addEventListener("change", () => { state.baseline = baseSel.value; render(); });
    wSel.addEventListener("change", async () => {
      delete out.dataset.done;
      state.weighting = wSel.value;
      await loadStats();
      await render();
    });
    for (const r of out.querySelectorAll("input[name='compare-mode']")) r.addEventListener("change", () => { if (r.checked) { state.mode = r.value; render(); } });
    await render();
  };
  go.addEventListener("click", () => compare().catch((err) => { clear(out).append(el("div", { class: "error", role: "alert" }, err.message)); }));
  if (pre.size >= 2) await compare();
}
