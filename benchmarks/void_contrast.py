"""The voided sleeper's claim evidence on world 2's tuning cases: the load contrast of the
sleeper/rail transfer (``solvers.diagnosis.causes.hanging_sleeper.load_contrast``).

    python benchmarks/void_contrast.py                      # every tuning case (t-), ~5 s each
    python benchmarks/void_contrast.py --only t-hanging_sleeper,t-none

For every case the diagnosis input is built from the command line the world-2 benchmark gives
``trackvib diagnose`` (``bench_diagnosis_world2.cli_args``, flag set ``survey``), parsed by the
CLI's own parser and readers, and conditioned by the diagnosis (``make_contexts``: its window,
its first-axle time, the reported speed) — the numbers the claim test reads. No fit runs. The
table gives, per case, the contrast of each passage and their mean, and whether the claim rule
(mean >= MIN_LOAD_CONTRAST_DB) passes; then the largest mean over the cases without a void
(the spurious side the threshold was set from) and the smallest over those with one.

Only the tuning set: the held-out sets (h-, v-) are the honest figures and are refused.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from backend import diagnose_cli as dc  # noqa: E402
from backend.cli import build_parser  # noqa: E402
from backend.import_cli import mapping_from_args  # noqa: E402
from benchmarks.bench_diagnosis_world2 import cli_args  # noqa: E402
from solvers.diagnosis.api import _input  # noqa: E402
from solvers.diagnosis.causes.hanging_sleeper import MIN_LOAD_CONTRAST_DB, load_contrast  # noqa: E402
from solvers.diagnosis.context import make_contexts  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402


def case_contrast(case_dir: Path) -> dict | None:
    """load_contrast of one case folder, on the input ``trackvib diagnose`` would build."""
    argv = cli_args(case_dir, Path("/nonexistent-out"), "survey")[1:]
    args = build_parser().parse_args(argv)
    nominal = dc.load_scenario(args.scenario, args.preset)
    mapping = mapping_from_args(args)
    surveys = dc._surveys(args, len(args.files))
    first = args.first_axle or []
    ps = [{"records": dc._read(f, args.unit, mapping), "reported_speed": args.speed[i],
           "first_axle_time": first[i] if first else None, "rail_profile": surveys[i]}
          for i, f in enumerate(args.files)]
    p, per = make_contexts(_input(nominal, ps, dc._options(args)))
    return load_contrast(per, p)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="t-", help="tuning case ids or prefixes, comma-separated")
    a = ap.parse_args(argv)
    cases = seeds.select(a.only, "t")
    if any(not p.strip().startswith("t-") for p in a.only.split(",") if p.strip()):
        ap.error("only tuning cases (t-…): the held-out sets are not for tuning")
    print("| case | void | contrast per passage [dB] | mean [dB] | claim test |")
    print("|---|---|---|---|---|")
    absent, present = [], []
    for c in cases:
        d = generate.generate_case(c)
        lc = case_contrast(d)
        has = "hanging_sleeper" in c.causes
        if lc is None:
            print(f"| {c.id} | {'yes' if has else 'no'} | – | – | no channel pair |")
            continue
        m = lc["contrast_db"]
        (present if has else absent).append((m, c.id))
        print(f"| {c.id} | {'yes' if has else 'no'} | {', '.join(f'{x:+.2f}' for x in lc['per_passage_db'])} "
              f"| {m:+.2f} | {'passes' if m >= MIN_LOAD_CONTRAST_DB else 'fails'} |", flush=True)
    if absent:
        m, cid = max(absent)
        n = sum(x >= MIN_LOAD_CONTRAST_DB for x, _ in absent)
        print(f"\nwithout a void: {len(absent)} case(s), largest mean {m:+.2f} dB ({cid}); "
              f"{n} pass the {MIN_LOAD_CONTRAST_DB:.1f} dB test (spurious)")
    if present:
        m, cid = min(present)
        n = sum(x >= MIN_LOAD_CONTRAST_DB for x, _ in present)
        print(f"with a void: {len(present)} case(s), smallest mean {m:+.2f} dB ({cid}); {n} pass")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
