"""Jointed track in the trolley survey (issue 10, helper i13j): per case, each passage's
survey series (:func:`solvers.diagnosis.causes.rail_joint.survey_series`: the best lattice of
dips x0 + jL and its mean depth in σ of the survey's second difference), the both-passage test
(:func:`solvers.diagnosis.causes.rail_joint.survey_both`) and the truth. No diagnosis is run;
only the survey files are read, as ``trackvib diagnose`` reads them (flag set ``survey``).

    python benchmarks/joint_survey.py --only t-,h-,v- --out /tmp/i13j/survey
    python benchmarks/joint_survey.py --out /tmp/i13j/survey --report

Tuning and seen sets only: the newest held-out set (the last of seeds.SETS) is refused.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.claim_repeat import diagnosis_input  # noqa: E402
from solvers.diagnosis.causes import rail_joint as rj  # noqa: E402
from solvers.diagnosis.context import _smooth_profile  # noqa: E402
from benchmarks.joint_diag import seen_cases  # noqa: E402,F401  (first_axle_alignment imports it from here)


def case_row(case, d, truth) -> dict | None:
    inp = diagnosis_input(d, "survey")
    sx = inp.nominal.sensors[0].x
    per = []
    for mp in inp.passages:
        if mp.rail_profile is None:
            return None
        px, pz = _smooth_profile(mp.rail_profile)
        per.append(rj.survey_series(px, pz, sx))
    both = rj.survey_both(per[0], per[1])
    tj = truth["parameters"].get("rail_joint", {})
    rel = lambda s: {**s, "position_m": None if s["position_m"] is None else s["position_m"] - sx}  # noqa: E731
    return {"id": case.id, "causes": list(case.causes), "joint": bool(tj), "truth": {k: tj.get(k) for k in ("spacing_m", "position_m", "depth_m", "half_length_m")},
            "passages": [rel(s) for s in per], "both": both}


def report(out: Path) -> None:
    rows = [json.loads(p.read_text()) for p in sorted(out.glob("*.json"))]
    print("| case | truth L [m], x [m] | passage 1: depth [σ], L, x | passage 2 | both |")
    print("|---|---|---|---|---|")
    for r in rows:
        t = r["truth"]
        tt = f"{t['spacing_m']:.2f}, {t['position_m']:+.2f}" if r["joint"] else "–"
        ps = [f"{s['depth_sigma']:.2f}, {s['spacing_m']:.2f}, {s['position_m']:+.2f}" for s in r["passages"]]
        print(f"| {r['id']} | {tt} | {ps[0]} | {ps[1]} | {'**yes**' if r['both']['passed'] else 'no'} |")
    for lab, sel in (("with a joint", lambda r: r["joint"]), ("without", lambda r: not r["joint"])):
        rs = [r for r in rows if sel(r)]
        if rs:
            dmax = max(min(s["depth_sigma"] for s in r["passages"]) for r in rs)
            dmin = min(min(s["depth_sigma"] for s in r["passages"]) for r in rs)
            print(f"{lab}: {sum(r['both']['passed'] for r in rs)} of {len(rs)} passed; "
                  f"the lower passage's depth {dmin:.2f} … {dmax:.2f} σ")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--report", action="store_true")
    a = ap.parse_args(argv)
    if a.report:
        report(a.out)
        return 0
    if not a.only:
        ap.error("--only is needed (or --report)")
    for case, d, truth in seen_cases(ap, a.only, a.out):
        r = case_row(case, d, truth)
        if r is None:
            continue
        (a.out / f"{case.id}.json").write_text(json.dumps(r, indent=1, default=float))
        print(case.id, f"{r['passages'][0]['depth_sigma']:.2f} / {r['passages'][1]['depth_sigma']:.2f} σ",
              "passed" if r["both"]["passed"] else "", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
