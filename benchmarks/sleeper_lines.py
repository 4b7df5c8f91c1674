"""The sleeper-passing lines n·v/s in world 2's TUNING records and in the diagnosis model.

    python benchmarks/sleeper_lines.py --only t-none,t-corrugation --out /tmp/lines
    python benchmarks/sleeper_lines.py --out /tmp/lines --report

For each case, each data set (calibration, validation) and each record (channel), on the
window the misfits use (the band-passed measurement and the band-passed base model, round 0:
``Extension()``, the scenario's nominal track with the survey and the support irregularity of
``model.support_irregularity``), a Hann-windowed periodogram; for every sleeper-passing harmonic
f_n = n·v/s inside the compared band (s: the spacing of the scenario the diagnosis gets, v: the
reported speed):

* the measured line's prominence: its level (the largest bin within ±1.5 bins of f_n) over
  the median level of the bins within ±10 % of f_n outside ±3 bins (the local background) [dB];
* the model's line level minus the measured one [dB] (negative: the model under-predicts it);
* the null of the prominence: the same measure halfway between two harmonics, (n + ½)·v/s
  (on Gaussian white noise the measure has median +2.7 dB, above +10 dB in 0.3 % of windows).

And, where ``--lams`` gives wavelengths (or a claim_repeat output folder holds the corrugation
fits, ``--rep``), the same prominence at each fit's v/λ: whether a spurious corrugation fit sits
on a line of the data at all. Tuning cases only (the held-out sets are not for tuning).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.bench_diagnosis_world2 import diagnosis_input  # noqa: E402
from solvers.diagnosis.context import make_contexts, sosfiltfilt, split_data  # noqa: E402
from solvers.diagnosis.model import Extension  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402

N_MAX = 24


def _spec(y, fs):
    w = np.hanning(y.size)
    P = np.abs(np.fft.rfft((y - y.mean()) * w)) ** 2
    return np.fft.rfftfreq(y.size, 1 / fs), P


def _line(f, P, fc):
    df = f[1] - f[0]
    near = np.abs(f - fc) <= 1.5 * df
    bg = (np.abs(f - fc) <= 0.1 * fc) & (np.abs(f - fc) > 3 * df)
    if not near.any() or bg.sum() < 5:
        return None, None
    lev = float(P[near].max())
    return lev, float(np.median(P[bg]))


def lines_of(ctx, lams=()):
    out = []
    for r in ctx.recs:
        w = slice(ctx.i0, ctx.i1)
        ym = r.meas_bp[w]
        yb = sosfiltfilt(r.sos, r.fw.run(Extension()))[w]
        f, Pm = _spec(ym, r.fs)
        _, Pb = _spec(yb, r.fs)
        lo, hi = r.bands[0][0], r.bands[1][-1]
        s, v = float(r.fw.p.s), float(ctx.speed)
        rows = []
        for n in range(1, N_MAX + 1):
            fn = n * v / s
            if not lo <= fn <= hi:
                continue
            lm, bm = _line(f, Pm, fn)
            lb, _ = _line(f, Pb, fn)
            if lm is None:
                continue
            # the null: the same measure halfway between two harmonics, (n + ½)·v/s
            lh, bh = _line(f, Pm, (n + 0.5) * v / s)
            rows.append({"n": n, "f_hz": fn, "prominence_db": 10 * np.log10(lm / bm),
                         "model_minus_meas_db": 10 * np.log10(max(lb, 1e-300) / lm),
                         "prominence_between_db": None if lh is None else 10 * np.log10(lh / bh)})
        at = []
        for lam in lams:
            fc = v / lam
            if lo <= fc <= hi:
                lm, bm = _line(f, Pm, fc)
                if lm is not None:
                    at.append({"wavelength_m": lam, "f_hz": fc, "prominence_db": 10 * np.log10(lm / bm)})
        out.append({"location": r.fw.pa.location, "s_m": s, "speed_m_s": v, "T_s": ym.size / r.fs,
                    "band_hz": [float(lo), float(hi)], "harmonics": rows, "at_fits": at})
    return out


def run_case(case_dir: Path, lams_cal=(), lams_val=()):
    inp = diagnosis_input(case_dir, "survey")
    _, per = make_contexts(inp)
    cal, val, _ = split_data(per)
    return {"calibration": lines_of(cal, lams_cal), "validation": lines_of(val, lams_val)}


def _fmt(xs):
    return " ".join(f"{x:+.0f}" for x in xs) if xs else "–"


def _med(xs):
    xs = [x for x in xs if x is not None]
    return f"{np.median(xs):+.1f}" if xs else "–"


def report(out: Path, summary: bool = False) -> str:
    lines = ["| case | set | ch | v [m/s] | harmonics n in band | measured prominence [dB] per n | model − measured [dB] per n "
             "| median prominence at n / at n + ½ [dB] | median model − measured [dB] | at the corrugation fit: f [Hz], prominence [dB] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for fp in sorted(out.glob("t-*.json")):
        d = json.loads(fp.read_text())
        for setname in ("calibration", "validation"):
            for rec in d[setname]:
                h = rec["harmonics"]
                ns = [x["n"] for x in h]
                at = "; ".join(f"{a['f_hz']:.1f} Hz ({1e3 * a['wavelength_m']:.1f} mm): {a['prominence_db']:+.1f}" for a in rec["at_fits"]) or "–"
                lines.append(f"| {d['id']} | {setname[:3]} | {rec['location']} | {rec['speed_m_s']:.2f} | {ns[0] if ns else '–'}–{ns[-1] if ns else '–'} "
                             f"| {_fmt([x['prominence_db'] for x in h])} | {_fmt([x['model_minus_meas_db'] for x in h])} "
                             f"| {_med([x['prominence_db'] for x in h])} / {_med([x.get('prominence_between_db') for x in h])} "
                             f"| {_med([x['model_minus_meas_db'] for x in h])} | {at} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="t-")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--rep", type=Path, default=None, help="a claim_repeat.py output folder: its corrugation fits' wavelengths")
    ap.add_argument("--report", action="store_true")
    a = ap.parse_args(argv)
    if not a.report:
        if any(not p.strip().startswith("t-") for p in a.only.split(",") if p.strip()):
            ap.error("only tuning cases (t-…)")
        a.out.mkdir(parents=True, exist_ok=True)
        for case in seeds.select(a.only, "t"):
            fp = a.out / f"{case.id}.json"
            if fp.is_file():
                continue
            lc, lv = (), ()
            if a.rep is not None and (a.rep / f"{case.id}.json").is_file():
                for r in json.loads((a.rep / f"{case.id}.json").read_text())["rows"]:
                    if r["cause"] == "corrugation" and not r.get("failed"):
                        lc = (r["parameters"]["wavelength_m"],)
                        lv = (r["validation_fit_parameters"]["wavelength_m"],)
            d = run_case(generate.generate_case(case), lc, lv)
            fp.write_text(json.dumps({"id": case.id, "causes": list(case.causes), **d}, indent=1))
            print(case.id, flush=True)
    print(report(a.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
