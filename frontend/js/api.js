// The ONLY module of the dashboard that talks HTTP to the TrackVib service (/api/v1).
// Every other module calls these functions and receives plain, normalised objects.

const meta = document.querySelector('meta[name="trackvib-api"]');
export const API_BASE = (meta && meta.content) || "/api/v1";

/** An HTTP error with the service's `detail` (string or FastAPI/pydantic error list). */
export class ApiError extends Error {
  constructor(status, detail, url) {
    super(ApiError.describe(detail) || `HTTP ${status}`);
    this.status = status;
    this.detail = detail;
    this.url = url;
  }
  /** One readable line per problem: "speed: Input should be greater than 0". */
  static describe(detail) {
    if (detail === undefined || detail === null) return "";
    if (typeof detail === "string") return detail;
    if (Array.isArray(detail)) {
      return detail.map((d) => {
        const loc = (d.loc || []).filter((p) => p !== "body").join(".");
        return loc ? `${loc}: ${d.msg}` : d.msg;
      }).join("\n");
    }
    if (detail.message) return detail.message;
    return JSON.stringify(detail);
  }
}

function apiKey() {
  try { return localStorage.getItem("trackvib.apiKey") || ""; } catch { return ""; }
}
export function setApiKey(key) {
  try { key ? localStorage.setItem("trackvib.apiKey", key) : localStorage.removeItem("trackvib.apiKey"); } catch { /* private mode */ }
}

function url(path, query) {
  const u = new URL(API_BASE + path, window.location.origin);
  for (const [k, v] of Object.entries(query || {})) {
    if (v !== undefined && v !== null && v !== "") u.searchParams.set(k, v);
  }
  return u.toString();
}

async function request(method, path, { query, json, form, signal, raw } = {}) {
  const headers = { Accept: "application/json" };
  const key = apiKey();
  if (key) headers["X-API-Key"] = key;
  let body;
  if (json !== undefined) { headers["Content-Type"] = "application/json"; body = JSON.stringify(json); }
  if (form !== undefined) body = form;
  const target = url(path, query);
  let res;
  try {
    res = await fetch(target, { method, headers, body, signal });
  } catch (err) {
    if (err.name === "AbortError") throw err;
    throw new ApiError(0, `The service at ${window.location.origin} does not answer (${err.message}). Is \`trackvib serve\` running?`, target);
  }
  if (!res.ok) {
    let detail = `${res.status} ${res.statusText}`;
    try { const j = await res.json(); detail = j.detail ?? j; } catch { /* not JSON */ }
    throw new ApiError(res.status, detail, target);
  }
  if (raw) return res;
  if (res.status === 204) return null;
  const text = await res.text();
  return text ? JSON.parse(text) : null;
}

/** Accept a bare list or a {items|jobs|presets|rows|measurements: [...]} envelope. */
function asList(x, ...keys) {
  if (Array.isArray(x)) return x;
  for (const k of [...keys, "items", "results", "data"]) if (x && Array.isArray(x[k])) return x[k];
  return [];
}

// ------------------------------------------------------------------ service
export const health = () => request("GET", "/health");
export const schema = () => request("GET", "/schema");

/** Presets: [{name, title, description, kind, default}] whatever envelope the service uses. */
export async function presets() {
  const x = await request("GET", "/presets");
  if (x && !Array.isArray(x) && !x.presets && !x.items && typeof x === "object") {
    return Object.entries(x).map(([name, v]) => ({ name, ...(typeof v === "object" ? v : { title: String(v) }) }));
  }
  return asList(x, "presets").map((p) => (typeof p === "string" ? { name: p } : p));
}

/** The scenario JSON of one preset (unwraps {scenario: ...} if the service wraps it). */
export async function preset(name) {
  const x = await request("GET", `/presets/${encodeURIComponent(name)}`);
  return x && x.scenario && x.track === undefined ? x.scenario : x;
}

// ------------------------------------------------------------------ jobs
/** Normalise a job row: {id, state, progress 0..1, message, kind, name, created, ...}. */
export function normJob(j) {
  if (!j) return j;
  const job = j.job && !j.id ? j.job : j;
  let p = job.progress;
  if (p && typeof p === "object") { job.message = job.message ?? p.message; p = p.fraction ?? p.value; }
  return { ...job, id: String(job.id ?? job.job_id), progress: Number(p ?? 0), message: job.message ?? job.progress_message ?? "" };
}

/** Submit a scenario (or, with scenario null, a preset by name); resolves with the job (202). */
export async function submitJob(scenario, { preset, useCache = false, name } = {}) {
  const body = scenario ? { scenario } : { preset };
  if (useCache) body.use_cache = true;
  if (name) body.name = name;
  return normJob(await request("POST", "/jobs", { json: body }));
}
export async function jobs({ state, kind, limit } = {}) {
  return asList(await request("GET", "/jobs", { query: { state, kind, limit } }), "jobs").map(normJob);
}
export async function job(id, { wait } = {}) {
  return normJob(await request("GET", `/jobs/${encodeURIComponent(id)}`, { query: { wait } }));
}
export async function cancelJob(id) {
  const x = await request("DELETE", `/jobs/${encodeURIComponent(id)}`);
  return x ? normJob(x) : null;
}
/** The scenario a job was submitted with (any state): GET /jobs/{id}/scenario. */
export const jobScenario = (id) => request("GET", `/jobs/${encodeURIComponent(id)}/scenario`);
export const result = (id) => request("GET", `/jobs/${encodeURIComponent(id)}/result`);

export const TERMINAL = new Set(["succeeded", "failed", "cancelled"]);

/**
 * Follow a job's progress: server-sent events from /jobs/{id}/events, falling back to
 * long-polling GET /jobs/{id}?wait= when the stream breaks. Calls onUpdate(job) for each
 * change; returns a function that stops following.
 */
export function followJob(id, onUpdate) {
  let stopped = false;
  let es = null;
  let last = null;
  const deliver = (j) => {
    if (stopped || !j) return;
    last = j;
    onUpdate(j);
    if (TERMINAL.has(j.state)) stop();
  };
  const poll = async () => {
    while (!stopped) {
      try {
        deliver(await job(id, { wait: 5 }));
        if (last && TERMINAL.has(last.state)) return;
      } catch (err) {
        if (stopped) return;
        await new Promise((r) => setTimeout(r, 1000));
      }
    }
  };
  const stop = () => { stopped = true; if (es) es.close(); };
  if (typeof EventSource !== "undefined") {
    const key = apiKey();
    es = new EventSource(url(`/jobs/${encodeURIComponent(id)}/events`, key ? { api_key: key } : {}));
    const handler = (ev) => {
      let d;
      try { d = JSON.parse(ev.data); } catch { return; }
      const prev = last || {};
      deliver(normJob({ ...prev, ...d, id: d.id ?? d.job_id ?? id }));
    };
    es.onmessage = handler;
    for (const type of ["progress", "state", "job", "update", "done", "end"]) es.addEventListener(type, handler);
    es.onerror = () => {
      if (stopped) return;
      es.close(); es = null;
      // the stream ended or broke: confirm the state with REST and keep polling if needed
      poll();
    };
  } else {
    poll();
  }
  return stop;
}

/**
 * One result array, decimated on the server for display.
 * Returns {name, x: number[], y: number[], unit, axisUnit, nTotal, decimated, extra}.
 */
export async function series(id, name, { maxPoints = 4000, t0, t1 } = {}) {
  const x = await request("GET", `/jobs/${encodeURIComponent(id)}/series/${encodeURIComponent(name)}`,
    { query: { max_points: maxPoints, t0, t1 } });
  return normSeries(x, name);
}

/** Spectrum and band levels of a predicted time history; with `measurement`, measured against
 * predicted (aligned, residual, RMSD, criteria, spectra, coherence): GET /jobs/{id}/signal/{name}. */
export function signal(id, name, { measurement, channel, shiftS, maxPoints = 4000, weighting } = {}) {
  return request("GET", `/jobs/${encodeURIComponent(id)}/signal/${encodeURIComponent(name)}`,
    { query: { measurement, channel, shift_s: shiftS, max_points: maxPoints, weighting: weighting || undefined } });
}

export function normSeries(s, name) {
  const y = s.y ?? s.values ?? s.data ?? [];
  const x = s.x ?? s.axis_values ?? s.t ?? s.time ?? s.abscissa ?? (Array.isArray(y) ? y.map((_, i) => i) : []);
  return {
    name: s.name ?? name,
    x, y,
    unit: s.unit ?? "",
    axis: s.axis ?? null,
    axisUnit: s.axis_unit ?? s.x_unit ?? "",
    nTotal: s.n_total ?? s.n ?? s.length ?? y.length,
    decimated: Boolean(s.decimated ?? (s.n_total && s.n_total > y.length)),
    rms: Number.isFinite(s.rms) ? s.rms : null,
    peak: Number.isFinite(s.peak) ? s.peak : null,
    extra: s,
  };
}

/**
 * A download prepared by the service at full resolution: format "json" (manifest and every
 * array) or "csv" (the metrics, or the named series as columns with their axis). Resolves
 * with {blob, filename}.
 */
export async function download(id, { format = "json", series: names } = {}) {
  const res = await request("GET", `/jobs/${encodeURIComponent(id)}/download`,
    { query: { format, series: names && names.length ? names.join(",") : undefined }, raw: true });
  const cd = res.headers.get("Content-Disposition") || "";
  const m = cd.match(/filename="?([^";]+)"?/);
  return { blob: await res.blob(), filename: m ? m[1] : `${id}.${format}` };
}

// ------------------------------------------------------------------ measurements
export async function uploadMeasurement(file, fields = {}) {
  const form = new FormData();
  form.append("file", file, file.name);
  for (const [k, v] of Object.entries(fields)) if (v !== undefined && v !== null && v !== "") form.append(k, v);
  return request("POST", "/measurements", { form });
}
/** Preview of an upload with the given options and column mapping (nothing is stored). */
export async function previewMeasurement(file, fields = {}) {
  const form = new FormData();
  form.append("file", file, file.name);
  for (const [k, v] of Object.entries(fields)) if (v !== undefined && v !== null && v !== "") form.append(k, v);
  return request("POST", "/measurements/preview", { form });
}
export async function measurements() { return asList(await request("GET", "/measurements"), "measurements"); }
export const measurement = (id) => request("GET", `/measurements/${encodeURIComponent(id)}`);
export const deleteMeasurement = (id) => request("DELETE", `/measurements/${encodeURIComponent(id)}`);
/**
 * The parsed channels of a measurement in SI units, as plain arrays:
 * [{channel, quantity, unit, fs, t0, x: time [s] or position [m], y, profile: bool}].
 */
export async function measurementData(id) {
  const d = await request("GET", `/measurements/${encodeURIComponent(id)}/data`);
  return asList(d, "series").map((s) => {
    if (Array.isArray(s.data) && s.fs) {
      const t0 = s.t0 || 0;
      return { channel: s.channel, quantity: s.quantity, unit: s.unit, fs: s.fs, t0, y: s.data, x: s.data.map((_, k) => t0 + k / s.fs), profile: false };
    }
    return { channel: s.channel || "profile", quantity: "elevation", unit: "m", fs: null, t0: null, x: s.position, y: s.elevation, profile: true };
  });
}

// ------------------------------------------------------------------ verification
/** The verification table: {state, job_id, computed_at, rows: [...]} (rows empty while computing).
 *  Reading is a GET; computing it is a POST (it queues a job), done when it was never computed or on refresh.
 *  ``cases``: the ids of a selection of cases (default: every case); a selection is computed and cached apart. */
export async function validation({ refresh = false, cases = [] } = {}) {
  let x;
  if (!refresh) {
    const q = cases.length ? `?cases=${encodeURIComponent(cases.join(","))}` : "";
    try { x = await request("GET", "/validation" + q); } catch (err) { if (err.status !== 404) throw err; }
  }
  if (x === undefined) x = await request("POST", "/validation", { json: cases.length ? { refresh, cases } : { refresh } });
  return Array.isArray(x) ? { state: "succeeded", rows: x } : x;
}
