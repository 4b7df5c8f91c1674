"""Cost of the diagnosis' forward model (solvers/diagnosis/model.py) per call, and of whole
diagnoses, in CPU seconds (``time.process_time``: the machine is shared, wall time is noise).

A diagnosis spends nearly all its time in Forward runs (hundreds per candidate cause): this
times one geometry build (a new speed or track factor), one deterministic run on a cached
geometry, one random-roughness run, and the runs of two factor scans as a fit makes them (a
damping scan: a new track per trial; an unsprung-mass scan: a new contact filter per trial,
each with its base run and two white-roughness runs), for a two-car, eight-axle train.

    python benchmarks/bench_diagnosis_forward.py [--speed 20] [--fs 5000] [--repeat 5]
    python benchmarks/bench_diagnosis_forward.py --module path/to/other_model.py  # compare
    # old and new code back to back: another copy of the repository (e.g. git archive of the
    # old commit), forward calls and whole diagnoses (cases of benchmarks/diagnosis_equivalence.py)
    python benchmarks/bench_diagnosis_forward.py --tree /tmp/old-tree --diagnosis t-layer_damping-1
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def load(path: str | None):
    if not path:
        from solvers.diagnosis import model
        return model
    spec = importlib.util.spec_from_file_location("other_model", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["other_model"] = mod
    spec.loader.exec_module(mod)
    return mod


def forward_costs(M, speed=20.0, fs=5000.0, repeat=5) -> dict:
    """CPU seconds per call of the forward model module M (medians over ``repeat``)."""
    from dataclasses import replace
    from tests.diagnosis import truth_world as tw
    p = M.params_from(tw.nominal_scenario(), "timoshenko")
    # two cars of four axles (world 2's consist): 0, 2.5, 14, 16.5, 20, 22.5, 34, 36.5 m
    p = replace(p, axles=(0.0, 2.5, 14.0, 16.5, 20.0, 22.5, 34.0, 36.5))
    dur = 36.5 / speed + 1.5
    px = np.arange(-80.0, 80.0, 0.25)
    pz = 1e-4 * np.sin(1.3 * px)
    pa = M.Passage(fs=fs, n=int(dur * fs), t0=0.0, speed=speed, t_first=0.75, profile_x=px, profile_z=pz)
    fw = M.Forward(p, pa)
    ext = M.Extension()
    clock = time.process_time

    def med(fun, n=repeat):
        t = []
        for k in range(n):
            t0 = clock()
            fun(k)
            t.append(clock() - t0)
        return float(np.median(t))

    out = {"samples": pa.n}
    out["geometry_run"] = med(lambda k: fw.run(M.Extension(ballast_factor=1.0 + 0.01 * (k + 1))))
    fw.run(ext)
    out["run_defect"] = med(lambda k: fw.run(M.Extension(corrugation=((0.05, 1e-5, 0.1 * k),))))
    fw.random_run(ext, 1)
    out["random_run"] = med(lambda k: fw.random_run(ext, 1, np.full(fw.f.size, 1.0 + k)))

    def trial(e):
        fw.run(e)
        fw.random_run(e, 7001)
        fw.random_run(e, 7002)

    out["damping_trial"] = med(lambda k: trial(M.Extension(damping_factor=1.5 + 0.01 * k)), 3 * repeat)
    out["unsprung_trial"] = med(lambda k: trial(M.Extension(unsprung_factor=1.05 + 0.01 * k)), 3 * repeat)
    return out


def print_forward(name, c, speed):
    print(f"{name:8s} {c['samples']} samples, 8 axles at {speed:g} m/s, CPU ms per call: "
          f"new geometry + run {c['geometry_run'] * 1e3:6.1f}, run (cached geometry, a defect) "
          f"{c['run_defect'] * 1e3:6.1f}, random run {c['random_run'] * 1e3:6.1f}, "
          f"damping-scan trial {c['damping_trial'] * 1e3:6.1f}, unsprung-scan trial {c['unsprung_trial'] * 1e3:6.1f}",
          flush=True)


def in_tree(tree: Path, code: str) -> dict:
    """Run ``code`` (which prints one JSON line last) with ``tree`` first on the path."""
    pre = f"import sys; sys.path.insert(0, {str(tree)!r}); "
    p = subprocess.run([sys.executable, "-c", pre + code], capture_output=True, text=True, cwd=tree)
    if p.returncode:
        raise SystemExit(f"{tree}: {p.stderr[-2000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--speed", type=float, default=20.0, help="train speed [m/s]")
    ap.add_argument("--fs", type=float, default=5000.0, help="sample rate [Hz]")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--module", help="another copy of solvers/diagnosis/model.py to time beside")
    ap.add_argument("--tree", help="another copy of the repository (the old code) to time beside, "
                                   "each in its own process, old first")
    ap.add_argument("--diagnosis", help="also time whole diagnoses of these cases (comma-separated ids "
                                        "of benchmarks/diagnosis_equivalence.py), old and new back to back")
    ap.add_argument("--no-forward", action="store_true", help="whole diagnoses only")
    a = ap.parse_args(argv)
    trees = ([("old", Path(a.tree).resolve())] if a.tree else []) + [("new", ROOT)]
    if not a.no_forward:
        if a.tree:
            fwd = {}
            for name, tree in trees:
                code = (f"from benchmarks.bench_diagnosis_forward import forward_costs, load; import json; "
                        f"print(json.dumps(forward_costs(load(None), {a.speed}, {a.fs}, {a.repeat})))")
                fwd[name] = in_tree(tree, code)
                print_forward(name, fwd[name], a.speed)
            o, n = fwd["old"], fwd["new"]
            print("ratio old/new: " + ", ".join(f"{k} {o[k] / max(n[k], 1e-9):.2f}" for k in o if k != "samples"))
        else:
            mods = [("current", load(None))] + ([("other", load(a.module))] if a.module else [])
            for name, M in mods:
                print_forward(name, forward_costs(M, a.speed, a.fs, a.repeat), a.speed)
    if a.diagnosis:
        for cid in [c.strip() for c in a.diagnosis.split(",") if c.strip()]:
            cpu = {}
            for name, tree in trees:
                code = (f"from benchmarks.diagnosis_equivalence import run; import json; "
                        f"r = run({cid!r}); print(json.dumps({{'cpu_s': r['cpu_s']}}))")
                if not (tree / "benchmarks" / "diagnosis_equivalence.py").is_file():
                    raise SystemExit(f"{tree}: copy benchmarks/diagnosis_equivalence.py there first")
                cpu[name] = in_tree(tree, code)["cpu_s"]
                print(f"diagnosis {cid:28s} {name}: {cpu[name]:7.1f} CPU s", flush=True)
            if "old" in cpu:
                print(f"diagnosis {cid:28s} ratio old/new {cpu['old'] / max(cpu['new'], 1e-9):.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
