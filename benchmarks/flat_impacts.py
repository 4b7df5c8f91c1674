"""A wheel flat's impacts in world 2's records, against what the diagnosis's impulse detector sees.

Per seen flat case, passage and channel: the true impacts (from the case's truth: the flat's
axle, length and phase, each passage's true speed, run-in, first-axle time and wheel radius),
the wheel's distance from the sensor at each, the residual's high-passed 4 ms excess over the
nominal model's expectation there (``context.impulses``, the detector of every impact cause)
and whether the detector found it; the detections that are no true impact. Only the tuning and
seen sets (seeds.SEEN_PREFIXES).

    python benchmarks/flat_impacts.py --only a-wheel_flat,z-wheel_flat-0 [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.bench_diagnosis_world2 import diagnosis_input  # noqa: E402
from solvers.diagnosis.context import IMPULSE_DB, Ctx, impulses, make_contexts  # noqa: E402
from solvers.diagnosis.model import Extension  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402

#: Reach of the listing [m]: true impacts with the flat wheel within this of the sensor.
REACH_M = 6.0
#: A detection within this of a true impact's time counts as finding it [s] (as the flat's
#: effect test, wheel_flat._flat_impulse_match).
MATCH_S = 0.008


def true_impacts(truth: dict, ip: int):
    """[(file time [s], wheel position at impact [m from the sensor])] of passage ``ip``."""
    fl = truth["draw"]["effects"]["flat"]
    pa = truth["passages"][ip]
    v, run_in, R = pa["true_speed"], pa["run_in_m"], pa["wheel_radius"]
    ak = pa["axle_positions"][fl["axle"]]
    C = 2 * math.pi * R
    out = []
    for n in range(0, 400):
        s = fl["phase_m"] + n * C + 0.5 * fl["length_m"]      # travel at mid-flat
        X = s - run_in - ak
        t = pa["true_first_axle_time_s"] + (s - run_in) / v
        if abs(X) <= REACH_M:
            out.append((t, X))
    return out


def measure(case_dir: Path) -> dict:
    truth = json.loads((case_dir / "truth.json").read_text())
    inp = diagnosis_input(case_dir, "survey")
    _, per = make_contexts(inp)
    rows = []
    for ip, (recs, v, tf) in enumerate(per):
        imp = true_impacts(truth, ip)
        for ir, r in enumerate(recs):
            order = [ir] + [j for j in range(len(recs)) if j != ir]
            ctx = Ctx([recs[j] for j in order], 0, r.fw.pa.n, v, tf, f"p{ip}")
            ti, hi, env, thr = impulses(ctx, Extension())
            t0, fs = r.fw.pa.t0, r.fs
            ti = ti + t0
            exc = 20 * np.log10(np.maximum(env, 1e-30) / np.maximum(thr, 1e-30)) + IMPULSE_DB
            found = []
            for (t, X) in imp:
                i = int(round((t - t0) * fs))
                w = slice(max(i - int(MATCH_S * fs), 0), max(i + int(MATCH_S * fs) + 1, 0))
                e = float(np.max(exc[w])) if 0 <= i < exc.size else None
                hit = bool(ti.size and np.min(np.abs(ti - t)) < MATCH_S)
                found.append(dict(t=round(t, 4), x_m=round(X, 2), excess_db=None if e is None else round(e, 1), detected=hit))
            other = [float(x) for x in ti if not any(abs(x - t) < MATCH_S for t, _ in imp)]
            rows.append(dict(passage=ip, channel=r.fw.pa.location, speed=v, t_first=tf,
                             t_first_true=truth["passages"][ip]["true_first_axle_time_s"],
                             impacts=found, n_detected=int(ti.size), other_detections=len(other)))
    fl = truth["draw"]["effects"]["flat"]
    return dict(case=truth["id"], band=truth["spec"]["band"], survey=truth["spec"]["survey"],
                axle=fl["axle"], length_m=fl["length_m"], rows=rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", required=True, help="seen flat case ids or prefixes, comma-separated")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    if any(not p.strip().startswith(seeds.SEEN_PREFIXES) for p in a.only.split(",") if p.strip()):
        ap.error(f"--only: only the tuning and seen sets ({', '.join(seeds.SEEN_PREFIXES)})")
    cases = seeds.select(a.only)
    if not cases:
        print("error: --only: no seen case matches", file=sys.stderr)
        return 2
    out = []
    for c in cases:
        d = generate.case_dir(c)
        if not (d / "truth.json").exists():
            print(f"{c.id}: not generated, skipped", file=sys.stderr)
            continue
        m = measure(d)
        out.append(m)
        for r in m["rows"]:
            imp = "  ".join(f"{i['x_m']:+.2f}m:{i['excess_db']}dB{'*' if i['detected'] else ''}" for i in r["impacts"])
            print(f"{m['case']:18s} {m['band']:4s} axle {m['axle']} L {m['length_m'] * 1e3:.1f} mm  p{r['passage']} "
                  f"{r['channel']:7s} v {r['speed']:5.2f}  t1 {r['t_first']:.3f}/{r['t_first_true']:.3f}  "
                  f"det {r['n_detected']:2d} other {r['other_detections']:2d} | {imp}", flush=True)
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
