"""Round 0 of the stiffness and damping candidates alone on world 2's TUNING cases (issue 10).

    python benchmarks/bench_factor_causes.py --only t-none-0,t-layer_damping-1 --runs /tmp/my-runs
    python benchmarks/bench_factor_causes.py --report /tmp/before-runs /tmp/after-runs

Each case runs the user's command line (bench_diagnosis_world2.cli_args, flags ``survey``) with
``--option max_causes=1 --option causes=foundation_stiffness,layer_damping``: the two factor
causes fitted on the nominal model and validated on the other passage, in 1–6 min instead of the
whole catalogue's 5–15 on a loaded machine. The report gives per case the fitted factors, their
validated gains and claims, and the unsprung-mass factors (model_calibration/model_validation),
against the truth (tuning cases only: ``t-`` is asserted).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_diagnosis_world2 import _command, cli_args  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402

CAUSES = ("foundation_stiffness", "layer_damping")
PARAM = {"foundation_stiffness": "ballast_stiffness_factor", "layer_damping": "damping_factor"}


def run(ids, runs: Path, timeout: float):
    for cid in ids:
        if not cid.startswith("t-"):
            raise SystemExit(f"{cid}: tuning cases (t-) only")
        (case,) = [c for c in seeds.select(cid, "t") if c.id == cid]
        d = generate.generate_case(case)
        out = runs / cid
        args = cli_args(d, out, "survey") + ["--option", "max_causes=1", "--option", "causes=" + ",".join(CAUSES)]
        env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
        t0 = time.perf_counter()
        p = subprocess.run(_command(args), capture_output=True, text=True, env=env, cwd=ROOT, timeout=timeout)
        print(f"{cid}: exit {p.returncode}, {time.perf_counter() - t0:.0f} s", flush=True)


def _truth(cid):
    (case,) = [c for c in seeds.select(cid, "t") if c.id == cid]
    t = json.loads((generate.case_dir(case) / "truth.json").read_text())
    return t


def _cell(runs: Path, cid: str):
    f = runs / cid / "result.json"
    if not f.is_file():
        return None
    info = json.loads(f.read_text()).get("info", {})
    by = {r["cause"]: r for r in info.get("findings", [])}
    cells = []
    for c in CAUSES:
        r = by.get(c)
        if r is None:
            cells.append("–")
            continue
        x = r["parameters"].get(PARAM[c])
        cells.append(f"{x:.3g} ({r['gain_pct']:.1f}{', claimed' if r['claimed'] else ''})")
    u = [by.get(c, {}).get(k, {}).get("unsprung_factor") for c in CAUSES[:1] for k in ("model_calibration", "model_validation")]
    cells.append(" / ".join("–" if v is None else f"{v:.3g}" for v in u))
    return cells


def report(dirs):
    ids = sorted({p.name for d in dirs for p in Path(d).glob("t-*") if (p / "result.json").is_file()})
    head = "| case | truth | consists | " + " | ".join(f"{Path(d).name}: stiffness | damping | u (stiffness fit, cal / val)" for d in dirs) + " |"
    print(head)
    print("|" + "---|" * (3 + 3 * len(dirs)))
    for cid in ids:
        t = _truth(cid)
        tr = ", ".join(f"{k} {list(v.values())[0]:.3g}" for k, v in t["parameters"].items()) or t["label"]
        row = [cid, tr, "/".join(t["draw"]["consists"])]
        for d in dirs:
            row += _cell(Path(d), cid) or ["not run"] * 3
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="comma-separated tuning case ids")
    ap.add_argument("--runs", type=Path, help="output folder of this code's runs")
    ap.add_argument("--timeout", type=float, default=1500.0)
    ap.add_argument("--report", nargs="+", help="run folders to tabulate side by side")
    a = ap.parse_args()
    if a.report:
        report(a.report)
    elif a.only and a.runs:
        run(a.only.split(","), a.runs, a.timeout)
    else:
        ap.error("give --only IDS --runs DIR, or --report DIR [DIR...]")
