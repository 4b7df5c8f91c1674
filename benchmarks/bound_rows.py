"""Where the round-0 fits land against their search bounds, on world 2's TUNING cases.

    python benchmarks/bound_rows.py --only t- --out /tmp/i10p-runs/bounds        # one JSON per case
    python benchmarks/bound_rows.py --out /tmp/i10p-runs/bounds --report          # the tables

Per case, every cause's round-0 row as the diagnosis computes it (``core._evaluate`` on the
input ``trackvib diagnose`` builds, flag set ``survey``; no other cause in the model), with
its key parameters' search bounds (``Cause.search_bounds``) and the bound rule's verdict
(``core.bound_test``: ``at_search_bound``, ``bound_test``). The rule's change of the round-0
claim is read from the row: a claim it refused says "not claimed (on its … basis it would have
been)". For the sensor corner, also the band-level misfit over a grid of corners per order
(``--corner-scan``), to see whether a corner at its lower bound is a minimum or the search's
edge. Each case is written as soon as it finishes. Tuning cases only.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.claim_repeat import round0  # noqa: E402
from solvers.diagnosis import core  # noqa: E402
from solvers.diagnosis.causes import REGISTRY  # noqa: E402
from solvers.diagnosis.context import misfit  # noqa: E402
from solvers.diagnosis.model import Extension  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402

CORNERS = [60.0, 63.0, 70.0, 80.0, 100.0, 125.0, 150.0, 180.0, 220.0, 270.0, 330.0, 400.0, 500.0, 700.0, 1000.0, 2000.0]


def rows_of(case_dir: Path, causes, corner_scan: bool) -> dict:
    inp, cal, val, base, ev = round0(case_dir)
    rows = []
    for c in causes:
        t0 = time.perf_counter()
        r = core._evaluate(c, cal, val, base, ev, inp.options)
        rows.append({k: v for k, v in r.items() if not k.startswith(("model_", "extension"))} | {"s": time.perf_counter() - t0})
    out = {"rows": rows, "evidence_sensor": ev.get("sensor_bandwidth")}
    if corner_scan:
        out["corner_scan"] = {str(o): [misfit(cal, Extension(sensor_fc=f, sensor_order=o), "spectrum") for f in CORNERS]
                              for o in (1, 2, 3, 4)}
        out["corner_scan_val"] = {str(o): [misfit(val, Extension(sensor_fc=f, sensor_order=o), "spectrum") for f in CORNERS]
                                  for o in (1, 2, 3, 4)}
        out["corner_scan_nominal"] = [misfit(cal, Extension(), "spectrum"), misfit(val, Extension(), "spectrum")]
        out["corners"] = CORNERS
    return out


def report(folder: Path) -> None:
    cases = sorted(folder.glob("t-*.json"))
    print("| case | cause present | cause | key parameter(s) | at bound | effect | gain [%] (min) | claimed round 0 | refused by the bound rule |")
    print("|---|---|---|---|---|---|---|---|---|")
    tally = {}
    for f in cases:
        d = json.loads(f.read_text())
        present = set(d["effects"])
        for r in d["rows"]:
            if r.get("failed"):
                continue
            c = r["cause"]
            hit = r.get("at_search_bound") or {}
            refused = str(r.get("bound_test", "")).startswith("not claimed")
            pres = c in present
            t = tally.setdefault(c, {"present": [0, 0], "absent": [0, 0], "refused": []})
            t["present" if pres else "absent"][0] += 1
            t["present" if pres else "absent"][1] += bool(hit)
            if refused:
                t["refused"].append(f"{d['case']}{' (present)' if pres else ''}")
            if hit or refused or pres:
                par = ", ".join(f"{k}={v:.4g}" for k, v in r["parameters"].items() if isinstance(v, float) and k in (hit or r["parameters"]))
                hb = "; ".join(f"{k} {h['side']} {h['bound']:.4g}" for k, h in hit.items()) or "–"
                print(f"| {d['case']} | {int(pres)} | {c} | {par[:80]} | {hb} | {int(r['effect_significant'])} "
                      f"| {r['gain_pct']:.1f} ({r['min_gain_pct']:.0f}) | {r['claimed']} ({r['claim_basis']}) | {'yes' if refused else ''} |")
    print()
    print("| cause | present: fits at a bound / fits | absent: fits at a bound / fits | claims refused (round 0) |")
    print("|---|---|---|---|")
    for c, t in sorted(tally.items()):
        print(f"| {c} | {t['present'][1]} / {t['present'][0]} | {t['absent'][1]} / {t['absent'][0]} | {', '.join(t['refused']) or 'none'} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="t-", help="tuning case ids or prefixes, comma-separated")
    ap.add_argument("--causes", default=",".join(REGISTRY))
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--report", action="store_true")
    ap.add_argument("--corner-scan", action="store_true", help="also the corner misfit grid (every case)")
    a = ap.parse_args(argv)
    if a.report:
        report(a.out)
        return 0
    if any(not p.strip().startswith("t-") for p in a.only.split(",") if p.strip()):
        ap.error("only tuning cases (t-…): the held-out sets are not for tuning")
    a.out.mkdir(parents=True, exist_ok=True)
    causes = [c.strip() for c in a.causes.split(",") if c.strip()]
    for case in seeds.select(a.only, "t"):
        dst = a.out / f"{case.id}.json"
        if dst.exists():
            continue
        t0 = time.perf_counter()
        case_dir = generate.generate_case(case)
        d = rows_of(case_dir, causes, a.corner_scan or "sensor" in case.id or "none" in case.id)
        d["truth"] = json.loads((case_dir / "truth.json").read_text()).get("parameters", {})
        d.update({"case": case.id, "label": case.label, "effects": list(case.causes),
                  "seconds": time.perf_counter() - t0})
        dst.write_text(json.dumps(d, indent=1, default=str))
        print(f"{case.id}: {d['seconds']:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
