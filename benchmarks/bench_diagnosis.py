"""Diagnosis benchmark: detection rate per cause over many random seeds, parameter errors,
validated gains and time (issue 6).

Run: ``cd /work/main && PYTHONPATH=. python benchmarks/bench_diagnosis.py [n_seeds] [causes...]``
Each case draws hidden parameters from the ranges of tests/diagnosis/test_diagnosis.py with its
own seed, simulates two passages (18 and 24 m/s) in the truth world and diagnoses them.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "diagnosis"))
sys.path.insert(0, str(ROOT))

import truth_world as tw  # noqa: E402
from test_diagnosis import TOL, _truth_params, _within, draw  # noqa: E402

from solvers.diagnosis import CAUSES, diagnose  # noqa: E402


def main(n_seeds: int = 5, causes=None):
    causes = list(causes or (list(CAUSES) + ["none"]))
    print(f"{'cause':22s} {'detected':>9s} {'params ok':>9s} {'gain %':>14s} {'t_sim s':>8s} {'t_diag s':>8s}  parameter errors")
    for cause in causes:
        hits = ok = 0
        gains, tsim, tdiag, errs, misses, zs = [], [], [], [], [], []
        for seed in range(n_seeds):
            rng = np.random.default_rng([7000 + seed, (CAUSES + ("none",)).index(cause)])
            hidden = draw(cause, rng)
            t = time.perf_counter()
            scn, ps = tw.make_passages(hidden, seed=100 + seed)
            tsim.append(time.perf_counter() - t)
            t = time.perf_counter()
            res = diagnose(scn, ps, options={"max_causes": 1})
            tdiag.append(time.perf_counter() - t)
            top = res.info["top_cause"]
            if top != cause:
                misses.append((seed, _truth_params(cause, hidden) if cause != "none" else {}, top))
            if top == cause:
                hits += 1
                if cause != "none":
                    row = res.info["accepted"][0]
                    gains.append(row["gain_pct"])
                    truth = _truth_params(cause, hidden)
                    good = all(_within(row["parameters"][k], truth[k], tl) for k, tl in TOL[cause].items())
                    ok += good
                    errs.append({k: round(row["parameters"][k] / truth[k] - 1, 3) if truth[k] else row["parameters"][k] for k in TOL[cause]})
                    # coverage of the statistical 1-σ: z = (estimate − truth) / σ
                    u = row.get("uncertainty_statistical", {})
                    zs.append({k: round((row["parameters"][k] - truth[k]) / u[k], 1) for k in TOL[cause] if u.get(k)})
        g = f"{np.mean(gains):5.1f} ± {np.std(gains):4.1f}" if gains else "     -"
        print(f"{cause:22s} {hits:4d}/{n_seeds:<4d} {ok:4d}/{max(hits, 1):<4d} {g:>14s} {np.mean(tsim):8.1f} {np.mean(tdiag):8.1f}  {errs}", flush=True)
        if zs:
            print(f"{'':22s} z = (estimate - truth) / sigma_statistical: {zs}", flush=True)
        for seed, truth, top in misses:
            print(f"{'':22s} missed seed {seed}: hidden {truth}, top cause {top}", flush=True)


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    main(n, sys.argv[2:] or None)
