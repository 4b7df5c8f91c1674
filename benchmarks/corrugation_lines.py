"""The corrugation's line on both passages: the prominence table behind its "line" claim basis
(solvers/diagnosis/causes/corrugation.py, ``line_evidence``), on world 2's TUNING and SEEN cases.

    python benchmarks/corrugation_lines.py --only t-,h- --out /tmp/i11c-lines            # scan every case
    python benchmarks/corrugation_lines.py --only t-corrugation,y-combined-1 --fit --out /tmp/i11c-lines
    python benchmarks/corrugation_lines.py --out /tmp/i11c-lines --report [--threshold-on t-,h-]

Per case, round 0 as the diagnosis runs it (the input ``trackvib diagnose`` builds, flag set
``survey``, ``claim_repeat.round0``):

* ``scan``: the largest weaker-passage prominence of a line at v/λ that ANY wavelength of the
  corrugation's search range reaches (``corrugation.line_scan``: sleeper-passing harmonics and
  lines that do not move with the speed left out). On a case without corrugation it bounds what
  a spurious corrugation fit could show: the null of the claim basis.
* ``truth``: where the case has a corrugation, the line evidence at the truth's wavelength.
* ``fit`` (with ``--fit``): the corrugation candidate as the diagnosis evaluates it
  (``core._evaluate``), its wavelength, the line evidence there, and whether it is claimed —
  "before" = on the gain or agreement basis (what the code without the line basis claimed; the
  line basis is tried only below both), "after" = on any basis.

Each case's result is written as soon as it finishes (``<out>/<case>.json``). The newest held-out
set (the last of seeds.SETS) is refused.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.claim_repeat import round0  # noqa: E402
from solvers.diagnosis import core  # noqa: E402
from solvers.diagnosis.causes import corrugation as corr  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402

ALLOWED = seeds.SEEN_PREFIXES


def run_case(case, fit: bool) -> dict:
    d = generate.generate_case(case)
    truth = json.loads((d / "truth.json").read_text())
    inp, cal, val, base, ev = round0(d)
    lo, hi = corr.wavelength_search(cal)
    out = {"id": case.id, "causes": list(case.causes), "band": case.band, "survey": case.survey,
           "search_m": [lo, hi], "scan": corr.line_scan(cal, val, lo, hi)}
    lam_t = truth.get("parameters", {}).get("corrugation", {}).get("wavelength_m")
    out["truth_wavelength_m"] = lam_t
    if lam_t:
        out["truth"] = corr.line_evidence(lam_t, cal, val)
    if fit:
        t0 = time.perf_counter()
        row = core._evaluate("corrugation", cal, val, base, ev, inp.options)
        out["fit"] = {k: row.get(k) for k in ("parameters", "gain_pct", "other_gain_pct", "min_gain_pct", "effect_significant",
                                              "claimed", "claim_basis", "agreement", "agreement_reason", "evidence_claim",
                                              "bound_test", "failed", "failure")}
        if not row.get("failed"):
            out["fit"]["line"] = corr.line_evidence(row["parameters"]["wavelength_m"], cal, val)
        out["fit"]["seconds"] = time.perf_counter() - t0
    return out


def _f(x, fmt="{:+.1f}"):
    return "–" if x is None else fmt.format(x)


def report(out: Path, threshold_on: str | None = None) -> str:
    ds = [json.loads(p.read_text()) for p in sorted(out.glob("*.json"))]
    ds = [d for d in ds if d["id"].startswith(ALLOWED)]
    lines = [f"threshold LINE_MIN_PROMINENCE_DB = {corr.LINE_MIN_PROMINENCE_DB:.1f} dB", "",
             "| case | truth | truth λ [mm] | at the truth: f cal / val [Hz], prominence cal / val [dB] | scan max: λ [mm], prominence cal / val [dB] "
             "| fit λ [mm] | at the fit: prominence cal / val [dB] | gain [%] | claimed before | claimed after (basis) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for d in sorted(ds, key=lambda d: ("corrugation" not in d["causes"], d["id"])):
        tr = d.get("truth")
        at_t = "–"
        if tr:
            a, b = tr["passages"]
            at_t = (f"{a['f_hz']:.1f} / {b['f_hz']:.1f}, {_f(a['prominence_db'])} / {_f(b['prominence_db'])}"
                    + (" (at s/n)" if any(p["at_sleeper_line"] for p in tr["passages"]) else ""))
        sc = d["scan"]
        scs = ("–" if sc.get("wavelength_m") is None else
               f"{1e3 * sc['wavelength_m']:.2f}, {sc['prominences_db'][0]:+.1f} / {sc['prominences_db'][1]:+.1f}")
        fit = d.get("fit")
        if fit and not fit.get("failed"):
            ln = fit["line"]
            pa, pb = (p["prominence_db"] for p in ln["passages"])
            before = bool(fit["claimed"] and fit["claim_basis"] in ("gain", "agreement"))
            fs = (f"{1e3 * fit['parameters']['wavelength_m']:.2f} | {_f(pa)} / {_f(pb)} | {fit['gain_pct']:.1f} "
                  f"| {int(before)} | {int(bool(fit['claimed']))} ({fit['claim_basis']}) |")
        else:
            fs = "– | – | – | – | – |"
        lines.append(f"| {d['id']} | {'+'.join(d['causes']) or 'none'} | {_f(d.get('truth_wavelength_m') and 1e3 * d['truth_wavelength_m'], '{:.2f}')} "
                     f"| {at_t} | {scs} | {fs}")
    # the null: the scan's maximum on cases without corrugation
    absent = [d for d in ds if "corrugation" not in d["causes"]]
    present = [d for d in ds if "corrugation" in d["causes"]]

    def stats(group, name):
        xs = np.array([d["scan"]["weaker_prominence_db"] for d in group if d["scan"].get("wavelength_m") is not None])
        if not xs.size:
            return [f"{name}: no cases"]
        return [f"{name}: {xs.size} cases without corrugation, scan maximum of the weaker passage's prominence: "
                f"median {np.median(xs):+.1f} dB, 90 % {np.quantile(xs, 0.9):+.1f} dB, max {xs.max():+.1f} dB "
                f"({max((d for d in group if d['scan'].get('wavelength_m') is not None), key=lambda d: d['scan']['weaker_prominence_db'])['id']}); "
                f"at or above the threshold: {int((xs >= corr.LINE_MIN_PROMINENCE_DB).sum())}"]
    lines.append("")
    if threshold_on:
        pre = tuple(p.strip() for p in threshold_on.split(",") if p.strip())
        lines += stats([d for d in absent if d["id"].startswith(pre)], f"set on {threshold_on}")
        lines += stats([d for d in absent if not d["id"].startswith(pre)], "checked on the rest")
    lines += stats(absent, "all")
    pt = [d for d in present if d.get("truth")]
    ok_t = [d["id"] for d in pt if d["truth"]["passed"]]
    lines.append(f"cases with corrugation: {len(pt)}; the line at the truth's λ passes on {len(ok_t)}")
    pf = [d for d in present if d.get("fit") and not d["fit"].get("failed")]
    lines.append(f"fitted: {len(pf)}; claimed before {sum(bool(d['fit']['claimed'] and d['fit']['claim_basis'] in ('gain', 'agreement')) for d in pf)}, "
                 f"after {sum(bool(d['fit']['claimed']) for d in pf)}")
    af = [d for d in absent if d.get("fit") and not d["fit"].get("failed")]
    if af:
        lines.append(f"fitted without corrugation: {len(af)}; claimed after {sum(bool(d['fit']['claimed']) for d in af)} "
                     f"(on the line basis {sum(d['fit']['claim_basis'] == 'evidence' for d in af)})")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="t-", help="case ids or prefixes (t-, h-, v-, w-, x-, y-), comma-separated")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--fit", action="store_true", help="also evaluate the corrugation candidate (20–90 s a case)")
    ap.add_argument("--redo", action="store_true", help="recompute cases already in --out")
    ap.add_argument("--report", action="store_true", help="only print the table from what ran")
    ap.add_argument("--threshold-on", default=None, help="prefixes the threshold was set on: the null split in two")
    a = ap.parse_args(argv)
    if not a.report:
        prefixes = [q.strip() for q in a.only.split(",") if q.strip()]
        if any(not q.startswith(ALLOWED) for q in prefixes):
            ap.error(f"only the tuning and seen sets ({', '.join(ALLOWED)}): {list(seeds.SETS)[-1]}- is held out")
        a.out.mkdir(parents=True, exist_ok=True)
        for case in seeds.select(a.only):
            if not case.id.startswith(ALLOWED):
                continue
            fp = a.out / f"{case.id}.json"
            if fp.is_file() and not a.redo:
                old = json.loads(fp.read_text())
                if not a.fit or "fit" in old:
                    continue
            t0 = time.perf_counter()
            fp.write_text(json.dumps(run_case(case, a.fit), indent=1, default=str))
            print(f"{case.id}: {time.perf_counter() - t0:.0f} s", flush=True)
    print(report(a.out, a.threshold_on))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
