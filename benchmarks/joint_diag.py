"""Why the rail joint is (not) found, case by case (issue 10, helper i11j): the impulses of each
passage against the true joints, the first-axle time against the truth, the evidence's
positions and series, and (``--fit``) round 0's rail-joint fit on each passage and the claim.

    python benchmarks/joint_diag.py --only t-rail_joint,h-rail_joint --out /tmp/i11j/diag [--fit]

Tuning and seen sets only (t-, h-, v-, w-, x-, y-): it reads truth.json.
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
from solvers.diagnosis.causes import get  # noqa: E402
from solvers.diagnosis.context import impulses  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402

MATCH_S = 0.006


def passage_rows(ctx, truth_p, joints):
    """Per impulse: the nearest true (axle, joint) impact time (true speed, first-axle time and
    axle offsets) and the miss [s]."""
    r = ctx.recs[0]
    pa = r.fw.pa
    ti = np.asarray(impulses(ctx, core.Extension())[0]) + pa.t0
    v, t1 = truth_p["true_speed_m_s"], truth_p["true_first_axle_time_s"]
    ax = np.asarray(truth_p["axle_positions"])
    J = np.asarray(joints)
    tp = t1 + (ax[None, :] + (J[:, None] - pa.sensor_x)) / v       # (joint, axle)
    inrec = (tp >= pa.t0) & (tp <= pa.t0 + pa.n / pa.fs)
    hits = []
    for t in ti:
        dd = np.abs(tp - t)
        j, k = np.unravel_index(np.argmin(dd), dd.shape)
        hits.append((float(t), int(j), int(k), float(t - tp[j, k])))
    return {"v_reported": float(ctx.speed), "v_true": v, "t_first_est": float(ctx.t_first), "t_first_true": t1,
            "t_first_err_s": float(ctx.t_first - t1), "shift_m": float(v * (ctx.t_first - t1)),
            "n_impulses": len(ti), "n_matched": sum(abs(h[3]) < MATCH_S for h in hits),
            "joints_in_record": [float(J[j]) for j in range(J.size) if inrec[j].any()],
            "matched_per_joint": {str(round(float(J[j]), 2)): sum(1 for h in hits if h[1] == j and abs(h[3]) < MATCH_S) for j in range(J.size)},
            "hits": hits,
            "axles_nominal": list(map(float, r.fw.p.axles)), "axles_true": list(map(float, ax))}


def seen_cases(ap, only: str, out: Path):
    """(case, its folder, its truth) for the generated cases ``only`` selects (ids or prefixes;
    cases not generated yet are skipped), ``out`` made: never the newest held-out set (the last
    of seeds.SETS: run only by the lead, on the code to be reported); asking for it is a usage
    error."""
    newest = list(seeds.SETS)[-1] + "-"
    if any(p.strip().startswith(newest) for p in only.split(",")):
        ap.error(f"not the held-out {newest} set")
    out.mkdir(parents=True, exist_ok=True)
    for case in seeds.select(only):
        if case.id.startswith(newest):
            continue
        d = generate.case_dir(case)
        if (d / "truth.json").is_file():
            yield case, d, json.loads((d / "truth.json").read_text())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--fit", action="store_true")
    a = ap.parse_args(argv)
    for case, d, truth in seen_cases(ap, a.only, a.out):
        t0 = time.perf_counter()
        tj = truth["parameters"].get("rail_joint", {})
        joints = tj.get("joint_positions_m", [])
        inp, cal, val, base, ev = round0(d)
        evv = core._validation_evidence(cal, val, base)
        out = {"id": case.id, "causes": list(case.causes), "truth": tj, "detector": truth["draw"]["detector"],
               "survey": case.survey, "evidence": [ev["rail_joint"], evv["rail_joint"]]}
        if joints:
            out["passages"] = [passage_rows(c, tp, joints) for c, tp in zip((cal, val), truth["passages"])]
        if a.fit:
            opt = inp.options.model_copy(update={"agreement_all_causes": True})
            fits = []
            orig = core.fit_cause

            def capture(cause, ctx, b, e, _orig=orig):
                f = _orig(cause, ctx, b, e)
                fits.append(f)
                return f
            core.fit_cause = capture
            try:
                row = core._evaluate("rail_joint", cal, val, base, ev, opt)
            finally:
                core.fit_cause = orig
            if len(fits) < 2:   # the diagnosis did not fit the validation data: fit it here
                bv = get("rail_joint").nuisance_base(val, core.Extension())
                fb = orig("rail_joint", val, bv, evv)
                fits.append(fb)
                row["agreement"], row["agreement_reason"] = get("rail_joint").agree(fits[0], fb)
                row["validation_fit_significant"] = get("rail_joint").significant(fb, opt, evv)[0]
            out["fit"] = {"parameters": [f.parameters for f in fits], **{k: row.get(k) for k in (
                "gain_pct", "other_gain_pct", "calibration_gain_pct", "min_gain_pct", "effect_significant",
                "effect_test", "validation_fit_significant", "agreement", "agreement_reason", "claimed", "claim_basis")}}
        out["seconds"] = time.perf_counter() - t0
        (a.out / f"{case.id}.json").write_text(json.dumps(out, indent=1, default=float))
        print(case.id, f"{out['seconds']:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
