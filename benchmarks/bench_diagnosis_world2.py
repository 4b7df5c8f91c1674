"""Benchmark of ``trackvib diagnose`` on world 2 (issue 10 item 4): confusion matrix, errors, time.

    python benchmarks/bench_diagnosis_world2.py --set t --jobs 1
    python benchmarks/bench_diagnosis_world2.py --only t-wheel_flat-0 --flags current
    python benchmarks/bench_diagnosis_world2.py --set h            # the held-out set: the lead, once

For every case (generated, or taken from the cache, by ``tests.diagnosis.world2.generate``)
the command line is built from case.json by ONE function, :func:`cli_args`, exactly as a user
would type it; it runs as a subprocess with a timeout; the top cause is read from the output
folder's result.json (``info.causes``, ``info.findings``; an ``unexplained`` verdict when the
result says so); a non-zero exit, a timeout or a missing result is ``crash`` (exit 2, the
CLI's "bad input", is ``refused``). Printed, and written to docs/diagnosis_world2.md between
the markers of the set that ran (tuning and held-out separately):

* confusion matrix: true label × reported top cause;
* top-1 rate per cause and speed band, with and without a survey;
* false catalogue causes on controls and outside-catalogue cases;
* key-parameter error of the true cause's finding (rules in :data:`KEY_PARAM`);
* seconds per diagnosis (wall time of the subprocess; the machine is shared, see the note).

Flag sets (``--flags``): ``current`` is main's CLI today (one ``--profile`` for every passage,
positions relative to the sensor: the harness converts the first passage's survey into such a
file, as a user would, from the stated datum and sign); ``survey`` uses the per-passage
``--survey FILE --survey-datum M --survey-positive up|down`` the lead is adding; ``nosurvey``
withholds the surveys (main's CLI refuses a 0.25 m survey below ~60 m/s, issue 10).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.diagnosis.world2 import generate, seeds  # noqa: E402

DOC = ROOT / "docs" / "diagnosis_world2.md"
FLAG_SETS = ("current", "survey", "nosurvey")
CATALOGUE = seeds.CATALOGUE
COLUMNS = list(CATALOGUE) + ["none", "unexplained", "refused", "crash"]

#: key parameter per cause: (name in the finding, name in truth.json, error kind)
KEY_PARAM = {
    "wheel_flat": ("length_m", "length_m", "rel"),
    "rail_joint": ("spacing_m", "spacing_m", "rel"),
    "corrugation": ("wavelength_m", "wavelength_m", "rel"),
    "foundation_stiffness": ("ballast_stiffness_factor", "ballast_stiffness_factor", "rel"),
    "layer_damping": ("damping_factor", "damping_factor", "rel"),
    "hanging_sleeper": ("gap_m", "gap_m", "rel"),
    "unmodelled_resonance": ("frequency_hz", "frequency_hz", "rel"),
    "sensor_bandwidth": ("corner_frequency_hz", "corner_frequency_hz", "rel"),
    "speed_error": ("speed_factor", "speed_factor", "abs"),
}


def cli_args(case_dir: Path, out_dir: Path, flags: str = "current") -> list[str]:
    """The ``trackvib diagnose`` command line for a case folder (first element: 'trackvib').

    ``flags``: 'current' (main's CLI: --profile once, relative positions; a converted survey file
    is written into out_dir), 'survey' (per-passage --survey/--survey-datum/--survey-positive) or
    'nosurvey' (main's CLI with the surveys withheld).
    """
    case_dir, out_dir = Path(case_dir), Path(out_dir)
    case = json.loads((case_dir / "case.json").read_text())
    ps = case["passages"]
    args = ["trackvib", "diagnose", "--scenario", str(case_dir / case["nominal"])]
    args += [str(case_dir / p["file"]) for p in ps]
    for p in ps:
        args += ["--speed", f"{p['reported_speed_m_s']}"]
    if all(p.get("first_axle_time_s") is not None for p in ps):
        for p in ps:
            args += ["--first-axle", f"{p['first_axle_time_s']}"]
    for ch, c in case["channels"].items():
        if c.get("positive", "up") == "down":
            args += ["--sign", f"{ch}=-1"]
    surveys = [p.get("survey") for p in ps]
    if flags == "survey":
        for s in surveys:
            if s:
                args += ["--survey", str(case_dir / s["file"]), "--survey-datum", f"{s['datum_m']}",
                         "--survey-positive", s["positive"]]
    elif flags == "nosurvey":
        pass                                   # main's CLI, the surveys withheld (as if none were made)
    elif flags == "current":
        s = surveys[0] if surveys else None
        if s:
            out_dir.mkdir(parents=True, exist_ok=True)
            rel = out_dir / "profile_p1_relative.csv"
            data = np.loadtxt(case_dir / s["file"], delimiter=",", skiprows=1, ndmin=2)
            sign = 1.0 if s["positive"] == "up" else -1.0
            rel.write_text("position_m,elevation_mm\n" + "\n".join(
                f"{c - s['datum_m']:.3f},{sign * z:.3f}" for c, z in data) + "\n")
            args += ["--profile", str(rel)]
    else:
        raise ValueError(f"--flags: unknown flag set {flags!r}; known: {FLAG_SETS}")
    args += ["--out", str(out_dir), "--quiet"]
    return args



def diagnosis_input(case_dir: Path, flags: str = "survey"):
    """The DiagnosisInput that ``trackvib diagnose`` builds for a case folder from
    :func:`cli_args` (parsed by the CLI's own parser and readers), for the instruments that read
    the diagnosis's input without running it (benchmarks/void_contrast.py, claim_rows.py)."""
    from backend import diagnose_cli as dc
    from backend.cli import build_parser
    from backend.import_cli import mapping_from_args
    from solvers.diagnosis.api import _input
    args = build_parser().parse_args(cli_args(case_dir, Path("/nonexistent-out"), flags)[1:])
    nominal = dc.load_scenario(args.scenario, args.preset)
    mapping = mapping_from_args(args)
    surveys = dc._surveys(args, len(args.files))
    first = args.first_axle or []
    ps = [{"records": dc._read(f, args.unit, mapping), "reported_speed": args.speed[i],
           "first_axle_time": first[i] if first else None, "rail_profile": surveys[i]}
          for i, f in enumerate(args.files)]
    return _input(nominal, ps, dc._options(args))

def _command(args: list[str]) -> list[str]:
    assert args[0] == "trackvib"
    return [sys.executable, "-c", "import sys; from backend.cli import main; sys.exit(main())", *args[1:]]


def read_verdict(out_dir: Path) -> dict:
    """Top cause, ranked causes and findings from a diagnosis output folder."""
    man = json.loads((out_dir / "result.json").read_text())
    info = man.get("info", {})
    causes = list(info.get("causes") or ["none"])
    top = causes[0] if causes else "none"
    verdict = str(info.get("verdict") or info.get("headline") or info.get("top_cause") or "")
    if top == "none" and (verdict.lower().startswith("unexplained") or info.get("top_cause") == "unexplained"):
        top = "unexplained"
    return {"top": top, "causes": causes, "findings": info.get("findings", []), "verdict": verdict,
            "warnings": man.get("warnings", [])}


def param_error(label_cause: str, truth: dict, verdict: dict):
    """(reported, true, error) of the cause's key parameter from its (claimed, else best) finding, or None."""
    if label_cause not in KEY_PARAM:
        return None
    fk, tk, kind = KEY_PARAM[label_cause]
    rows = [r for r in verdict["findings"] if r.get("cause") == label_cause]
    rows.sort(key=lambda r: not r.get("claimed"))
    if not rows:
        return None
    P = rows[0].get("parameters") or {}
    if fk not in P or P[fk] is None:
        return None
    rep, tru = float(P[fk]), float(truth["parameters"][label_cause][tk])
    err = (rep - tru) / tru if kind == "rel" else rep - tru
    return {"param": fk, "reported": rep, "true": tru, "error": err, "kind": kind,
            "claimed": bool(rows[0].get("claimed"))}


def code_version() -> str:
    """The checkout's commit (with '+' when its tracked files differ from it): which diagnosis ran."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True,
                               cwd=ROOT).stdout.strip()
        return head + ("+" if dirty else "")
    except OSError:
        return "?"


def run_case(case: seeds.Case, flags: str, timeout: float, runs: Path) -> dict:
    d = generate.generate_case(case)
    truth = json.loads((d / "truth.json").read_text())
    out = runs / case.id
    if out.exists():
        import shutil
        shutil.rmtree(out)
    args = cli_args(d, out, flags)
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    t0 = time.perf_counter()
    row = {"id": case.id, "label": case.label, "band": case.band, "survey": case.survey,
           "survey_given": case.survey and flags != "nosurvey",
           "speeds": truth["draw"]["true_speeds"], "args": args, "code": code_version()}
    try:
        p = subprocess.run(_command(args), capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)
        row["seconds"] = time.perf_counter() - t0
        row["exit"] = p.returncode
        row["stderr"] = p.stderr.strip().splitlines()[-3:]
        if p.returncode == 2:
            row["top"] = "refused"
        elif p.returncode != 0 or not (out / "result.json").is_file():
            row["top"] = "crash"
        else:
            v = read_verdict(out)
            row.update(top=v["top"], causes=v["causes"], verdict=v["verdict"])
            causes = case.causes if case.label.startswith("combined") else ([case.label] if case.label in CATALOGUE else [])
            row["param_errors"] = [e for c in causes if (e := param_error(c, truth, v)) is not None]
    except subprocess.TimeoutExpired:
        row.update(seconds=time.perf_counter() - t0, exit=None, top="crash", stderr=[f"timeout after {timeout:.0f} s"])
    return row


def correct(row) -> bool:
    lab = row["label"]
    if lab.startswith("combined:"):
        return row["top"] in lab.split(":", 1)[1].split("+")
    return row["top"] == lab


def _given(row) -> bool:
    """Whether the diagnosis got a survey (the case has one and the flag set passed it)."""
    return bool(row.get("survey_given", row["survey"]))


def tables(rows: list[dict], flags: str) -> str:
    """Markdown: confusion matrix, rates per cause × band × survey, false causes, errors, seconds."""
    L = []
    labels = [c for c in list(CATALOGUE) + ["none", "unexplained"] if any(r["label"] == c for r in rows)]
    labels += sorted({r["label"] for r in rows if r["label"].startswith("combined:")})
    L.append(f"Flag set `{flags}`; {len(rows)} case(s); top-1 correct: {sum(map(correct, rows))}/{len(rows)}.\n")
    L.append("**Confusion matrix** (rows: truth; columns: reported top cause)\n")
    cols = [c for c in COLUMNS if any(r["top"] == c for r in rows) or c in ("none", "unexplained", "crash")]
    short = {c: c.replace("_", " ") for c in cols}
    L.append("| truth \\ reported | " + " | ".join(short[c] for c in cols) + " |")
    L.append("|---|" + "---|" * len(cols))
    for lab in labels:
        rr = [r for r in rows if r["label"] == lab]
        L.append(f"| {lab} | " + " | ".join(str(sum(r['top'] == c for r in rr) or "") for c in cols) + " |")
    L.append("")
    L.append("**Top-1 rate per cause and speed band** (correct/cases; s = a survey was given, n = none)\n")
    L.append("| truth | low 5–12 m/s | mid 12–25 m/s | high 25–40 m/s | with survey | without |")
    L.append("|---|---|---|---|---|---|")
    for lab in labels:
        rr = [r for r in rows if r["label"] == lab]
        cells = []
        for b in seeds.BANDS:
            rb = [r for r in rr if r["band"] == b]
            cells.append(" ".join(f"{'s' if _given(r) else 'n'}{'✓' if correct(r) else '✗'}" for r in rb) or "–")
        for sv in (True, False):
            rs = [r for r in rr if _given(r) == sv]
            cells.append(f"{sum(map(correct, rs))}/{len(rs)}" if rs else "–")
        L.append(f"| {lab} | " + " | ".join(cells) + " |")
    L.append("")
    ctrl = [r for r in rows if r["label"] in ("none", "unexplained")]
    if ctrl:
        L.append("**False catalogue causes on controls and outside-catalogue cases**\n")
        L.append("| case | truth | reported causes |")
        L.append("|---|---|---|")
        for r in ctrl:
            L.append(f"| {r['id']} | {r['label']} | {', '.join(r.get('causes') or [r['top']])} |")
        L.append("")
    errs = [(r, e) for r in rows for e in r.get("param_errors", [])]
    if errs:
        L.append("**Key-parameter errors** (the true cause's finding; rel = (reported − true)/true, abs = reported − true)\n")
        L.append("| case | parameter | true | reported | error | claimed |")
        L.append("|---|---|---|---|---|---|")
        for r, e in errs:
            err = f"{100 * e['error']:+.1f} %" if e["kind"] == "rel" else f"{e['error']:+.4f}"
            L.append(f"| {r['id']} | {e['param']} | {e['true']:.4g} | {e['reported']:.4g} | {err} | {e['claimed']} |")
        L.append("")
    secs = [r["seconds"] for r in rows if r.get("exit") == 0 and r.get("seconds") is not None]
    L.append("**Seconds per diagnosis** (wall, subprocess, two passages, two channels; shared 2-core machine): "
             + (f"median {np.median(secs):.0f} s, max {np.max(secs):.0f} s over {len(secs)} finished run(s)" if secs else "no finished run"))
    L.append("")
    bad = [r for r in rows if r["top"] in ("crash", "refused")]
    if bad:
        L.append("**Crashes and refusals** (last lines of stderr)\n")
        for r in bad:
            msg = " / ".join(r.get("stderr") or [])
            L.append(f"- {r['id']} (exit {r.get('exit')}): `{msg[:300]}`")
        L.append("")
    return "\n".join(L)


def write_doc(section: str, text: str):
    start, end = f"<!-- bench:{section}:start -->", f"<!-- bench:{section}:end -->"
    doc = DOC.read_text() if DOC.is_file() else ""
    block = f"{start}\n{text}\n{end}"
    if start in doc and end in doc:
        doc = re.sub(re.escape(start) + ".*?" + re.escape(end), lambda _: block, doc, flags=re.S)
    else:
        doc = doc.rstrip() + "\n\n" + block + "\n"
    DOC.write_text(doc)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--set", choices=list(seeds.SETS), help="; ".join(f"{k}: {v}" for k, v in seeds.SETS.items()))
    ap.add_argument("--only", help="case id or id prefix")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--flags", choices=FLAG_SETS, default="current")
    ap.add_argument("--timeout", type=float, default=900.0, help="per diagnosis [s]")
    ap.add_argument("--no-doc", action="store_true", help="do not write docs/diagnosis_world2.md")
    ap.add_argument("--runs", type=Path, default=None,
                    help="folder of the runs and their rows.json (default: the cache's runs/<flags>); "
                         "give each concurrent bench its own, since rows.json has one writer")
    ap.add_argument("--report-only", action="store_true",
                    help="rebuild the tables from the flag set's stored rows.json (no run)")
    a = ap.parse_args(argv)
    if not a.set and not a.only:
        ap.error("give --set t|h|v|w or --only ID")
    cases = seeds.select(a.only, a.set)
    if not cases:
        ap.error(f"no case matches --only {a.only!r} --set {a.set!r}")
    runs = a.runs if a.runs is not None else generate.cache_root() / "runs" / a.flags
    runs.mkdir(parents=True, exist_ok=True)
    if a.report_only:
        store = runs / "rows.json"
        ids = {c.id for c in cases}
        rows = [r for r in json.loads(store.read_text())] if store.is_file() else []
        rows = [r for r in rows if r["id"] in ids]
        if a.flags == "nosurvey":
            for r in rows:
                r.setdefault("survey_given", False)
    else:
        for c in cases:                    # generate first, one at a time (the machine is shared)
            generate.generate_case(c)
        with ThreadPoolExecutor(max(1, a.jobs)) as ex:
            rows = list(ex.map(lambda c: run_case(c, a.flags, a.timeout, runs), cases))
    for r in rows:
        print(f"{r['id']:<28} truth={r['label']:<28} top={r['top']:<22} {(r.get('seconds') or 0):6.0f} s  exit={r.get('exit')}")
    # partial runs accumulate per flag set (rows.json of the flag set's run folder), whole-set runs replace
    partial = bool(a.only) or a.report_only
    store = runs / "rows.json"
    order = {c.id: i for i, c in enumerate(seeds.CASES)}
    if a.report_only:
        merged = sorted(rows, key=lambda r: order.get(r["id"], 1 << 30))
    else:
        old = {r["id"]: r for r in json.loads(store.read_text())} if (a.only and store.is_file()) else {}
        old.update({r["id"]: r for r in rows})
        merged = sorted(old.values(), key=lambda r: order.get(r["id"], 1 << 30))
        store.write_text(json.dumps(merged, indent=1, default=str))
    sets = {c.id[0] for c in cases}
    for s in sorted(sets):
        name = seeds.SETS[s]
        stamp = time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())
        if not partial:                    # the whole set ran
            rr = [r for r in rows if r["id"].startswith(s + "-")]
            text = f"### {name} set, flags `{a.flags}`, code {code_version()} ({stamp})\n\n" + tables(rr, a.flags)
            section = f"{name}-{a.flags}"
        else:
            rr = [r for r in merged if r["id"].startswith(s + "-")]
            codes = ", ".join(sorted({str(r.get("code", "?")) for r in rr}))
            text = (f"### {name} set, partial: {len(rr)} case(s) run with --only, flags `{a.flags}`, code {codes} ({stamp})\n\n"
                    + tables(rr, a.flags))
            section = f"{name}-partial-{a.flags}"
        print("\n" + text)
        if not a.no_doc:
            write_doc(section, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
