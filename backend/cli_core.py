"""The shared core of the ``trackvib`` subcommands: the user-error type, scenario loading with
field-naming messages, result output and the progress printer.

``backend.cli`` (the parser) and the subcommand modules (``import_cli``, ``diagnose_cli``,
``hammer_cli``, ``service_cli``) all import from here, so no subcommand imports the parser
that imports it (tests/test_import_cycles.py).
"""
from __future__ import annotations

import csv
import json
import sys
import time
import warnings
from pathlib import Path

from pydantic import ValidationError


class UserError(Exception):
    """Bad input: printed as one clear message, exit code 2."""


def _analysis_kinds() -> set[str]:
    from solvers.config import analysis_kinds
    return set(analysis_kinds())


def load_plugins() -> list[str]:
    """The analysis plug-ins every subcommand knows: ``trackvib.analyses`` entry points and
    ``TRACKVIB_ANALYSIS_MODULES`` (the service's setting), so ``trackvib run``, ``schema`` and
    ``metrics`` accept and list their kinds as the service does (docs/plugins.md)."""
    from backend.core.settings import Settings
    from solvers.run import load_plugins as load
    try:
        modules = Settings().analysis_modules
    except ValidationError as exc:
        e = exc.errors()[0]
        raise UserError(f"TRACKVIB_{'_'.join(str(p) for p in e['loc']).upper()}: {e['msg']}") from None
    try:
        return load(modules, builtin=False)
    except ImportError as exc:
        raise UserError(f"analysis plug-in: {exc} (TRACKVIB_ANALYSIS_MODULES or a trackvib.analyses entry point)") from None


def format_validation_error(exc: ValidationError, prefix: str = "") -> str:
    lines = []
    kinds = _analysis_kinds()
    for e in exc.errors():
        parts = [str(p) for p in e["loc"] if not str(p).startswith("function-")]
        # pydantic names the union member ("analysis.rig.alpha"): the field is analysis.alpha
        parts = [p for i, p in enumerate(parts) if not (i > 0 and parts[i - 1] == "analysis" and p in kinds)]
        loc = ".".join(parts)
        msg = e["msg"].removeprefix("Value error, ")
        lines.append(f"  {prefix}{loc}: {msg}" + (f" (got {e['input']!r})" if not isinstance(e.get("input"), (dict, list)) and "input" in e else ""))
    return "invalid scenario:\n" + "\n".join(lines)


def load_scenario(path: str | None = None, preset: str | None = None):
    from solvers.config import Scenario
    from solvers.presets import get_preset

    if preset:
        try:
            return get_preset(preset)
        except KeyError as exc:
            raise UserError(str(exc.args[0])) from None
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{path}: no such scenario file")
    try:
        data = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise UserError(f"{path}: not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    if isinstance(data, dict) and "preset" in data and "track" not in data:
        base = load_scenario(preset=data.pop("preset"))
        from solvers.config import with_changes
        try:
            return with_changes(base, data.get("changes", {}))
        except ValidationError as exc:
            raise UserError(f"{path}: " + format_validation_error(exc)) from None
        except ValueError as exc:
            raise UserError(f"{path}: {exc}") from None
    try:
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always", DeprecationWarning)
            sc = Scenario.model_validate(data)
    except ValidationError as exc:
        raise UserError(f"{path}: " + format_validation_error(exc)) from None
    for w in seen:  # e.g. a rail profile written with x/z: it loads, and the user learns the new names
        if issubclass(w.category, DeprecationWarning):
            print(f"trackvib: warning: {path}: {w.message}", file=sys.stderr)
    return sc


def write_outputs(result, out: Path, html: bool = True) -> list[Path]:
    """result.json (manifest) + arrays.npz + one CSV per abscissa + report.html."""
    out.mkdir(parents=True, exist_ok=True)
    result.save(out)
    written = [out / "manifest.json", out / "arrays.npz"]
    (out / "result.json").write_text(json.dumps(result.manifest(), indent=1, allow_nan=True))
    written.append(out / "result.json")
    by_axis: dict[str, list] = {}
    for s in result.series:
        if s.axis and s.name in result.arrays:
            by_axis.setdefault(s.axis, []).append(s)
    for axis, metas in by_axis.items():
        ax = result.arrays[axis]
        cols = [m for m in metas if result.arrays[m.name].shape == ax.shape]
        if not cols:
            continue
        axmeta = next((s for s in result.series if s.name == axis), None)
        p = out / f"{axis}.csv"
        with p.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow([f"{axis} [{axmeta.unit if axmeta else ''}]"] + [f"{m.name} [{m.unit}]" for m in cols])
            for i in range(ax.size):
                w.writerow([f"{ax[i]:.9g}"] + [f"{result.arrays[m.name][i]:.9g}" for m in cols])
        written.append(p)
    if html:
        from backend.report import render_html
        (out / "report.html").write_text(render_html(result))
        written.append(out / "report.html")
    return written


def _progress_printer(quiet: bool):
    last = [0.0]

    def cb(f, msg):
        now = time.monotonic()
        if not quiet and (now - last[0] > 0.5 or f >= 1):
            print(f"  {100 * f:5.1f} %  {msg}", file=sys.stderr)
            last[0] = now
    return cb


def print_diagnosis(d, warns=(), n_findings: int = 6) -> None:
    """The typed diagnosis report (:class:`solvers.diagnosis_report.DiagnosisReport`) in a few
    lines: verdict and headline, its reasons, the causes, the first candidates with their
    fitted parameters (units from the names) and validated gains, the warnings."""
    if d is None:
        print("  no diagnosis report in this result")
        return
    print(f"  verdict: {d.verdict} — {d.headline}")
    for why in d.verdict_reasons:
        print(f"    because {why}")
    print(f"  cause(s): {', '.join(d.causes)}")
    for row in d.findings[:n_findings]:
        state = (f"FAILED ({row.failure})" if row.failed else
                 f"claimed on {row.claim_basis}" if row.claimed and row.claim_basis else f"claimed={row.claimed}")
        if row.agreement is not None and not row.failed:
            state += f", two fits {'agree' if row.agreement else 'disagree'}"
        if row.bound_test.startswith("not claimed"):
            state += ", refused: a key parameter at its search bound"
        gain = "–" if row.gain_pct is None else f"{row.gain_pct:.1f}"
        params = ", ".join(f"{p.name} = {p.value:.4g}" if isinstance(p.value, float) else f"{p.name} = {p.value}"
                           for p in row.parameter_table)
        print(f"  {row.cause:<22} {state}  validated gain {gain} % (threshold {row.min_gain_pct:g} %)"
              + (f"  [{params}]" if params else ""))
    for w in warns:
        print(f"  warning: {w}")
