"""The rail joint's timing basis (:meth:`RailJoint.evidence_claim`) measured case by case, both
passage orders, without a diagnosis run (issue 10, helper i11j):

    python benchmarks/joint_timing.py --only t-none,t-wheel_flat,t-rail_joint --out /tmp/i11j/timing
    python benchmarks/joint_timing.py --out /tmp/i11j/timing --report

Per case and order (A → B): the positions A's impulses place (first_passage_joints), B's test
at them (timing_test: passed, axles), and B's axle count at fixed probe positions outside the
sensor zone (the per-position null where no joint is: -8 … 8 m every 0.7 m). Tuning and seen
sets only (never z-).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.bench_diagnosis_world2 import diagnosis_input  # noqa: E402
from benchmarks.joint_diag import seen_cases  # noqa: E402
from solvers.diagnosis.causes.rail_joint import CAUSE, JOINT_AXLE_SHARE, SENSOR_ZONE_M, passage_zone  # noqa: E402
from solvers.diagnosis.context import make_contexts, split_data  # noqa: E402
from solvers.diagnosis.model import Extension  # noqa: E402

PROBES = [float(x) for x in np.arange(-8.0, 8.01, 0.7) if not SENSOR_ZONE_M[0] <= x <= SENSOR_ZONE_M[1]]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--report", action="store_true")
    a = ap.parse_args(argv)
    if a.report:
        print(report(a.out))
        return 0
    for case, d, truth in seen_cases(ap, a.only, a.out):
        t0 = time.perf_counter()
        inp = diagnosis_input(d, "survey")
        _, per = make_contexts(inp)
        cal, val, _ = split_data(per)
        base = Extension()
        rows = []
        zones = {}
        for C in (cal, val):
            r = C.recs[0]
            need = max(2, math.ceil(JOINT_AXLE_SHARE * len(r.fw.p.axles) - 1e-9))
            zones[id(C)] = passage_zone(C, base, r.fw.p.axles, C.speed, C.t_first, r.fw.pa.sensor_x, need)
        for A, B in ((cal, val), (val, cal)):
            pos, ev = CAUSE.first_passage_joints(A, base)
            t = CAUSE.timing_test(pos, B, base, first_zone=zones[id(A)])
            # the per-position null: probes outside both passages' zones (-1 inside one)
            za, zb = zones[id(A)], zones[id(B)]
            xs = A.recs[0].fw.pa.sensor_x
            probes = [-1 if (za[0] <= xs + x <= za[1] or zb[0] <= xs + x <= zb[1]) else
                      CAUSE.timing_test([xs + x], B, base, first_zone=za)["best"]["axles"] for x in PROBES]
            rows.append({"speeds": [A.speed, B.speed], "first_evidence": {k: ev[k] for k in (
                "best_position_m", "score", "axles_with_impulse_there", "n_axles", "series", "spacing_m", "series_positions_m")},
                "positions": pos, "test": t, "probes": probes})
        both = CAUSE.timing_both(cal, val, base, base)
        out = {"both": {k: both[k] for k in ("passed", "test", "best")},"id": case.id, "causes": list(case.causes), "truth": truth["parameters"].get("rail_joint"),
               "detector": truth["draw"]["detector"], "rows": rows, "seconds": time.perf_counter() - t0}
        (a.out / f"{case.id}.json").write_text(json.dumps(out, indent=1, default=float))
        print(case.id, f"{out['seconds']:.0f} s", flush=True)
    return 0


def report(out: Path) -> str:
    lines = ["| case | joint nearest / L [m] | order | v [m/s] | first passage: position (axles) | tested | second: axles at it (need) | passed | zones first / second [m] | probes: max / ≥ need | both orders |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for f in sorted(out.glob("*.json")):
        d = json.loads(f.read_text())
        t = d["truth"]
        tj = "–" if not t else f"{min(t['joint_positions_m'], key=abs):+.2f} / {t['spacing_m']:.2f}"
        for i, r in enumerate(d["rows"]):
            e, T = r["first_evidence"], r["test"]
            bp = e["best_position_m"]
            fp = "–" if bp is None else f"{bp:+.2f} ({e['axles_with_impulse_there']}/{e['n_axles']})"
            b = T.get("best")
            sec = "–" if not b else f"{b['axles']} at {b['second_m']:+.2f} ({T['need']})"
            pr = [p for p in r["probes"] if p >= 0]
            zf, zs = T.get("first_zone_m"), T.get("zone_m")
            zz = "–" if not zs else f"{zf[0]:+.2f} … {zf[1]:+.2f} / {zs[0]:+.2f} … {zs[1]:+.2f}"
            bo = "" if "both" not in d else ("**pass**" if d["both"]["passed"] else "no") if i == 0 else ""
            lines.append(f"| {d['id']} | {tj} | {'12' if i == 0 else '21'} | {r['speeds'][0]:.1f}→{r['speeds'][1]:.1f} | {fp} "
                         f"| {', '.join(f'{x:+.2f}' for x in T['tested_m']) or '–'} | {sec} | {int(T['passed'])} | {zz} "
                         f"| {max(pr, default=0)} / {sum(p >= T['need'] for p in pr)} of {len(pr)} | {bo} |")
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
