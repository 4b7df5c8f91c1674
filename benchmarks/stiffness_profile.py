"""The stiffness objective along the factor on world 2's seen cases, with and without each nuisance
(docs/diagnosis_world2.md, "Stiff ballast, traced"), round 0, flag set survey, no diagnosis run.

    nice -n 5 .venv/bin/python benchmarks/stiffness_profile.py profile v-foundation_stiffness-0,z-none-0
    nice -n 5 .venv/bin/python benchmarks/stiffness_profile.py null z-none,a-none,z-layer_damping

``profile``: per factor of GRID on both passages, the band-level misfit with the nominal mass and
with the mass fitted there, without the partner's roughness shape, with the roughness frozen at
its nominal fit (one free dB offset), the band-level sleeper/rail ratio and the H1 ratio; then the
diagnosis' own fit. ``null``: the two quantities the ratio claim reads — the band-level ratio
factor (FoundationStiffness.ratio_factor) and the H1 seat factor with the damping free
(layer_damping.transfer_fit) — on both passages. One JSON line per case. Only the seen sets.
"""
from __future__ import annotations

import json
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np

from benchmarks.bench_diagnosis_world2 import diagnosis_input
from solvers.diagnosis import context as C
from solvers.diagnosis.causes import layer_damping as LD
from solvers.diagnosis.causes.base import FactorCause
from solvers.diagnosis.causes.foundation_stiffness import CAUSE as FS
from solvers.diagnosis.context import (
    _band_terms,
    fit_roughness,
    make_contexts,
    misfit,
    split_data,
)
from solvers.diagnosis.model import S_WHITE, Extension
from solvers.diagnosis.nuisance import fit_unsprung, unsprung_base
from tests.diagnosis.world2 import generate, seeds

GRID = [0.5, 0.7, 0.85, 1.0, 1.2, 1.45, 1.75, 2.1, 2.5]


def frozen(ctx, ext, rf0) -> float:
    """Band-level misfit with the roughness spectrum frozen at ``rf0`` and one free dB offset."""
    Lm, Lmod = [], []
    for r, S in zip(ctx.recs, rf0["S_band"]):
        Pm, Pd, Pw = _band_terms(r, ctx, ext)
        Lm.append(10 * np.log10(Pm))
        Lmod.append(10 * np.log10(Pd + Pw * S / S_WHITE))
    d = np.concatenate(Lm) - np.concatenate(Lmod)
    d = d - np.median(d)
    c = C.SPECTRUM_HUBER_DB
    return float(np.sqrt(np.mean(2 * c * c * (np.sqrt(1 + (d / c) ** 2) - 1))))


def profile(cal, val) -> dict:
    res = {}
    for lab, ctx in (("cal", cal), ("val", val)):
        rf0 = fit_roughness(ctx, Extension())
        Jt = LD.transfer_objective(ctx, Extension())
        rows = []
        for K in GRID:
            e = Extension(ballast_factor=K)
            u = fit_unsprung(ctx, e, "spectrum")
            rows.append({"K": K, "spec_u1": misfit(ctx, e, "spectrum"), "u": u,
                         "spec_ufit": misfit(ctx, replace(e, unsprung_factor=u), "spectrum"),
                         "spec_nopartner": float(np.sqrt(np.mean(np.concatenate(fit_roughness(ctx, e, use_partner=False)["resid"]) ** 2))),
                         "frozen_rough": frozen(ctx, e, rf0),
                         "transfer_bands": misfit(ctx, e, "transfer") if C.channel_pair(ctx.recs) else None,
                         "transfer_H1": Jt((K, 1.0)) if Jt else None})
        res[lab] = rows
    b = unsprung_base(cal, Extension(), "spectrum")
    old = FactorCause.fit(FS, cal, b, {})       # the band-level fit (mass, factor, mass, factor)
    new = FS.fit(cal, b, {})
    res["fit_band_levels"] = {"K": old.parameters[FS.param], "u": old.ext.unsprung_factor}
    res["fit"] = {"K": new.parameters[FS.param], "u": new.ext.unsprung_factor}
    return res


def null(cal, val) -> dict:
    out = {"ratio_cal": FS.ratio_factor(cal, Extension()), "ratio_val": FS.ratio_factor(val, Extension())}
    out["h1_cal"], out["h1_val"] = LD.transfer_fit(cal, Extension()), LD.transfer_fit(val, Extension())
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2 or argv[0] not in ("profile", "null"):
        print(__doc__.splitlines()[0], "\nusage: stiffness_profile.py profile|null IDS", file=sys.stderr)
        return 2
    if any(not p.strip().startswith(seeds.SEEN_PREFIXES) for p in argv[1].split(",") if p.strip()):
        print(f"only the tuning and seen sets ({', '.join(seeds.SEEN_PREFIXES)})", file=sys.stderr)
        return 2
    for case in seeds.select(argv[1]):
        t0 = time.perf_counter()
        _, per = make_contexts(diagnosis_input(generate.generate_case(case), "survey"))
        cal, val, _ = split_data(per)
        res = (profile if argv[0] == "profile" else null)(cal, val)
        res.update(truth=seeds.draw(case)["effects"].get("ballast_factor", 1.0), s=time.perf_counter() - t0)
        print(json.dumps({case.id: res}, default=float), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
