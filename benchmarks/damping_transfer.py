"""The layer damping's transfer fit and claim basis measured case by case on world 2, round 0
(the nominal model), without a diagnosis run (issue 10; docs/diagnosis_world2.md "Layer damping
on the sleeper/rail transfer"):

    python benchmarks/damping_transfer.py --only t-            # the tuning set (thresholds set here)
    python benchmarks/damping_transfer.py --only x-,y-         # seen sets (a check)

Per case: the stiffness-only factor and the (stiffness, damping) factors fitted on the
calibration passage's sleeper/rail transfer (:func:`layer_damping.transfer_fit`), and the
validation passage's transfer gain of the second over the first (the claim basis,
:meth:`LayerDamping.evidence_claim`). Prints a markdown table. Never a held-out set it has not
been run on (the lead's rule: the newest set in seeds.SETS is run only by the lead).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from claim_repeat import round0  # noqa: E402
from solvers.diagnosis.causes import layer_damping as ld  # noqa: E402
from solvers.diagnosis.model import Extension  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402


def row(case) -> dict:
    d = generate.generate_case(case)
    eff = seeds.draw(case)["effects"]
    t0 = time.process_time()
    _, cal, val, _, _ = round0(d)
    b = Extension()
    tf, Jv = ld.transfer_fit(cal, b), ld.transfer_objective(val, b)
    out = {"id": case.id, "label": case.label, "damping": eff.get("damping_factor", 1.0),
           "ballast": eff.get("ballast_factor", 1.0)}
    if tf is None or Jv is None:
        return {**out, "none": True}
    ks, k2, d2 = tf["stiffness_only"], tf["stiffness_factor"], tf["damping_factor"]
    before, after = Jv((ks, 1.0)), Jv((k2, d2))
    g = 100 * (1 - after / before) if before > 0 else 0.0
    passed = g >= ld.DAMPING_TRANSFER_GAIN_PCT and abs(math.log(d2)) > math.log(ld.CAUSE.effect)
    return {**out, "ks": ks, "k2": k2, "d2": d2, "gain": g, "passed": passed, "cpu_s": time.process_time() - t0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", required=True, help="case ids or prefixes, comma-separated (e.g. t-,y-layer_damping)")
    a = ap.parse_args(argv)
    if any(not q.strip().startswith(seeds.SEEN_PREFIXES) for q in a.only.split(",") if q.strip()):
        ap.error(f"only the tuning and seen sets ({', '.join(seeds.SEEN_PREFIXES)}): {list(seeds.SETS)[-1]}- is held out")
    print("| case | truth | true damping | true ballast | stiffness alone | stiffness, damping | validated gain | passes |")
    print("|---|---|---|---|---|---|---|---|")
    for c in seeds.select(a.only):
        r = row(c)
        if r.get("none"):
            print(f"| {r['id']} | {r['label']} | {r['damping']:.3g} | {r['ballast']:.3g} | – | – | – | no channel pair |", flush=True)
            continue
        print(f"| {r['id']} | {r['label']} | {r['damping']:.3g} | {r['ballast']:.3g} | {r['ks']:.3g} | "
              f"{r['k2']:.3g}, {r['d2']:.3g} | {r['gain']:.1f} % | {'yes' if r['passed'] else ''} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
