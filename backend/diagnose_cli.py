"""``trackvib diagnose``: measured passages + nominal scenario → named cause, extended model, gain.

    trackvib diagnose --scenario nominal.json p1.csv p2.csv --speed 6.9 --speed 8.3 --out diag/

Each measurement file is one passage (every channel named after a scenario sensor, units in
the file); ``--speed`` gives each passage's reported speed [m/s] in the same order,
``--first-axle`` the wheel-detector time [s] of the first axle (optional, per passage),
``--survey`` a rail survey (chainage and elevation, any spacing; once for all passages or once
per passage; ``--survey-datum``/``--survey-direction``/``--survey-positive`` place it), and
``--option KEY=VALUE`` / ``--options FILE`` every diagnosis option the API takes.
Exit codes: 0 done (whatever the verdict), 2 bad input (the message names it).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from backend.cli_core import UserError, _progress_printer, load_scenario, print_diagnosis, write_outputs


def _read(path: str, unit: str | None, mapping: dict | None = None):
    from backend.io import read_measurement
    from solvers.timeseries import MeasurementError
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{path}: no such measurement file")
    try:
        return read_measurement(p.read_bytes(), p.name, unit=unit, **(mapping or {}))
    except (MeasurementError, ValueError) as exc:
        raise UserError(str(exc)) from None


def cmd_diagnose(args) -> int:
    from pydantic import ValidationError

    from solvers.diagnosis import diagnose
    nominal = load_scenario(args.scenario, args.preset)
    if not args.files:
        raise UserError("give at least one measured passage file")
    if len(args.speed) != len(args.files):
        raise UserError(f"--speed: give one reported speed [m/s] per passage file "
                        f"({len(args.files)} files, {len(args.speed)} speeds)")
    first = args.first_axle or []
    if first and len(first) != len(args.files):
        raise UserError("--first-axle: give one time [s] per passage file, or none")
    surveys = _surveys(args, len(args.files))
    options = _options(args)
    from backend.import_cli import mapping_from_args
    mapping = mapping_from_args(args)
    passages = []
    for i, f in enumerate(args.files):
        recs = _read(f, args.unit, mapping)
        if args.channel:
            recs = [r.model_copy(update={"channel": args.channel}) for r in recs[:1]]
        passages.append({"records": recs, "reported_speed": args.speed[i],
                         "first_axle_time": first[i] if first else None, "rail_profile": surveys[i]})
    t0 = time.perf_counter()
    try:
        result = diagnose(nominal, passages, progress=_progress_printer(args.quiet), options=options)
    except ValidationError as exc:
        from backend.cli_core import format_validation_error
        raise UserError(format_validation_error(exc).replace("invalid scenario", "invalid diagnosis input")) from None
    except ValueError as exc:
        raise UserError(str(exc)) from None
    out = Path(args.out)
    write_outputs(result, out)
    print(f"diagnosis in {time.perf_counter() - t0:.1f} s → {out}/")
    print_diagnosis(result.diagnosis, result.warnings)
    if result.diagnosis is not None:
        (out / "extended_scenario.json").write_text(json.dumps(result.diagnosis.extended_scenario, indent=1))
        print(f"  extended scenario: {out / 'extended_scenario.json'}")
    return 0


def _surveys(args, n_files: int) -> list:
    """Rail surveys per passage as MeasuredPassage.rail_profile dicts (or None).

    ``--survey FILE`` once (every passage) or once per passage file; ``--profile`` is the
    older name. The survey's positions are chainages: ``--survey-datum`` is the chainage of the
    scenario's origin (x = 0, the reference sleeper), ``--survey-direction`` whether chainage
    increases (default) or decreases in the direction of travel; ``--survey-positive`` says
    whether the file's elevation is positive up (default) or down (dips positive).
    """
    files = list(args.survey or []) + ([args.profile] if args.profile else [])
    if not files:
        return [None] * n_files
    if len(files) not in (1, n_files):
        raise UserError(f"--survey: give one survey for every passage or one per passage file "
                        f"({n_files} files, {len(files)} surveys)")
    if len(files) == 1:
        files = files * n_files

    def per(name, values, default):
        v = values if isinstance(values, list) else ([values] if values is not None else [])
        if not v:
            return [default] * n_files
        if len(v) not in (1, n_files):
            raise UserError(f"--{name}: give one value for every passage or one per passage file "
                            f"({n_files} files, {len(v)} values)")
        return v * n_files if len(v) == 1 else v

    datums = per("survey-datum", args.survey_datum, 0.0)
    signs = per("survey-positive", args.survey_positive, "up")
    from backend.io import read_profile
    from solvers.timeseries import MeasurementError
    out, cache = [], {}
    for f, datum, positive in zip(files, datums, signs):
        sign = -1.0 if positive == "down" else 1.0
        key = (f, datum, positive)
        if key not in cache:
            pp = Path(f)
            if not pp.is_file():
                raise UserError(f"--survey {f}: no such survey file")
            try:
                prof = read_profile(pp.read_bytes(), pp.name, unit=args.survey_unit,
                                    position_column=args.survey_position_column,
                                    elevation_column=args.survey_elevation_column)
            except (MeasurementError, ValueError) as exc:
                raise UserError(f"--survey {f}: {exc}") from None
            import numpy as np
            x = np.asarray(prof.position, float) - datum
            if args.survey_direction == "decreasing":
                x = -x
            z = sign * np.asarray(prof.elevation, float)
            order = np.argsort(x)
            cache[key] = {"position": [float(v) for v in x[order]], "elevation": [float(v) for v in z[order]]}
        out.append(cache[key])
    return out


def _options(args):
    """DiagnosisOptions from ``--options FILE`` (JSON) and ``--option KEY=VALUE`` (repeatable;
    VALUE is JSON where it parses, e.g. ``causes=["wheel_flat","rail_joint"]`` (or
    ``causes=wheel_flat,rail_joint``),
    ``min_gain_pct.corrugation=15``)."""
    from pydantic import ValidationError

    from solvers.diagnosis import DiagnosisOptions
    d: dict = {}
    if args.options:
        pp = Path(args.options)
        if not pp.is_file():
            raise UserError(f"--options {args.options}: no such file")
        try:
            d = json.loads(pp.read_text())
        except json.JSONDecodeError as exc:
            raise UserError(f"--options {args.options}: not JSON ({exc})") from None
        if not isinstance(d, dict):
            raise UserError(f"--options {args.options}: must hold a JSON object of diagnosis options")
    for item in args.option or []:
        if "=" not in item:
            raise UserError(f"--option {item!r}: write KEY=VALUE, e.g. f_max=800")
        key, val = item.split("=", 1)
        try:
            v = json.loads(val)
        except json.JSONDecodeError:
            v = val
        if key == "causes" and isinstance(v, str):
            v = [c.strip() for c in v.split(",") if c.strip()]     # causes=wheel_flat,rail_joint
        if key.startswith("min_gain_pct."):
            d.setdefault("min_gain_pct", dict(DiagnosisOptions().min_gain_pct))[key.split(".", 1)[1]] = v
        else:
            d[key] = v
    try:
        return DiagnosisOptions.model_validate(d)
    except ValidationError as exc:
        errs = "; ".join(f"options.{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors())
        raise UserError(f"invalid diagnosis options: {errs}") from None


def add_commands(sub) -> None:
    sp = sub.add_parser("diagnose", help="diagnose measured passages against a nominal scenario")
    sp.add_argument("files", nargs="*", help="measured passage files (CSV, MAT, UFF58, TDMS, WAV, HDF5)")
    sp.add_argument("--scenario", help="nominal scenario JSON")
    sp.add_argument("--preset", help="nominal scenario from a preset")
    sp.add_argument("--speed", type=float, action="append", default=[], help="reported speed [m/s], once per file")
    sp.add_argument("--first-axle", type=float, action="append", help="first-axle time [s], once per file")
    sp.add_argument("--survey", action="append", help="rail survey file (chainage, elevation; units from the header, e.g. chainage_m, elevation_mm): once for every passage or once per file, in order")
    sp.add_argument("--profile", help="older name of --survey (one survey for every passage)")
    sp.add_argument("--survey-datum", type=float, action="append", help="survey chainage [m] of the scenario's origin x = 0 (the reference sleeper): once for all surveys or once per survey; default 0")
    sp.add_argument("--survey-direction", choices=("increasing", "decreasing"), default="increasing", help="chainage increases or decreases in the direction of travel")
    sp.add_argument("--survey-positive", choices=("up", "down"), action="append", help="the survey's elevation is positive up (default) or down (dips positive): once for all or once per survey")
    sp.add_argument("--survey-unit", help="elevation unit when the survey's header states none (m, mm, um)")
    sp.add_argument("--survey-position-column", help="the survey's chainage column, when its name does not say")
    sp.add_argument("--survey-elevation-column", help="the survey's elevation column, when its name does not say")
    sp.add_argument("--option", action="append", metavar="KEY=VALUE", help="a diagnosis option (f_min, f_max, causes, max_causes, min_gain_pct.CAUSE), repeatable")
    sp.add_argument("--options", help="JSON file of diagnosis options (as the API's analysis.options)")
    sp.add_argument("--unit", help="unit of files that carry none (e.g. g, m/s^2)")
    sp.add_argument("--channel", help="rename the (single) channel of every file to this sensor name")
    from backend.import_cli import add_mapping_args
    add_mapping_args(sp)  # --map COLUMN=SENSOR, --unit-of, --sign, --time-column (every file)
    sp.add_argument("--out", default="diagnosis", help="output folder")
    sp.add_argument("--quiet", action="store_true")
    sp.set_defaults(func=cmd_diagnose)
