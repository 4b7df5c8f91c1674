"""Repeatability of a cause's two independent fits, where the cause is present and where it is
absent, on world 2's TUNING cases (issue 10: the claim rule from the spurious fits).

    python benchmarks/claim_repeat.py --only t- --causes speed_error,corrugation,layer_damping --out /tmp/rep
    python benchmarks/claim_repeat.py --out /tmp/rep --report          # the table from what ran

Per case and cause, round 0 as the diagnosis runs it (``core._evaluate`` on the input
``trackvib diagnose`` builds, flag set ``survey``): the calibration fit, its effect test and
validated gain; then — whatever the gain, unlike the diagnosis, which tests it only below the
threshold — the independent fit on the validation data over the validation model
(``core._agreement``), the cause's ``agree`` and each fit's statistical 1-σ
(``uncertainty.parameter_uncertainty`` on its own data). Each case's rows are written as soon
as it finishes (``<out>/<case>.json``), so a run cut short loses nothing. Tuning cases only.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.bench_diagnosis_world2 import diagnosis_input  # noqa: E402
from solvers.diagnosis import core  # noqa: E402
from solvers.diagnosis.causes import get  # noqa: E402
from solvers.diagnosis.context import make_contexts, split_data  # noqa: E402
from solvers.diagnosis.evidence import evidence  # noqa: E402
from solvers.diagnosis.model import Extension  # noqa: E402
from solvers.diagnosis.uncertainty import parameter_uncertainty  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402

KEY = {"speed_error": "speed_factor", "corrugation": "wavelength_m", "layer_damping": "damping_factor",
       "foundation_stiffness": "ballast_stiffness_factor", "hanging_sleeper": "gap_m",
       "unmodelled_resonance": "frequency_hz", "sensor_bandwidth": "corner_frequency_hz"}


def _sigma(fit, ctx, base):
    try:
        return parameter_uncertainty(fit, ctx, base), ""
    except (ValueError, ArithmeticError) as exc:
        return {}, f"{type(exc).__name__}: {exc}"


def round0(case_dir: Path):
    """(input, calibration and validation contexts, the nominal extension, round 0's evidence)
    of a case as ``trackvib diagnose`` builds them (flag set ``survey``)."""
    inp = diagnosis_input(case_dir, "survey")
    p, per = make_contexts(inp)
    cal, val, _ = split_data(per)
    base = Extension()
    ev, _ = evidence(cal, val, base, per)
    return inp, cal, val, base, ev


def rows_of(case_dir: Path, causes: list[str], sigma: bool = True) -> list[dict]:
    inp, cal, val, base, ev = round0(case_dir)
    opt = inp.options.model_copy(update={"agreement_all_causes": True})
    out = []
    for c in causes:
        fits = []
        orig = core.fit_cause

        def capture(cause, ctx, b, e, _orig=orig):
            f = _orig(cause, ctx, b, e)
            fits.append((f, ctx, b))
            return f
        core.fit_cause = capture
        t0 = time.perf_counter()
        try:
            row = core._evaluate(c, cal, val, base, ev, opt)
            if row.get("failed") or not fits:
                out.append({"cause": c, "failed": True, "failure": row.get("failure")})
                continue
            fa, ca, ba = fits[0]
            if len(fits) < 2:   # the diagnosis did not test the agreement: fit on the validation data here
                bv = get(c).nuisance_base(val, Extension())
                row.update(core._agreement(c, fa, cal, val, bv, opt))
            agreement_tested_by_diagnosis = len(fits) >= 2 and row.get("agreement") is not None
        finally:
            core.fit_cause = orig
        if len(fits) < 2:
            out.append({"cause": c, **{k: row.get(k) for k in ("gain_pct", "effect_significant", "agreement_reason")}, "failed": True,
                        "failure": "no validation fit"})
            continue
        fb, cb, bb = fits[1]
        sa, ea = _sigma(fa, ca, ba) if sigma else ({}, "not computed (--no-sigma)")
        sb, eb = _sigma(fb, cb, bb) if sigma else ({}, "not computed (--no-sigma)")
        out.append({"cause": c, "parameters": fa.parameters, "validation_fit_parameters": fb.parameters,
                    "sigma_a": sa, "sigma_b": sb, "sigma_error": (ea, eb),
                    # what the scenario tells the diagnosis (the sleeper-passing lines n·v/s) and
                    # each fit's record: speed [m/s], window [s]
                    "sleeper_spacing_m": float(ca.recs[0].fw.p.s),
                    "speeds_m_s": [float(ca.speed), float(cb.speed)],
                    "durations_s": [(ca.i1 - ca.i0) / float(ca.recs[0].fs), (cb.i1 - cb.i0) / float(cb.recs[0].fs)],
                    "agreement_tested_by_diagnosis": agreement_tested_by_diagnosis,
                    "seconds": time.perf_counter() - t0,
                    **{k: row.get(k) for k in ("gain_pct", "other_gain_pct", "calibration_gain_pct", "min_gain_pct",
                                               "effect_significant", "validation_fit_significant", "agreement",
                                               "agreement_reason", "claimed", "claim_basis", "other_view_used")}})
    return out


def distance(c: str, r: dict) -> tuple[float, float | None]:
    """(relative or absolute difference of the key parameter, in units of the combined 1σ)."""
    k = KEY[c]
    a, b = r["parameters"][k], r["validation_fit_parameters"][k]
    d = abs(a - b) if c == "speed_error" else abs(math.log(a / b)) if c != "corrugation" else abs(a - b) / (0.5 * (a + b))
    sa, sb = r["sigma_a"].get(k), r["sigma_b"].get(k)
    s = None
    if sa and sb:
        s = abs(a - b) / math.hypot(sa, sb)
    return d, s


def report(out: Path) -> str:
    lines = []
    by = {}
    for f in sorted(out.glob("t-*.json")):
        d = json.loads(f.read_text())
        for r in d["rows"]:
            by.setdefault(r["cause"], []).append((d, r))
    for c, grp in by.items():
        lines += [f"## {c}", "", "| case | present | fit cal / val | effect cal / val | gain [%] | other [%] | |Δ| | |Δ|/σ | σ cal / val | agree (current) | claimed (basis) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for d, r in sorted(grp, key=lambda t: (c not in t[0]["causes"], t[0]["id"])):
            if r.get("failed"):
                lines.append(f"| {d['id']} | {int(c in d['causes'])} | failed: {r.get('failure')} |")
                continue
            k = KEY[c]
            dd, s = distance(c, r)
            sa, sb = r["sigma_a"].get(k), r["sigma_b"].get(k)
            lines.append(f"| {d['id']} | {int(c in d['causes'])} | {r['parameters'][k]:.4g} / {r['validation_fit_parameters'][k]:.4g} "
                         f"| {int(bool(r['effect_significant']))} / {int(bool(r['validation_fit_significant']))} "
                         f"| {r['gain_pct']:.1f} | {r['other_gain_pct']:.1f} | {dd:.4f} | {'–' if s is None else f'{s:.1f}'} "
                         f"| {'–' if sa is None else f'{sa:.3g}'} / {'–' if sb is None else f'{sb:.3g}'} "
                         f"| {int(bool(r['agreement']))} | {int(bool(r['claimed']))} ({r['claim_basis']}) |")
        lines.append("")
    return "\n".join(lines)


def _pitch(lam: float) -> str:
    """Grassie & Kalousek 1993's ranges: short-pitch 25–80 mm, long-pitch 100–300 mm."""
    return "short" if 0.025 <= lam <= 0.080 else "long" if 0.100 <= lam <= 0.300 else "neither"


def harmonic_offset(lam: float, s: float, v: float, T: float) -> tuple[int, float, float, float]:
    """(n, offset, resolution, chance) of a corrugation wavelength against the sleeper-passing
    lines λ_n = s/n (passing frequency n·v/s): the nearest harmonic n, λ/λ_n − 1, the fit's
    Rayleigh resolution 1/(f_c·T) relative (f_c = v/λ; not finer than the fine scan's
    CORRUGATION_SCAN_REL), and the fraction of wavelengths near λ that lie within ± that
    resolution of some harmonic (2·res·n: neighbouring harmonics are 1/n apart relative), i.e.
    how often a wavelength drawn at random would look as close."""
    from solvers.diagnosis.causes.corrugation import CORRUGATION_SCAN_REL
    n = max(int(round(s / lam)), 1)
    off = lam / (s / n) - 1.0
    res = max(1.0 / ((v / lam) * T), CORRUGATION_SCAN_REL)
    return n, off, res, min(2.0 * res * n, 1.0)


def harmonics_report(out: Path) -> str:
    """The corrugation fits against the sleeper-passing lines s/n of the scenario's spacing."""
    lines = ["| case | present | s [m] | v cal / val [m/s] | λ cal / val [mm] | pitch | n cal / val | λ/(s/n) − 1 cal / val [%] "
             "| resolution cal / val [%] | chance cal / val | effect cal / val | gain [%] | agree |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    rows = []
    for f in sorted(out.glob("t-*.json")):
        d = json.loads(f.read_text())
        for r in d["rows"]:
            if r["cause"] == "corrugation" and not r.get("failed") and "sleeper_spacing_m" in r:
                rows.append((d, r))
    for d, r in sorted(rows, key=lambda t: ("corrugation" not in t[0]["causes"], t[0]["id"])):
        s = r["sleeper_spacing_m"]
        la, lb = r["parameters"]["wavelength_m"], r["validation_fit_parameters"]["wavelength_m"]
        ha = harmonic_offset(la, s, r["speeds_m_s"][0], r["durations_s"][0])
        hb = harmonic_offset(lb, s, r["speeds_m_s"][1], r["durations_s"][1])
        lines.append(f"| {d['id']} | {int('corrugation' in d['causes'])} | {s:.3g} | {r['speeds_m_s'][0]:.2f} / {r['speeds_m_s'][1]:.2f} "
                     f"| {1e3 * la:.2f} / {1e3 * lb:.2f} | {_pitch(la)} / {_pitch(lb)} | {ha[0]} / {hb[0]} "
                     f"| {100 * ha[1]:+.2f} / {100 * hb[1]:+.2f} | {100 * ha[2]:.2f} / {100 * hb[2]:.2f} "
                     f"| {ha[3]:.2f} / {hb[3]:.2f} | {int(bool(r['effect_significant']))} / {int(bool(r['validation_fit_significant']))} "
                     f"| {r['gain_pct']:.1f} | {int(bool(r['agreement']))} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="t-", help="tuning case ids or prefixes, comma-separated")
    ap.add_argument("--causes", default="speed_error,corrugation,layer_damping")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--report", action="store_true", help="only print the table from what ran")
    ap.add_argument("--no-sigma", action="store_true", help="skip the 1-σ (the slowest part; the |Δ|/σ column stays empty)")
    ap.add_argument("--harmonics", action="store_true", help="print the corrugation fits against the sleeper-passing lines s/n")
    a = ap.parse_args(argv)
    if not a.report:
        if any(not p.strip().startswith("t-") for p in a.only.split(",") if p.strip()):
            ap.error("only tuning cases (t-…): the held-out sets are not for tuning")
        causes = [c.strip() for c in a.causes.split(",") if c.strip()]
        a.out.mkdir(parents=True, exist_ok=True)
        # in the order given (the prefixes' order), each prefix's cases by speed band index
        prefixes = [q.strip() for q in a.only.split(",") if q.strip()]
        cases = sorted(seeds.select(a.only, "t"), key=lambda c: (next(i for i, q in enumerate(prefixes) if c.id.startswith(q)),
                                                                int(c.id.rsplit("-", 1)[1]), c.id))
        for case in cases:
            f = a.out / f"{case.id}.json"
            if f.is_file():
                continue
            t0 = time.perf_counter()
            rows = rows_of(generate.generate_case(case), causes, sigma=not a.no_sigma)
            f.write_text(json.dumps({"id": case.id, "causes": list(case.causes), "band": case.band,
                                     "survey": case.survey, "rows": rows}, indent=1, default=str))
            print(f"{case.id}: {time.perf_counter() - t0:.0f} s", flush=True)
    print(report(a.out))
    if a.harmonics:
        print(harmonics_report(a.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
