"""Equivalence of the diagnosis' results across a speed-up: run ``core.diagnose_input`` on a
spread of cases and compare every reported number with stored results of the old code.

    # store the old code's results (run from a copy of the old tree)
    python benchmarks/diagnosis_equivalence.py --store /tmp/eq-old.json
    # compare the current code with them
    python benchmarks/diagnosis_equivalence.py --compare /tmp/eq-old.json [--rtol 1e-6]
    python benchmarks/diagnosis_equivalence.py --cases t-layer_damping-1,w1:wheel_flat --store ...

Cases: world-2 tuning cases (``t-…``, as ``trackvib diagnose`` builds the input with the flag
set ``survey``; the case must have been generated) and world-1 cases of
tests/diagnosis/test_diagnosis.py (``w1:<cause>``: the hidden parameters ``draw`` gives that
cause with PARAM_SEED, one round, speeds 18 and 24 m/s). What is compared: every round's rows in
their ranked order (cause, claimed, claim basis, every gain, misfit, parameter, 1-σ, extension,
reason string) and round 0's evidence; numbers to ``--rtol`` relative (absolute 1e-12 for
values near zero), strings and booleans exactly. Only wall-clock timings (keys ``seconds``,
``*_seconds``) are left out.
Each case also prints its CPU seconds (``time.process_time``: the machine is shared).
"""
from __future__ import annotations

import argparse
import cProfile
import json
import math
import sys
import time
from dataclasses import asdict, is_dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

DEFAULT_CASES = ("t-layer_damping-1,t-corrugation-0,t-hanging_sleeper-0,t-wheel_flat-0,"
                 "t-sensor_bandwidth-0,w1:unmodelled_resonance")


def _timing(key) -> bool:
    """Keys of wall-clock timings (a row's 'seconds', 'agreement_seconds'): not results."""
    return isinstance(key, str) and (key == "seconds" or key.endswith("_seconds"))


def jsonable(x):
    """A JSON tree of the result (numpy arrays as lists, dataclasses as dicts)."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items() if not _timing(k)}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if is_dataclass(x) and not isinstance(x, type):
        return jsonable(asdict(x))
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else repr(v)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, (str, int, bool)) or x is None:
        return x
    return repr(x)


def case_input(cid: str):
    if cid.startswith("w1:"):
        sys.path.insert(0, str(ROOT / "tests" / "diagnosis"))
        import truth_world as tw
        from tests.diagnosis import test_diagnosis as td
        from solvers.diagnosis import CAUSES
        from solvers.diagnosis.api import _input
        cause = cid[3:]
        hidden = td.draw(cause, np.random.default_rng([td.PARAM_SEED, CAUSES.index(cause)]))
        scn, passages = tw.make_passages(hidden, speeds=(18.0, 24.0), seed=0)
        return _input(scn, passages, {"max_causes": 1})
    from benchmarks.bench_diagnosis_world2 import diagnosis_input
    from tests.diagnosis.world2 import generate, seeds
    (case,) = [c for c in seeds.select(only=cid) if c.id == cid]
    d = generate.case_dir(case)
    if not (d / "truth.json").is_file():
        raise SystemExit(f"{cid}: not generated ({d}); python -m tests.diagnosis.world2.generate --only {cid} --jobs 1")
    return diagnosis_input(d, "survey")


def run(cid: str, profile: str | None = None) -> dict:
    from solvers.diagnosis import core
    inp = case_input(cid)
    prof = cProfile.Profile() if profile else None
    c0 = time.process_time()
    if prof:
        prof.enable()
    rep = core.diagnose_input(inp)
    if prof:
        prof.disable()
        prof.dump_stats(profile)
    cpu = time.process_time() - c0
    out = {"rounds": rep["rounds"], "accepted": rep["accepted"], "evidence": rep["evidence"],
           "split": rep["split"], "base": rep["base"], "base_val": rep["base_val"]}
    return {"case": cid, "cpu_s": cpu, "result": jsonable(out)}


def compare(a, b, rtol, path="", out=None, worst=None):
    """Differences between two JSON trees (list of strings); worst[0]: the largest relative
    difference of any number."""
    out = [] if out is None else out
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(k for k in set(a) | set(b) if not _timing(k)):
            if k not in a or k not in b:
                out.append(f"{path}/{k}: only in {'old' if k in a else 'new'}")
                continue
            compare(a[k], b[k], rtol, f"{path}/{k}", out, worst)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: length {len(a)} -> {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            compare(x, y, rtol, f"{path}[{i}]", out, worst)
    elif isinstance(a, bool) or isinstance(b, bool) or not (isinstance(a, (int, float)) and isinstance(b, (int, float))):
        if a != b:
            out.append(f"{path}: {a!r} -> {b!r}")
    else:
        d = abs(a - b)
        rel = d / max(abs(a), abs(b), 1e-300)
        if worst is not None and d > 0:
            worst[0] = max(worst[0], rel if d > 1e-12 else 0.0)
        if d > 1e-12 and rel > rtol:
            out.append(f"{path}: {a!r} -> {b!r} (rel {rel:.2e})")
    return out


def report(cid: str, old: dict, new: dict, rtol: float) -> bool:
    """Print one case's comparison (CPU new against old, equal or the first 20 differences);
    True where they differ."""
    worst = [0.0]
    diffs = compare(old["result"], new["result"], rtol, worst=worst)
    print(f"{cid:32s} cpu new {new['cpu_s']:7.1f} s, old {old['cpu_s']:7.1f} s (ratio "
          f"{old['cpu_s'] / max(new['cpu_s'], 1e-9):.2f})  "
          f"{'EQUAL' if not diffs else f'{len(diffs)} DIFFERENCES'}  (largest relative difference {worst[0]:.1e})",
          flush=True)
    for d in diffs[:20]:
        print("    " + d)
    return bool(diffs)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default=DEFAULT_CASES, help="comma-separated ids (t-… or w1:<cause>)")
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--store", help="write the results of this code to this JSON file")
    g.add_argument("--compare", help="compare this code's results with this JSON file")
    g.add_argument("--diff", nargs=2, metavar=("OLD", "NEW"),
                   help="compare two stored files (OLD may be several, joined by '+'), running nothing")
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--profile-dir", help="write a cProfile of each case here (<case>.prof)")
    a = ap.parse_args(argv)
    ids = [c.strip() for c in a.cases.split(",") if c.strip()]
    if a.diff:
        old = {}
        for f in a.diff[0].split("+"):
            old.update(json.loads(Path(f).read_text()))
        new = json.loads(Path(a.diff[1]).read_text())
        bad = 0
        for cid, r in new.items():
            if cid not in old:
                print(f"{cid:32s} not in {a.diff[0]}")
                bad += 1
                continue
            bad += report(cid, old[cid], r, a.rtol)
        print(f"{len(new)} case(s): " + ("all equal" if not bad else f"{bad} differ"))
        return 1 if bad else 0
    old = json.loads(Path(a.compare).read_text()) if a.compare else {}
    store = {}
    bad = 0
    for cid in ids:
        prof = None
        if a.profile_dir:
            Path(a.profile_dir).mkdir(parents=True, exist_ok=True)
            prof = str(Path(a.profile_dir) / f"{cid.replace(':', '_')}.prof")
        r = run(cid, prof)
        store[cid] = r
        if a.store:
            Path(a.store).write_text(json.dumps(store))
            top = [(x["cause"], x["claimed"]) for x in r["result"]["rounds"][0][:3]]
            print(f"{cid:32s} cpu {r['cpu_s']:7.1f} s  stored; top rows {top}", flush=True)
            continue
        if cid not in old:
            print(f"{cid:32s} cpu {r['cpu_s']:7.1f} s  NOT IN {a.compare}", flush=True)
            bad += 1
            continue
        bad += report(cid, old[cid], r, a.rtol)
    if a.compare:
        print("all equal" if not bad else f"{bad} case(s) differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
