"""Spurious gain of every candidate on data without its cause (issue 10 item 3): the claim rule's data.

    python benchmarks/calibrate_claims.py --run --only t- --jobs 2     # round 0 of every tuning case
    python benchmarks/calibrate_claims.py                              # the tables from what ran

A claim must rest on more than a misfit that any flexible extension can lower. What a candidate
gains on data that does not hold its cause is measured here, on world 2's TUNING cases only
(``t-``; the held-out ``h-`` cases are never read by this script unless asked with ``--only h-``,
and then only to report): every case runs the diagnosis' first round only (``--option
max_causes=1``: all candidates fitted on the nominal model, validated on the other passage),
exactly as the user's command line does (:func:`bench_diagnosis_world2.cli_args`, flags
``survey``). Each case's round-0 rows are stored as soon as it finishes
(``~/.cache/trackvib/world2/runs/calib/<id>.json``), so an interrupted run loses nothing.

The report gives, per candidate cause: its validated gain, other-view gain and effect test on
every case where the cause is ABSENT (controls, other causes, outside-catalogue effects) and
where it is PRESENT; the largest spurious gain among the cases whose effect test passed (what a
claim threshold must exceed) and how many present cases clear it.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_diagnosis_world2 import _command, cli_args, code_version  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402

FIELDS = ("cause", "gain_pct", "other_gain_pct", "combined_gain_pct", "calibration_gain_pct",
          "effect_significant", "effect_test", "claimed", "failed", "failure", "parameters",
          "min_gain_pct", "other_view_used", "claim_basis", "agreement", "agreement_reason",
          "validation_fit_parameters", "validation_fit_significant", "agreement_seconds")

#: Output folder's name under <cache>/runs/ (``--out`` or TRACKVIB_CALIB_OUT): a helper's run
#: must not overwrite the lead's (default "calib").
_OUT = {"name": os.environ.get("TRACKVIB_CALIB_OUT", "calib")}


def runs_dir() -> Path:
    return generate.cache_root() / "runs" / _OUT["name"]


def run_case(case: seeds.Case, timeout: float) -> dict:
    d = generate.generate_case(case)
    out = runs_dir() / case.id
    # every cause's second fit, also those that may not be claimed on agreement (the table of
    # --agreement reads whether their spurious fits agree)
    args = cli_args(d, out, "survey") + ["--option", "max_causes=1", "--option", "agreement_all_causes=true"]
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    t0 = time.perf_counter()
    row = {"id": case.id, "label": case.label, "causes": list(case.causes), "band": case.band,
           "survey": case.survey, "code": code_version()}
    try:
        p = subprocess.run(_command(args), capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)
        row["exit"] = p.returncode
        row["stderr"] = p.stderr.strip().splitlines()[-3:]
        if p.returncode == 0 and (out / "result.json").is_file():
            info = json.loads((out / "result.json").read_text()).get("info", {})
            rounds = info.get("rounds") or [[]]
            row["rows"] = [{k: r.get(k) for k in FIELDS} for r in rounds[0]]
            row["verdict"] = info.get("verdict")
            row["verdict_reasons"] = info.get("verdict_reasons")
            row["timing"] = info.get("timing")
    except subprocess.TimeoutExpired:
        row["exit"] = None
        row["stderr"] = [f"timeout after {timeout:.0f} s"]
    row["seconds"] = time.perf_counter() - t0
    runs_dir().mkdir(parents=True, exist_ok=True)
    (runs_dir() / f"{case.id}.json").write_text(json.dumps(row, indent=1))
    print(f"{case.id}: exit {row['exit']} in {row['seconds']:.0f} s", flush=True)
    return row


def load(prefix: str) -> list[dict]:
    rows = []
    for f in sorted(runs_dir().glob(f"{prefix}*.json")):
        r = json.loads(f.read_text())
        if r.get("rows"):
            rows.append(r)
    return rows


def report(rows: list[dict]) -> str:
    lines = [f"{len(rows)} case(s): " + ", ".join(r["id"] for r in rows), ""]
    for c in seeds.CATALOGUE:
        absent, present = [], []
        for r in rows:
            x = next((y for y in r["rows"] if y["cause"] == c), None)
            if x is None or x.get("failed"):
                continue
            (present if c in r["causes"] else absent).append((r["id"], x))
        sig_abs = [x["gain_pct"] for _, x in absent if x["effect_significant"]]
        worst = max(sig_abs) if sig_abs else None
        lines.append(f"## {c}: spurious (absent, effect test passed) max gain "
                     f"{'–' if worst is None else f'{worst:.1f} %'} over {len(sig_abs)} of {len(absent)}")
        for lab, grp in (("absent", absent), ("PRESENT", present)):
            for cid, x in sorted(grp, key=lambda t: -(t[1]["gain_pct"] or -1e9)):
                lines.append(f"  {lab:7s} {cid:28s} gain {x['gain_pct']:7.1f}  other {x['other_gain_pct']:7.1f}  "
                             f"cal {x['calibration_gain_pct']:7.1f}  sig {int(bool(x['effect_significant']))}  "
                             f"claimed {int(bool(x['claimed']))}")
        lines.append("")
    return "\n".join(lines)


def markdown(rows: list[dict]) -> str:
    """One row per candidate: the largest spurious validated gain (absent, effect test passed),
    spurious claims, and the gain where the cause is present; the current threshold."""
    from solvers.diagnosis_schema import MIN_GAIN_PCT
    out = [f"Round 0 of {len(rows)} tuning case(s): {', '.join(r['id'] for r in rows)}.", "",
           "| candidate | threshold [%] | largest spurious gain [%] (absent, effect test passed) | spurious claims | gain where present [%] (claimed?) | fitted parameter where absent |",
           "|---|---|---|---|---|---|"]
    for c in seeds.CATALOGUE:
        absent, present = [], []
        for r in rows:
            x = next((y for y in r["rows"] if y["cause"] == c and not y.get("failed")), None)
            if x is not None:
                (present if c in r["causes"] else absent).append(x)
        sig = [x["gain_pct"] for x in absent if x["effect_significant"]]
        key = {"foundation_stiffness": "ballast_stiffness_factor", "layer_damping": "damping_factor",
               "sensor_bandwidth": "corner_frequency_hz", "unmodelled_resonance": "frequency_hz",
               "speed_error": "speed_factor", "hanging_sleeper": "gap_m", "corrugation": "wavelength_m",
               "wheel_flat": "length_m", "rail_joint": "depth_m"}[c]
        pars = ", ".join(f"{x['parameters'].get(key, float('nan')):.3g}" for x in absent)
        worst = f"{max(sig):.1f} over {len(sig)} of {len(absent)}" if sig else f"– (0 of {len(absent)})"
        pres = ", ".join("{:.1f} ({})".format(x["gain_pct"], "claimed" if x["claimed"] else "not claimed") for x in present) or "–"
        n_false = sum(bool(x["claimed"]) for x in absent)
        out.append(f"| {c} | {MIN_GAIN_PCT[c]:g} | {worst} | {n_false} | {pres} | {key} = {pars} |")
    return "\n".join(out)


def agreement_table(rows: list[dict]) -> str:
    """Per candidate: how often its two independent fits agree where the cause is ABSENT (the
    spurious agreement rate, among the rows where agreement was tested: effect test passed,
    validated gain positive but below the threshold) and where it is PRESENT; each tested row
    with both fits' key parameter, and the claims on either basis."""
    from solvers.diagnosis.causes import REGISTRY
    from solvers.diagnosis.core import AGREEMENT_MIN_GAIN_FRACTION
    out = [f"Round 0 of {len(rows)} tuning case(s): {', '.join(r['id'] for r in rows)}.", ""]
    # "agree" counts the rows whose two fits agree and both pass the effect test: what the
    # agreement basis would claim if the cause allowed it (Cause.agreement_claims)
    summ = ["| candidate | agreement may claim | absent: tested / agree (both significant) / claimed on agreement (current rule) / claimed on gain "
            "| present: tested / agree (both significant) / claimed on agreement (current rule) / claimed on gain |", "|---|---|---|---|---|"]
    for c in seeds.CATALOGUE:
        cnt = {"absent": [0, 0, 0, 0], "PRESENT": [0, 0, 0, 0]}
        lines = []
        for r in rows:
            x = next((y for y in r["rows"] if y["cause"] == c and not y.get("failed")), None)
            if x is None:
                continue
            lab = "PRESENT" if c in r["causes"] else "absent"
            k = cnt[lab]
            k[3] += x.get("claim_basis") == "gain"
            if x.get("agreement") is None:
                if x.get("validation_fit_parameters") == {} and "failed" in (x.get("agreement_reason") or ""):
                    lines.append(f"  {lab:7s} {r['id']:28s} {x.get('agreement_reason')}")
                continue
            k[0] += 1
            k[1] += bool(x["agreement"]) and bool(x.get("validation_fit_significant"))
            # claimed on agreement under the current rule (the row's own claim_basis may be
            # from older code): agree, both significant, gain at half the threshold, allowed
            k[2] += bool(x["agreement"] and x.get("validation_fit_significant") and REGISTRY[c].agreement_claims
                         and x["gain_pct"] >= AGREEMENT_MIN_GAIN_FRACTION * x["min_gain_pct"])
            lines.append(f"  {lab:7s} {r['id']:28s} gain {x['gain_pct']:6.1f}/{x['min_gain_pct']:g}  "
                         f"agree {int(bool(x['agreement']))} sig_val {int(bool(x.get('validation_fit_significant')))} "
                         f"basis {x.get('claim_basis')}: {x.get('agreement_reason')}")
        ok = REGISTRY[c].agreement_claims
        summ.append(f"| {c} | {'yes' if ok else 'no'} | " + " | ".join(" / ".join(map(str, cnt[l])) for l in ("absent", "PRESENT")) + " |")
        out.append(f"## {c} (agreement may claim: {'yes' if ok else 'no'})")
        out += lines or ["  (no row where agreement was tested)"]
        out.append("")
    return "\n".join(out + summ)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="t-", help="case id prefix (default: the tuning set, t-)")
    ap.add_argument("--run", action="store_true", help="run the cases not yet stored (else only report)")
    ap.add_argument("--force", action="store_true", help="rerun stored cases too")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=1800.0)
    ap.add_argument("--markdown", action="store_true", help="print the summary table (docs) instead of the listing")
    ap.add_argument("--out", default=None, help="output folder's name under <cache>/runs/ (default: $TRACKVIB_CALIB_OUT or 'calib')")
    ap.add_argument("--cases", default=None, help="comma-separated case ids (e.g. t-none-0,t-wheel_flat-1) instead of --only's prefix")
    ap.add_argument("--agreement", action="store_true", help="print the agreement table (two independent fits) instead of the listing")
    a = ap.parse_args(argv)
    if a.out:
        _OUT["name"] = a.out
    ids = set(a.cases.split(",")) if a.cases else None
    if a.run:
        todo = [c for c in seeds.CASES if (c.id in ids if ids else c.id.startswith(a.only))
                and not c.id.startswith(("t-combined", "h-combined"))
                and (a.force or not (runs_dir() / f"{c.id}.json").is_file())]
        if ids and {c.id for c in seeds.CASES} & ids != ids:
            ap.error(f"--cases: unknown case id(s) {sorted(ids - {c.id for c in seeds.CASES})}")
        # interleave the bands so that a run cut short still covers every cause
        todo.sort(key=lambda c: (int(c.id.rsplit("-", 1)[1]), c.id))
        with ThreadPoolExecutor(max_workers=a.jobs) as ex:
            list(ex.map(lambda c: run_case(c, a.timeout), todo))
    rows = [r for r in load(a.only) if ids is None or r["id"] in ids]
    print(markdown(rows) if a.markdown else agreement_table(rows) if a.agreement else report(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
