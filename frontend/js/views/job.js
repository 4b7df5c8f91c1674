// One job: live progress (server-sent events) with a cancel button while it runs, then
// its result. Leaving the page and coming back (or reloading) finds the same state.
import * as api from "../api.js";
import { el, fmtTime, announce } from "../util.js";
import { renderResult } from "./result.js";

export function stateBadge(state) {
  return el("span", { class: `badge state-${state}` }, state);
}

export async function jobView(main, { params }) {
  const id = params[0];
  const h1 = el("h1", {}, "Job ", el("code", {}, id));
  main.append(h1);
  const head = el("div", { class: "card job-head" });
  const bar = el("progress", { id: "job-progress", max: 1, value: 0, "aria-labelledby": "job-progress-label" });
  const pct = el("span", { id: "job-percent", class: "percent" }, "0 %");
  const msg = el("span", { id: "job-message", class: "message" });
  const state = el("span", { id: "job-state" });
  const cancel = el("button", { type: "button", id: "cancel-job", class: "danger" }, "Cancel");
  const progressRow = el("div", { class: "progress-row", role: "status", "aria-live": "polite" },
    el("span", { id: "job-progress-label", class: "visually-hidden" }, "Progress"), bar, pct, msg);
  const meta = el("p", { class: "hint" });
  const errBox = el("div", { class: "error", role: "alert", hidden: true });
  const cloneLink = el("a", { href: `#/?clone=${encodeURIComponent(id)}`, class: "button-link", id: "clone-job" }, "Clone and edit");
  head.append(el("p", {}, "State: ", state, " ", cancel, " ", cloneLink), progressRow, meta, errBox);
  const resultBox = el("section", { id: "result", "aria-label": "Result" });
  main.append(head, resultBox);

  let shown = false;
  const show = async (j) => {
    h1.replaceChildren(j.name ? `${j.name} ` : "Job ", el("code", {}, j.id));
    state.replaceChildren(stateBadge(j.state));
    bar.value = j.progress;
    pct.textContent = `${Math.round(j.progress * 100)} %`;
    msg.textContent = j.message || "";
    meta.textContent = `${j.kind || ""} · submitted ${fmtTime(j.created_at || j.created)}${j.finished_at ? ` · finished ${fmtTime(j.finished_at)}` : ""}${j.attempts > 1 ? ` · attempt ${j.attempts}` : ""}${j.cached ? " · cached result" : ""}`;
    const live = !api.TERMINAL.has(j.state);
    cancel.hidden = !live;
    cloneLink.hidden = j.kind === "validation";
    cancel.disabled = Boolean(j.cancel_requested);
    if (j.state === "failed") { errBox.hidden = false; errBox.replaceChildren(el("strong", {}, "The job failed. "), el("a", { href: `#/?clone=${encodeURIComponent(j.id)}` }, "Edit the scenario and resubmit"), el("pre", {}, j.error || j.message || "no reason given")); }
    if (j.state === "cancelled") { errBox.hidden = false; errBox.replaceChildren(`Cancelled${j.message ? `: ${j.message}` : ""}.`); }
    if (j.state === "succeeded" && !shown) {
      shown = true;
      bar.value = 1; pct.textContent = "100 %";
      announce(`Job ${j.name || j.id} finished.`);
      resultBox.replaceChildren(el("p", {}, "Loading the result…"));
      // aria-busy while the result's figures are drawn one after another (assistive technology
      // waits for the region; the browser tests wait for it too)
      resultBox.setAttribute("aria-busy", "true");
      try {
        await renderResult(resultBox, j, await api.result(j.id));
      } catch (err) {
        resultBox.replaceChildren(el("div", { class: "error", role: "alert" }, `Could not load the result: ${err.message}`));
      } finally {
        resultBox.setAttribute("aria-busy", "false");
      }
    }
  };
  cancel.addEventListener("click", async () => {
    cancel.disabled = true;
    msg.textContent = "Cancelling…";
    try { const j = await api.cancelJob(id); if (j) await show(j); } catch (err) { msg.textContent = `Cancel failed: ${err.message}`; cancel.disabled = false; }
  });

  let job;
  try { job = await api.job(id); } catch (err) {
    head.replaceChildren(el("div", { class: "error", role: "alert" }, err.status === 404 ? `No job ${id} (it may belong to another user).` : err.message));
    return;
  }
  await show(job);
  if (api.TERMINAL.has(job.state)) return;
  return api.followJob(id, (j) => { show(j); });
}
