"""The wheel flat's revolution series (causes.wheel_flat.revolution_series) per passage and
channel of world 2's seen cases, against the nominal model (round 0): how long a run of
impulses one wheel revolution apart each record holds. On flats it measures the evidence; on
every other case (controls, joints, voids, corrugation, rattles, loose sensors) its null.

    python benchmarks/flat_series.py --only y-none,z-rail_joint,a-wheel_flat [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.bench_diagnosis_world2 import diagnosis_input  # noqa: E402
from solvers.diagnosis.causes.wheel_flat import revolution_series  # noqa: E402
from solvers.diagnosis.context import Ctx, make_contexts  # noqa: E402
from solvers.diagnosis.model import Extension  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402


def series_of(case_dir: Path) -> list[dict]:
    inp = diagnosis_input(case_dir, "survey")
    _, per = make_contexts(inp)
    out = []
    for ip, (recs, v, tf) in enumerate(per):
        ctx = Ctx(recs, 0, recs[0].fw.pa.n, v, tf, f"passage {ip}")
        for k, r in enumerate(recs):
            s = revolution_series(ctx, Extension(), k)
            out.append(dict(passage=ip, channel=r.fw.pa.location, speed=v, **s))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", required=True, help="seen case ids or prefixes, comma-separated")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    if any(not p.strip().startswith(seeds.SEEN_PREFIXES) for p in a.only.split(",") if p.strip()):
        ap.error(f"--only: only the tuning and seen sets ({', '.join(seeds.SEEN_PREFIXES)})")
    res = {}
    for c in seeds.select(a.only):
        d = generate.case_dir(c)
        if not (d / "truth.json").exists():
            print(f"{c.id}: not generated, skipped", file=sys.stderr)
            continue
        rows = series_of(d)
        res[c.id] = rows
        cells = "  ".join(f"p{r['passage']} {r['channel'][:2]} {r['run']}"
                          + (f" (C {r['circumference_m']:.3f})" if r["circumference_m"] else "") for r in rows)
        print(f"{c.id:26s} {'+'.join(c.causes) or 'none':40s} min run {min(r['run'] for r in rows)} | {cells}", flush=True)
    if a.json:
        a.json.write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
