"""The first-axle time without a wheel detector (issue 10 item 2, helper i13j): per case and
passage, the time ``make_contexts`` gives (the detector's where there is one, else the
alignment of the record on the model, ``context._align_first_axle`` and its envelope
refinement) against truth.json's true first-axle time, and that error as a track position
(× the true speed: every position the diagnosis maps through the axle times moves by it).

    python benchmarks/first_axle_alignment.py --only a-,z- [--out /tmp/i13j/align.json]

Tuning and seen sets only: the newest held-out set (the last of seeds.SETS) is refused.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.claim_repeat import diagnosis_input  # noqa: E402
from benchmarks.joint_survey import seen_cases  # noqa: E402
from solvers.diagnosis.context import make_contexts  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", required=True)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    rows = []
    for case, d, truth in seen_cases(ap, a.only, Path("/tmp") if a.out is None else a.out.parent):
        inp = diagnosis_input(d, "survey")
        _, per = make_contexts(inp)
        for i, ((recs, v, t_first), tp) in enumerate(zip(per, truth["passages"])):
            err = float(t_first - tp["true_first_axle_time_s"])
            rows.append({"id": case.id, "passage": i, "detector": bool(recs[0].t_known), "speed": tp["true_speed_m_s"],
                         "err_s": err, "err_m": err * tp["true_speed_m_s"]})
            print(f"{case.id:28s} p{i} detector={'y' if recs[0].t_known else 'n'} v={tp['true_speed_m_s']:5.1f} "
                  f"error {err * 1e3:+7.1f} ms {err * tp['true_speed_m_s']:+6.2f} m", flush=True)
    for lab, det in (("with a detector", True), ("without", False)):
        e = np.array([abs(r["err_m"]) for r in rows if r["detector"] is det])
        if e.size:
            print(f"{lab}: {e.size} passages, |error| median {np.median(e):.2f} m, 90 % {np.quantile(e, 0.9):.2f} m, "
                  f"max {e.max():.2f} m, beyond 0.3 m: {int((e > 0.3).sum())}")
    if a.out:
        a.out.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
