// The verification table (/api/v1/validation): each case, its source, computed against
// reference, error against tolerance, and whether it passed.
import * as api from "../api.js";
import { el, clear, fmt, prettyUnit } from "../util.js";

export async function validationView(main, { query } = {}) {
  // #/validation?cases=id1,id2: the rows of those cases only (a link to a few cases), computed apart
  const cases = ((query && query.get("cases")) || "").split(",").map((c) => c.trim()).filter(Boolean);
  main.append(el("h1", {}, "Verification"),
    el("p", {}, "Each row checks the model against a closed form or a published number; the tolerance says how far apart they may be and why."));
  if (cases.length) {
    main.append(el("p", { class: "hint", id: "validation-selection" }, `A selection of ${cases.length} case${cases.length > 1 ? "s" : ""}: ${cases.join(", ")}. `,
      el("a", { href: "#/validation" }, "Every case")));
  }
  const box = el("div", { class: "card", id: "validation-table", "aria-live": "polite" });
  const refresh = el("button", { type: "button", class: "secondary" }, "Recompute now");
  main.append(el("div", { class: "toolbar" }, refresh), box);
  let timer = null;
  let stopped = false;

  const load = async (force = false) => {
    clearTimeout(timer);
    let out;
    try { out = await api.validation({ refresh: force, cases }); } catch (err) {
      clear(box).append(el("div", { class: "error", role: "alert" }, err.message));
      return;
    }
    clear(box);
    const rows = out.rows || [];
    if (!rows.length) {
      box.append(el("p", { role: "status" }, out.state && out.state !== "succeeded"
        ? `The table is being computed (job ${out.job_id || ""}: ${out.state}); this page refreshes by itself.`
        : "No verification cases registered yet."));
      if (!stopped && out.state && !["succeeded", "failed", "cancelled"].includes(out.state)) timer = setTimeout(() => load(false), 2000);
      return;
    }
    const statusOf = (r) => r.status || (r.passed ? "pass" : "FAIL");
    const passed = rows.filter((r) => statusOf(r) === "pass").length;
    const known = rows.filter((r) => statusOf(r) === "known-discrepancy").length;
    box.append(el("p", { class: "summary" }, el("strong", {}, `${passed} of ${rows.length} cases pass`),
      known ? `, ${known} known discrepancies (published numbers not reproduced; the reason is under the badge)` : "",
      out.computed_at ? ` · computed ${out.computed_at}` : ""));
    box.append(el("p", { class: "hint" }, "Error is relative unless marked *; hover a tolerance for its reason, an error for how it is measured."));
    box.append(el("div", { class: "scroll" }, el("table", { class: "data validation" },
      el("thead", {}, el("tr", {}, ["Case", "Result", "Title", "Source", "Metric", "Computed", "Reference", "Error", "Tolerance", "Unit"].map((h) => el("th", { scope: "col" }, h)))),
      el("tbody", {}, rows.map((r) => { const st = statusOf(r); const ok = st === "pass"; const kd = st === "known-discrepancy";
        return el("tr", { class: ok ? "pass" : (kd ? "known" : "fail"), dataset: { id: r.id } },
        el("td", {}, el("code", {}, r.id)),
        el("td", {}, el("span", { class: `badge ${ok ? "state-succeeded" : (kd ? "state-cancelled" : "state-failed")}` },
            ok ? "pass" : (kd ? "≠ known discrepancy" : (st === "unexpected-pass" ? "unexpected pass" : "fail"))),
          r.exception ? el("div", { class: "hint" }, r.exception) : null,
          !ok && r.known_discrepancy ? el("div", { class: "hint" }, r.known_discrepancy) : null),
        el("td", {}, r.title || ""), el("td", {}, r.source || ""),
        el("td", {}, r.metric || ""), el("td", { class: "num" }, fmt(r.computed)), el("td", { class: "num" }, fmt(r.reference)),
        el("td", { class: "num", title: r.error_kind ? `error measure: ${r.error_kind}` : "" }, fmt(r.error), r.error_kind && r.error_kind !== "relative" ? el("span", { class: "hint" }, " *") : null),
        el("td", { class: "num", title: r.tolerance_reason || "" }, fmt(r.tolerance)), el("td", {}, prettyUnit(r.unit) || "–")); })))));
  };
  refresh.addEventListener("click", () => load(true));
  await load(false);
  return () => { stopped = true; clearTimeout(timer); };
}
