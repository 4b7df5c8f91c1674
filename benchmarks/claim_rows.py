"""Which claim rule decides a candidate, on world 2's tuning cases: the round-0 row of named
causes, fitted and scored as the diagnosis does (``core._evaluate`` on the input
``trackvib diagnose`` builds from the world-2 benchmark's command line, flag set ``survey``).

    python benchmarks/claim_rows.py --only t-corrugation,t-none --causes corrugation
    python benchmarks/claim_rows.py --only t-hanging_sleeper --causes hanging_sleeper

Per case and cause: the validated gain and its threshold, the effect test, the agreement, the
evidence claim (``Cause.evidence_claim``) and the claim basis. Only the first round (no other
cause in the model): the rule's instrument, not the whole diagnosis
(benchmarks/bench_diagnosis_world2.py). Only the tuning and seen sets (seeds.SEEN_PREFIXES): the newest held-out set is refused.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.bench_diagnosis_world2 import diagnosis_input  # noqa: E402
from solvers.diagnosis import core  # noqa: E402
from solvers.diagnosis.context import make_contexts, split_data  # noqa: E402
from solvers.diagnosis.evidence import evidence  # noqa: E402
from solvers.diagnosis.model import Extension  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402


def case_input(case_dir: Path):
    """The DiagnosisInput ``trackvib diagnose`` builds for a case folder (flag set survey)."""
    return diagnosis_input(case_dir, "survey")


def rows_of(case_dir: Path, causes: list[str]) -> list[dict]:
    inp = case_input(case_dir)
    p, per = make_contexts(inp)
    cal, val, _ = split_data(per)
    base = Extension()
    ev, _ = evidence(cal, val, base, per)
    return [core._evaluate(c, cal, val, base, ev, inp.options) for c in causes]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", required=True, help="tuning case ids or prefixes, comma-separated")
    ap.add_argument("--causes", default="corrugation,hanging_sleeper")
    ap.add_argument("--json", type=Path, help="also write the rows here")
    a = ap.parse_args(argv)
    if any(not p.strip().startswith(seeds.SEEN_PREFIXES) for p in a.only.split(",") if p.strip()):
        ap.error(f"only the tuning and seen sets ({', '.join(seeds.SEEN_PREFIXES)}): {list(seeds.SETS)[-1]}- is held out")
    causes = [c.strip() for c in a.causes.split(",") if c.strip()]
    out = []
    print("| case | cause | key parameter | gain [%] | min | effect test | agreement | evidence claim | claimed (basis) | s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for case in seeds.select(a.only):
        t0 = time.perf_counter()
        rows = rows_of(generate.generate_case(case), causes)
        for r in rows:
            ec = r.get("evidence_claim") or {}
            key = {k: v for k, v in r["parameters"].items() if k in ("wavelength_m", "gap_m", "length_m", "speed_factor",
                                                                   "ballast_stiffness_factor", "damping_factor")}
            g = r["gain_pct"]
            print(f"| {case.id} | {r['cause']} | {', '.join(f'{k}={v:.4g}' for k, v in key.items())} "
                  f"| {'–' if g is None else f'{g:.1f}'} | {r['min_gain_pct']:.0f} "
                  f"| {'pass' if r['effect_significant'] else 'FAIL'}: {r['effect_test'][:90]} "
                  f"| {r['agreement']}: {str(r.get('agreement_reason', ''))[:80]} "
                  f"| {('pass' if ec.get('passed') else 'fail') + ': ' + ec.get('test', '') if ec else '–'} "
                  f"| {r['claimed']} ({r['claim_basis']}){' BOUND' if r.get('at_search_bound') else ''} | {time.perf_counter() - t0:.0f} |", flush=True)
            out.append({"case": case.id, "label": case.label, **{k: v for k, v in r.items() if not k.startswith(("model_", "extension"))}})
    if a.json:
        a.json.write_text(json.dumps(out, indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
