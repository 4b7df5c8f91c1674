"""The ``trackvib`` command line.

    trackvib presets                         list the presets
    trackvib run SCENARIO.json --out DIR     run a scenario (or --preset NAME)
    trackvib validate [--json] [IDS...]      the verification table; non-zero exit on failure
    trackvib schema                          print the scenario JSON Schema
    trackvib inspect FILE [--map COL=CH ...]  how a measurement file's columns are read
    trackvib diagnose ...                    diagnose measured passages (see --help)
    trackvib serve | submit | users | jobs   the service (backend.service_cli)

Exit codes: 0 success, 1 a failed case/job/gate, 2 bad input (the message names the field).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from pydantic import ValidationError

from backend.cli_core import (
    UserError,
    _progress_printer,
    format_validation_error,
    load_plugins,
    load_scenario,
    print_diagnosis,
    write_outputs,
)


def cmd_presets(args) -> int:
    from solvers.presets import list_presets
    rows = list_presets()
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        w = max(len(r["name"]) for r in rows)
        for r in rows:
            print(f"{r['name']:<{w}}  {r['analysis']:<12} {r['title']}")
    return 0


def cmd_run(args) -> int:
    from solvers.run import run
    if not args.scenario and not args.preset:
        raise UserError("give a scenario file or --preset NAME (see 'trackvib presets')")
    sc = load_scenario(args.scenario, args.preset)
    if args.analysis:
        from solvers.config import Scenario
        data = sc.model_dump(mode="json")
        data["analysis"] = {"kind": args.analysis}
        try:
            sc = Scenario.model_validate(data)
        except ValidationError as exc:
            raise UserError(format_validation_error(exc)) from None
    t0 = time.perf_counter()
    try:
        result = run(sc, _progress_printer(args.quiet))
    except ValueError as exc:
        raise UserError(str(exc)) from None
    dt = time.perf_counter() - t0
    out = Path(args.out)
    files = write_outputs(result, out, html=not args.no_html)
    print(f"{sc.name}: {result.kind} in {dt:.2f} s → {out}/")
    for k, v in list(result.metrics.items())[:40]:
        print(f"  {k:<48} {v:.6g}")
    if result.diagnosis is not None:
        print_diagnosis(result.diagnosis)
    for w in result.warnings:
        print(f"  warning: {w}")
    if not args.quiet:
        print("wrote " + ", ".join(p.name for p in files))
    return 0


def cmd_validate(args) -> int:
    from solvers.validation import run_all
    try:
        rows = run_all(args.ids or None)
    except KeyError as exc:
        raise UserError(str(exc.args[0])) from None
    if args.json:
        print(json.dumps(rows, indent=1, allow_nan=True, default=str))
    else:
        w = max(len(r["id"]) for r in rows) + 1
        print(f"{'case':<{w}} {'computed':>12} {'reference':>12} {'error':>10} {'tol':>9}  {'status':<17} source")
        for r in rows:
            print(f"{r['id']:<{w}} {r['computed']:>12.5g} {r['reference']:>12.5g} {r['error']:>10.3g} "
                  f"{r['tolerance']:>9.3g}  {r['status']:<17} {r['source']}")
            if r.get("exception"):
                print(f"    error: {r['exception']}")
            if r["status"] != "pass" and r.get("known_discrepancy"):
                print(f"    why: {r['known_discrepancy']}")
        n_pass = sum(r["status"] == "pass" for r in rows)
        n_known = sum(r["status"] == "known-discrepancy" for r in rows)
        n_fail = len(rows) - n_pass - n_known
        print(f"{n_pass} passed, {n_fail} failed" + (f", {n_known} known discrepancies (not reproduced; reasons above)" if n_known else ""))
    return 0 if all(r["ok"] for r in rows) else 1


def cmd_schema(args) -> int:
    from solvers.config import scenario_schema
    print(json.dumps(scenario_schema(), indent=1))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="trackvib", description="Railway track-vibration assessment")
    sub = p.add_subparsers(dest="command", required=True)
    sp = sub.add_parser("presets", help="list the presets")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_presets)
    sp = sub.add_parser("run", help="run a scenario file or a preset and write JSON, CSV and HTML")
    sp.add_argument("scenario", nargs="?", help="scenario JSON file")
    sp.add_argument("--preset", help="preset name instead of a file")
    sp.add_argument("--analysis", help="override the analysis kind (passage, time_domain, receptance, hammer, laser_scan, rig, vehicle_dynamics)")
    sp.add_argument("--out", default="out", help="output folder (default: out)")
    sp.add_argument("--no-html", action="store_true")
    sp.add_argument("--quiet", action="store_true")
    sp.set_defaults(func=cmd_run)
    sp = sub.add_parser("validate", help="run the verification cases and print the table")
    sp.add_argument("ids", nargs="*", help="case ids (default: all)")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_validate)
    sp = sub.add_parser("schema", help="print the scenario JSON Schema")
    sp.set_defaults(func=cmd_schema)
    from backend.import_cli import add_commands as add_inspect
    add_inspect(sub)
    try:
        from backend.diagnose_cli import add_commands as add_diagnose
        add_diagnose(sub)
    except ModuleNotFoundError as exc:
        if exc.name != "backend.diagnose_cli":
            raise
    from backend.hammer_cli import add_commands as add_hammer
    add_hammer(sub)   # hammer, decay and laser
    try:
        from backend.service_cli import add_commands
        add_commands(sub)
    except ModuleNotFoundError as exc:
        if exc.name != "backend.service_cli":
            raise
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        load_plugins()
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"trackvib: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("trackvib: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
