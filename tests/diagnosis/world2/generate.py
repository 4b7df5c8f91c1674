"""Generate world-2 cases as a measurement campaign hands them over (cached).

    python -m tests.diagnosis.world2.generate --only t- --jobs 1
    python -m tests.diagnosis.world2.generate --only h-wheel_flat-0
    python -m tests.diagnosis.world2.generate --list

Each case is a folder ``~/.cache/trackvib/world2/<id>-<key>/`` (``TRACKVIB_WORLD2_CACHE``
overrides the root; ``key`` hashes this package's source, ``solvers/track``'s source and the
case) holding:

* ``nominal.json`` — the scenario the user believes in (``solvers.config.Scenario``);
* ``p1.csv``, ``p2.csv`` — accelerograms, header ``time_s,sleeper_accel_<unit>,rail_accel_<unit>``
  (unit ``m_s2`` or ``g``; each channel's sign convention in case.json);
* ``survey_p1.csv``, ``survey_p2.csv`` — trolley surveys ``chainage_m,elevation_mm`` (half the cases have none);
* ``case.json`` — files, reported speed per passage, first-axle time (when a wheel detector
  exists), each survey's file, datum (the sensor's chainage in that survey) and sign;
* ``truth.json`` — hidden from the diagnosis: the label, the causes and their parameters.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from . import chain, seeds
from . import world as w

HERE = Path(__file__).resolve().parent
TRACK_SRC = HERE.parents[2] / "solvers" / "track"


def cache_root() -> Path:
    return Path(os.environ.get("TRACKVIB_WORLD2_CACHE", Path.home() / ".cache" / "trackvib" / "world2"))


def source_hash() -> str:
    h = hashlib.sha256()
    for p in sorted(HERE.glob("*.py")) + sorted(TRACK_SRC.glob("*.py")):
        if p.name.startswith("test_"):
            continue
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def case_dir(case: seeds.Case) -> Path:
    key = hashlib.sha256((source_hash() + seeds.spec_json(case)).encode()).hexdigest()[:12]
    return cache_root() / f"{case.id}-{key}"


def generate_case(case: seeds.Case, force: bool = False) -> Path:
    """Write the case's files (unless cached); return its folder."""
    d = case_dir(case)
    if (d / "truth.json").is_file() and not force:
        return d
    t0 = time.perf_counter()
    tmp = d.with_name(d.name + f".tmp{os.getpid()}")
    tmp.mkdir(parents=True, exist_ok=True)
    dr = seeds.draw(case)
    eff = w.Effects(**dr["effects"])
    site = w.make_site(dr["site_seed"], eff)
    fs = dr["fs"]
    sf = eff.speed_factor
    reported = [round(v / sf, 2) for v in dr["true_speeds"]]
    passages, sims = [], []
    for i, (v, cons) in enumerate(zip(dr["true_speeds"], dr["consists"])):
        pseed = dr["site_seed"] + 1000 * (i + 1)
        r = w.simulate_passage(site, v, cons, fs, pseed)
        recs, rinfo = chain.record(r["acc"], r["dt"], r["m"], fs, eff, pseed, w.T_CROP)
        t_first = r["t_first"] - w.T_CROP
        fname = f"p{i + 1}.csv"
        write_record(tmp / fname, recs, fs, dr["unit"], dr["positive"])
        entry = {"file": fname, "reported_speed_m_s": reported[i],
                 "first_axle_time_s": (round(t_first + float(np.random.default_rng(pseed).normal(0, 1e-3)), 4)
                                       if dr["detector"] else None),
                 "survey": None}
        sinfo = None
        if case.survey:
            c, mm, sinfo = chain.survey(site, dr["sensor_chainage_m"], dr["survey_positive"], pseed,
                                        chainage_shift=dr["chainage_shift_m"][i])
            sname = f"survey_p{i + 1}.csv"
            (tmp / sname).write_text("chainage_m,elevation_mm\n" + "\n".join(f"{a:.2f},{b:.2f}" for a, b in zip(c, mm)) + "\n")
            datum = round(sinfo["sensor_chainage_in_survey_m"] + float(np.random.default_rng(pseed + 5).normal(0, 0.02)), 2)
            entry["survey"] = {"file": sname, "datum_m": datum, "positive": dr["survey_positive"]}
        passages.append(entry)
        sims.append({"true_speed_m_s": v, "true_first_axle_time_s": t_first, "record": rinfo, "survey": sinfo,
                     **{k: val for k, val in r["info"].items()}})
    nominal = w.st.nominal_scenario(reported[0], fs)
    (tmp / "nominal.json").write_text(nominal.model_dump_json(indent=1))
    channels = {ch: {"sensor": ch, "column": f"{ch}_{dr['unit']}", "unit": "g" if dr["unit"] == "g" else "m/s^2",
                     "positive": dr["positive"][ch]} for ch in ("sleeper_accel", "rail_accel")}
    case_json = {
        "id": case.id,
        "nominal": "nominal.json",
        "sensor_chainage_m": dr["sensor_chainage_m"],
        "channels": channels,
        "passages": passages,
        "notes": "accelerations as recorded (each channel's sign in 'channels'); surveys in the trolley's own chainage, "
                 "'datum_m' = the sensor's (scenario x = 0) chainage in that survey, elevation positive as 'positive' says",
    }
    (tmp / "case.json").write_text(json.dumps(case_json, indent=1))
    truth = dict(dr["truth"])
    if "hanging_sleeper" in truth:
        truth["hanging_sleeper"]["gap_m"] = sims[0]["hanging_gap_m"]
    if "rail_joint" in truth:
        truth["rail_joint"]["joint_positions_m"] = [float(p) for p in site.joint_positions
                                                     if -60 <= p <= 60]
    (tmp / "truth.json").write_text(json.dumps({
        "id": case.id, "label": case.label, "causes": list(case.causes), "parameters": truth,
        "spec": case.spec(), "draw": dr, "site": {"level_offset_db": site.level_offset_db},
        "passages": sims, "seconds": time.perf_counter() - t0}, indent=1, default=float))
    if d.exists():
        import shutil
        shutil.rmtree(d)
    tmp.rename(d)
    return d


def write_record(path: Path, recs: dict, fs: float, unit: str, positive: dict):
    chans = ["sleeper_accel", "rail_accel"]
    scale = 1 / 9.80665 if unit == "g" else 1.0
    cols = [recs[c] * scale * (1 if positive[c] == "up" else -1) for c in chans]
    n = min(c.size for c in cols)
    t = np.arange(n) / fs
    arr = np.column_stack([t] + [c[:n] for c in cols])
    header = "time_s," + ",".join(f"{c}_{unit}" for c in chans)
    np.savetxt(path, arr, delimiter=",", header=header, comments="", fmt=["%.6f", "%.7g", "%.7g"])


def _one(cid: str) -> tuple[str, float, str]:
    t = time.perf_counter()
    d = generate_case(seeds.BY_ID[cid])
    return cid, time.perf_counter() - t, str(d)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.diagnosis.world2.generate", description=__doc__.split("\n")[0])
    ap.add_argument("--only", help="case id or id prefix (e.g. 'h-', 't-wheel_flat')")
    ap.add_argument("--set", choices=list(seeds.SETS), help="; ".join(f"{k}: {v}" for k, v in seeds.SETS.items()))
    ap.add_argument("--jobs", type=int, default=1, help="parallel processes (the machine is shared: keep 1)")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    ap.add_argument("--force", action="store_true", help="regenerate even when cached")
    a = ap.parse_args(argv)
    cs = seeds.select(a.only, a.set)
    if not cs:
        print(f"no case matches --only {a.only!r} --set {a.set!r}", file=sys.stderr)
        return 2
    if a.list:
        for c in cs:
            print(f"{c.id:<28} {c.label:<40} band={c.band:<5} survey={c.survey}")
        return 0
    if a.force:
        for c in cs:
            generate_case(c, force=True)
        return 0
    ids = [c.id for c in cs]
    if a.jobs > 1:
        from multiprocessing import Pool
        with Pool(a.jobs) as pool:
            res = pool.map(_one, ids)
    else:
        res = [_one(i) for i in ids]
    for cid, s, d in res:
        print(f"{cid:<28} {s:7.1f} s  {d}")
    print(f"{len(res)} case(s), {sum(r[1] for r in res):.1f} s in all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
