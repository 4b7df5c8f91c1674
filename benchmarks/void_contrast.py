"""The voided sleeper's claim evidence on world 2's tuning cases: the load contrast of the
sleeper/rail transfer (``solvers.diagnosis.causes.hanging_sleeper.load_contrast``).

    python benchmarks/void_contrast.py                      # every tuning case (t-), ~5 s each
    python benchmarks/void_contrast.py --only t-hanging_sleeper,t-none

For every case the diagnosis input is built from the command line the world-2 benchmark gives
``trackvib diagnose`` (``bench_diagnosis_world2.cli_args``, flag set ``survey``), parsed by the
CLI's own parser and readers, and conditioned by the diagnosis (``make_contexts``: its window,
its first-axle time, the reported speed) — the numbers the claim test reads. No fit runs. The
table gives, per case, the unloaded excess over the supported seat and the load contrast of
each passage, their means, and whether the claim test (``HangingSleeper.significant``)
passes; then, for each number, the largest over the cases without a void (the spurious side
the thresholds were set from) and the smallest over those with one.

Only the tuning and seen sets (seeds.SEEN_PREFIXES): the newest held-out set is refused.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.bench_diagnosis_world2 import diagnosis_input  # noqa: E402
from solvers.diagnosis.causes.hanging_sleeper import CAUSE, contrast_evidence, load_contrast  # noqa: E402
from solvers.diagnosis.context import make_contexts  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402


def case_contrast(case_dir: Path) -> dict | None:
    """load_contrast of one case folder, on the input ``trackvib diagnose`` would build."""
    p, per = make_contexts(diagnosis_input(case_dir, "survey"))
    return load_contrast(per, p)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="t-", help="tuning or seen case ids or prefixes, comma-separated")
    a = ap.parse_args(argv)
    if any(not p.strip().startswith(seeds.SEEN_PREFIXES) for p in a.only.split(",") if p.strip()):
        ap.error(f"only the tuning and seen sets ({', '.join(seeds.SEEN_PREFIXES)}): {list(seeds.SETS)[-1]}- is held out")
    cases = seeds.select(a.only)
    print("| case | void | unloaded excess per passage [dB] | mean | load contrast per passage [dB] | mean | claim test |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    for c in cases:
        d = generate.generate_case(c)
        lc = case_contrast(d)
        has = "hanging_sleeper" in c.causes
        if lc is None:
            print(f"| {c.id} | {'yes' if has else 'no'} | – | – | – | – | no channel pair |")
            continue
        ok, why = CAUSE.significant(None, None, {CAUSE.name: contrast_evidence(lc)})
        rows.append((has, lc["unloaded_excess_db"], lc["contrast_db"], ok, c.id))
        print(f"| {c.id} | {'yes' if has else 'no'} | {', '.join(f'{x:+.2f}' for x in lc['unloaded_excess_per_passage_db'])} "
              f"| {lc['unloaded_excess_db']:+.2f} | {', '.join(f'{x:+.2f}' for x in lc['per_passage_db'])} "
              f"| {lc['contrast_db']:+.2f} | {'passes' if ok else 'fails'} |", flush=True)
    for has, what in ((False, "without a void"), (True, "with a void")):
        sel = [r for r in rows if r[0] == has]
        if not sel:
            continue
        pick = min if has else max
        x, c = pick(sel, key=lambda r: r[1]), pick(sel, key=lambda r: r[2])
        print(f"\n{what}: {len(sel)} case(s); {'smallest' if has else 'largest'} unloaded excess {x[1]:+.2f} dB ({x[4]}), "
              f"load contrast {c[2]:+.2f} dB ({c[4]}); {sum(r[3] for r in sel)} pass the claim test")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
