"""Delimited text (CSV/TXT) measurements and rail profiles.

Layout understood::

    # unit: g                    <- optional comment lines: unit, quantity, fs [Hz], t0 [s]
    # fs: 2048
    time [s], a1 [g], a2 (m/s^2) <- header: "name [unit]" or "name (unit)"
    0.0, 0.01, 0.02
    ...

* Units in the header: ``name [unit]``, ``name (unit)``, or a unit suffix of the name as
  engineers write them: ``time_s``, ``t_ms``, ``x_m``, ``z_mm``, ``disp_um``, ``v_mm_s``,
  ``sleeper_accel_m_s2``, ``a_m_s_2``, ``acc_ms2``, ``rail_acc_g``, ``force_kn``
  (:func:`suffix_unit`); the channel is then the name without the suffix
  (``sleeper_accel``). A ``units`` mapping corrects a guessed suffix.
* A time column is ``time_column``, else one named ``t``/``time`` (or containing "time"), else
  the one column whose unit is a time unit; in s, ms or us. Without one the sample rate comes
  from a ``# fs:`` line or the ``fs`` argument.
* A ``# unit:`` line gives the unit of every channel whose header has none.
* ``columns`` renames columns to channels (or drops them), ``sign`` flips channels; problems
  are reported at the column they concern (:func:`preview_csv` lists them all).
* Delimiter: tab, semicolon, comma or whitespace, sniffed from the first lines; with tab,
  semicolon or whitespace a decimal comma (``0,25``) is accepted.
* Profiles: a position column (``position``/``distance``/``chainage``/``x``) in m, mm or km
  and one elevation column in a length unit.

Nothing is evaluated: every field goes through ``float()``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from solvers.timeseries import (
    MeasurementError,
    ProcessingStep,
    RailProfile,
    Source,
    UnitError,
    parse_unit,
)

from ._common import (
    ReadOptions,
    charge,
    fail,
    fs_from_time,
    make_series,
    resolve_fs,
    sign_step,
)

FORMAT = "csv"

_TIME_UNITS = {"s": 1.0, "sec": 1.0, "second": 1.0, "seconds": 1.0, "ms": 1e-3, "msec": 1e-3,
               "us": 1e-6, "µs": 1e-6, "μs": 1e-6, "min": 60.0}
_POSITION_UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "km": 1e3}
_COMMENT = ("#", "%", "//")
_HEADER_FIELD = re.compile(r"^\s*(?P<name>.*?)\s*(?:[\[(](?P<unit>[^\])]*)[\])])?\s*$")
_WS_HEADER_TOKEN = re.compile(r"[^\s\[(]+(?:\s*[\[(][^\])]*[\])])?|[\[(][^\])]*[\])]")
_META = re.compile(r"^\s*(?P<key>[A-Za-z_][A-Za-z0-9_ ]*?)\s*[:=]\s*(?P<val>.*?)\s*$")


def _decode(data: bytes) -> str | None:
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):  # UTF-16 with its byte-order mark (Excel's "Unicode text")
        try:
            return data.decode("utf-16")
        except UnicodeDecodeError:
            return data[: len(data) - len(data) % 2].decode("utf-16", "replace")  # a cut head: detection only
    if b"\x00" in data[:4096]:
        return None
    for enc in ("utf-8-sig", "cp1252", "latin-1"):
        try:
            return data.decode(enc)
        except UnicodeDecodeError:
            continue
    return None  # pragma: no cover - latin-1 decodes anything


def is_csv(path_or_bytes) -> bool:
    """True if the start of the file is text with at least one line that has numbers."""
    from ._common import head_of

    head = head_of(path_or_bytes)
    text = _decode(head)
    if text is None or not text.strip():
        return False
    for line in text.splitlines()[:200]:
        s = line.strip()
        if not s or s.startswith(_COMMENT):
            continue
        fields = re.split(r"[,;\t ]+", s)
        if any(_is_number(f) for f in fields):
            return True
    return False


def _is_number(s: str) -> bool:
    try:
        float(s.replace(",", "."))
        return True
    except ValueError:
        return False



class _Table:
    """A parsed delimited table: header fields, numeric columns, comment metadata.

    A field that is not a number is NaN in ``columns`` and the first such problem of each
    column is in ``problems`` (a column the caller drops may hold text).
    """

    def __init__(self, headers, names, units, columns, meta, first_line):
        self.headers: list[str] = headers  # header fields as written (quotes stripped)
        self.names: list[str] = names  # without a bracketed unit
        self.units: list[str | None] = units  # bracketed unit
        self.columns: list[np.ndarray] = columns
        self.meta: dict[str, str] = meta
        self.first_line: int = first_line  # 1-based file line of the first data row
        self.problems: list[str | None] = [None] * len(names)
        self.lines: list[int] = []
        self.resolution: list[float] = []
        self.delimiter: str | None = None
        self.decimal_comma = False
        self.has_header = False
        self.raw_rows: list[list[str]] = []


def _sniff(lines: list[str]) -> str | None:
    for d in ("\t", ";", ","):
        counts = {len(_split(line, d)) for line in lines}
        if len(counts) == 1 and counts.pop() > 1:
            return d
    counts = {len(line.split()) for line in lines[1:]} if len(lines) > 1 else set()
    if len(counts) == 1 and counts.pop() > 1:
        return " "
    for d in ("\t", ";", ","):  # inconsistent rows: still the delimiter that appears
        if any(d in line for line in lines):
            return d
    return " " if any(len(line.split()) > 1 for line in lines) else None


def _split(line: str, d: str | None) -> list[str]:
    if d is None:
        return [line.strip()]
    if d == " ":
        return line.split()
    return [f.strip().strip('"').strip("'").strip() for f in line.rstrip().split(d)]


def _parse_table(data: bytes, opts: ReadOptions, preview_rows: int = 0) -> _Table:
    text = _decode(data)
    if text is None:
        raise fail(opts, "not a text file (binary content); supported text layout: a header "
                         "'time [s], a [g]' and one row per sample")
    meta: dict[str, str] = {}
    body: list[tuple[int, str]] = []
    for i, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith(_COMMENT):
            m = _META.match(s.lstrip("#%/ "))
            if m:
                meta[m["key"].strip().lower().replace(" ", "_")] = m["val"]
            continue
        body.append((i, line))
    if not body:
        raise fail(opts, "no data rows (only comments or empty lines)")
    probe = [ln for _, ln in body[:21]]
    delim = _sniff(probe)
    head_fields = _split(body[0][1], delim)
    has_header = not all(_is_number(f) for f in head_fields if f)
    if has_header and delim == " ":
        head_fields = _WS_HEADER_TOKEN.findall(body[0][1])
    while len(head_fields) > 1 and head_fields[-1] == "":
        head_fields = head_fields[:-1]  # trailing delimiter(s) on the header
    rows = body[1:] if has_header else body
    if has_header:
        headers, names, units = [], [], []
        for f in head_fields:
            h = f.strip().strip('"').strip("'").strip()
            m = _HEADER_FIELD.match(h)
            name = (m["name"] if m else h).strip()
            unit = m["unit"].strip() if m and m["unit"] is not None else None
            names.append(name or f"column{len(names) + 1}")
            headers.append(h or names[-1])
            units.append(unit or None)
    else:
        n = len(head_fields)
        names, units = [f"ch{k + 1}" for k in range(n)], [None] * n
        headers = list(names)
    ncol = len(names)
    if len(set(names)) != ncol:
        dup = next(n for n in names if names.count(n) > 1)
        raise fail(opts, f"header: column name {dup!r} appears twice")
    decimal_comma = delim in ("\t", ";", " ") and any(
        "," in f for _, ln in rows[:20] for f in _split(ln, delim))
    charge(opts, len(rows) * ncol, f"{len(rows)} rows × {ncol} columns")
    values = np.empty((len(rows), ncol))
    problems: list[str | None] = [None] * ncol
    raw_rows: list[list[str]] = []
    for r, (lineno, line) in enumerate(rows):
        fields = _split(line, delim)
        while len(fields) > ncol and fields[-1] == "":
            fields = fields[:-1]  # trailing delimiter
        if len(fields) != ncol:
            raise fail(opts, f"line {lineno}: {len(fields)} values but the header has {ncol} "
                             f"columns ({', '.join(names)}); columns must all have the same "
                             "length")
        if r < preview_rows:
            raw_rows.append(list(fields))
        for c, f in enumerate(fields):
            if decimal_comma:
                f = f.replace(",", ".")
            try:
                values[r, c] = float(f)
            except ValueError:
                values[r, c] = np.nan
                if problems[c] is None:
                    problems[c] = (
                        f"line {lineno}, column {names[c]!r}: empty value; columns must all "
                        "have the same length" if f == "" else
                        f"line {lineno}, column {names[c]!r}: {f[:40]!r} is not a number")
    first_line = rows[0][0] if rows else body[0][0] + 1
    for c in range(ncol):
        if problems[c] is not None:
            continue
        bad = ~np.isfinite(values[:, c])
        if bad.any():
            r = int(np.flatnonzero(bad)[0])
            problems[c] = (f"line {rows[r][0]}, column {names[c]!r}: {values[r, c]!r} "
                           "(NaN/inf) in the data; remove or fill the gap first")
    tab = _Table(headers, names, units, [values[:, c] for c in range(ncol)], meta, first_line)
    tab.problems = problems
    tab.lines = [ln for ln, _ in rows]
    tab.delimiter, tab.decimal_comma, tab.has_header = delim, decimal_comma, has_header
    tab.raw_rows = raw_rows
    # finest last digit written (writers that drop trailing zeros print "0.0" for 0.000000);
    # each probe row split once (splitting it again per column was quadratic in the columns:
    # 15 minutes for a 20 000-column file)
    probe = [_split(ln, delim) for _, ln in rows[:50] + rows[-50:]]
    tab.resolution = [min((_last_digit(f[c], decimal_comma) for f in probe), default=0.0)
                      for c in range(ncol)]
    return tab


_NUM = re.compile(r"^[+-]?\d*(?:\.(\d*))?(?:[eE]([+-]?\d+))?$")


def _last_digit(field: str, decimal_comma: bool) -> float:
    """Value of one unit in the last written digit of a number ("0.00125" -> 1e-5)."""
    f = field.strip().replace(",", ".") if decimal_comma else field.strip()
    m = _NUM.match(f)
    if not m:
        return 0.0
    decimals = len(m.group(1) or "")
    exp = int(m.group(2) or 0)
    return 10.0 ** (exp - decimals)


# --------------------------------------------------------------------------------------
# Units written as a suffix of the column name
# --------------------------------------------------------------------------------------
_LENGTH_TOKENS = {"m": "m", "mm": "mm", "cm": "cm", "um": "um", "µm": "um", "μm": "um",
                  "nm": "nm", "km": "km"}
#: One-token suffixes -> unit. Deliberately short: inch, foot, mil, gal and the like are left
#: out (``ballast_in`` is more likely "inner" than inches); write those in brackets.
_SINGLE_SUFFIX = {
    **_LENGTH_TOKENS, "micron": "um",
    "s": "s", "ms": "ms", "us": "us", "µs": "us", "μs": "us",
    "g": "g", "mg": "mg",
    "n": "N", "kn": "kN",
    "mps": "m/s", "mmps": "mm/s", "kmh": "km/h", "kph": "km/h",
    "mps2": "m/s^2", "ms2": "m/s^2", "mmps2": "mm/s^2", "mms2": "mm/s^2",
}
_SQUARED = ("s2", "ss", "s^2", "s²")


def suffix_unit(name: str) -> tuple[str, str] | None:
    """Split a unit written as the suffix of a column name: ``(name, unit)`` or None.

    ``"sleeper_accel_m_s2"`` -> ``("sleeper_accel", "m/s^2")``; ``"time_s"`` -> ``("time",
    "s")``; ``"t_ms"`` -> ``("t", "ms")``; ``"rail_acc_g"`` -> ``("rail_acc", "g")``;
    ``"v_mm_s"`` -> ``("v", "mm/s")``; ``"z_mm"``, ``"disp_um"``, ``"a_m_s_2"``,
    ``"acc_ms2"``, ``"speed_km_h"``, ``"force_kn"``. The longest suffix (up to three
    ``_``-separated tokens) that spells a unit wins; at least one token stays as the name.
    Case-insensitive (``_G``, ``_kN``); a token ``ms`` alone is milliseconds, ``m_s`` metres
    per second.
    """
    tokens = name.strip().split("_")
    for k in (3, 2, 1):
        if len(tokens) <= k or not all(tokens[-k:]) or not any(tokens[:-k]):
            continue
        t = [x.lower() for x in tokens[-k:]]
        unit = None
        if k == 3:
            a, b, c = t
            if a in _LENGTH_TOKENS and b == "s" and c == "2":
                unit = f"{_LENGTH_TOKENS[a]}/s^2"
            elif a in _LENGTH_TOKENS and b == "per" and c in ("s", *_SQUARED):
                unit = f"{_LENGTH_TOKENS[a]}/s" + ("^2" if c != "s" else "")
        elif k == 2:
            a, b = t
            if a in _LENGTH_TOKENS and b == "s":
                unit = f"{_LENGTH_TOKENS[a]}/s"
            elif a in _LENGTH_TOKENS and b in _SQUARED:
                unit = f"{_LENGTH_TOKENS[a]}/s^2"
            elif (a, b) == ("km", "h"):
                unit = "km/h"
        else:
            (a,) = t
            unit = _SINGLE_SUFFIX.get(a)
            if unit is None and "/" in a:
                try:
                    q, canon, _ = parse_unit(tokens[-1], None)
                except UnitError:
                    canon = None
                if canon is not None and canon in _SUFFIX_CANONICAL:
                    unit = canon
        if unit is not None:
            return "_".join(tokens[:-k]), unit
    return None


_SUFFIX_CANONICAL = set(_SINGLE_SUFFIX.values()) | {
    f"{u}/s" for u in set(_LENGTH_TOKENS.values())} | {
    f"{u}/s^2" for u in set(_LENGTH_TOKENS.values())} | {"km/h"}


def _time_scale(unit: str | None) -> float | None:
    if unit is None:
        return None
    return _TIME_UNITS.get(unit.strip()) or _TIME_UNITS.get(unit.strip().lower())


def _same_unit(a: str, b: str) -> bool:
    ta, tb = _time_scale(a), _time_scale(b)
    if ta is not None or tb is not None:
        return ta == tb
    try:
        return parse_unit(a, None)[1:] == parse_unit(b, None)[1:]
    except UnitError:
        return a.strip() == b.strip()


def _is_time(name: str) -> bool:
    n = name.strip().lower()
    return n in ("t", "time") or "time" in n


def _is_position(name: str) -> bool:
    n = name.strip().lower()
    return n in ("x", "s") or any(k in n for k in ("position", "distance", "chainage"))


def _meta_float(opts: ReadOptions, meta: dict[str, str], keys: tuple[str, ...]) -> float | None:
    for k in keys:
        if k in meta:
            v = re.sub(r"\s*\[?(hz|s)\]?\s*$", "", meta[k].strip(), flags=re.IGNORECASE)
            try:
                return float(v.replace(",", "."))
            except ValueError:
                raise fail(opts, f"comment line '# {k}: {meta[k]}': not a number") from None
    return None


# --------------------------------------------------------------------------------------
# The column plan: what each column is, its unit and where the unit came from, its problem
# --------------------------------------------------------------------------------------
@dataclass
class Column:
    """One column of a delimited file as the reader understands it (see :func:`preview_csv`).

    ``role``: ``"time"``, ``"channel"``, ``"position"``, ``"elevation"`` or ``"ignored"``.
    ``unit_source``: ``"header"`` (brackets), ``"suffix"`` (of the name), ``"mapping"`` (the
    ``units`` option), ``"comment"`` (a ``# unit:`` line), ``"declared"`` (the ``unit``
    argument) or None. ``problem``: why the column cannot be read as it is (None if it can).
    """

    index: int
    header: str
    name: str  # header without a bracketed unit (the name messages quote)
    base: str  # name without a unit suffix (the default channel name)
    unit: str | None = None
    unit_source: str | None = None
    role: str = "channel"
    channel: str | None = None
    quantity: str | None = None
    sign: int | None = None
    problem: str | None = None
    unit_problem: bool = False  # the problem is about a unit (UnitError), not the data
    suffix: str | None = None  # the unit read from the name's suffix, if any

    def keys(self) -> list[str]:
        return list(dict.fromkeys([self.header, self.name, self.base]))

    def fault(self, msg: str, unit: bool = False) -> None:
        if self.problem is None:
            self.problem, self.unit_problem = msg, unit

    def as_dict(self) -> dict:
        return {"index": self.index, "header": self.header, "name": self.name,
                "unit": self.unit, "unit_source": self.unit_source, "role": self.role,
                "channel": self.channel, "quantity": self.quantity, "sign": self.sign,
                "problem": self.problem}


@dataclass
class Plan:
    columns: list[Column]
    file_problems: list[tuple[str, bool]] = field(default_factory=list)  # (message, unit?)
    fs: float | None = None
    t0: float = 0.0
    time: Column | None = None
    position_scale: float = 1.0
    z_factor: float = 1.0

    def used(self, channel: str | None = None) -> list[Column]:
        """The columns a read needs: time/position/elevation, and the chosen channels."""
        out = [c for c in self.columns if c.role in ("time", "position", "elevation")]
        chans = [c for c in self.columns if c.role == "channel"]
        if channel is not None:
            exact = [c for c in chans if c.channel == channel]
            chans = exact or [c for c in chans if channel in c.keys()]
        return out + chans

    def raise_first(self, opts: ReadOptions, channel: str | None = None) -> None:
        for msg, unit in self.file_problems:
            raise (UnitError(f"{opts.filename}: {msg}") if unit else fail(opts, msg))
        cols = self.used(channel)
        for c in sorted(cols, key=lambda c: c.role == "channel"):  # time first, then channels
            if c.problem:
                raise (UnitError(f"{opts.filename}: {c.problem}") if c.unit_problem
                       else fail(opts, c.problem))


def _columns_of(tab: _Table) -> list[Column]:
    cols = []
    for i, (h, n, u) in enumerate(zip(tab.headers, tab.names, tab.units)):
        col = Column(index=i, header=h, name=n, base=n)
        if u is not None:
            col.unit, col.unit_source = u, "header"
        elif tab.has_header:
            sp = suffix_unit(n)
            if sp is not None:
                col.base, col.suffix = sp
                col.unit, col.unit_source = col.suffix, "suffix"
        if tab.problems[i]:
            col.fault(tab.problems[i])
        cols.append(col)
    return cols


def _resolve_key(option: str, key: str, cols: list[Column]) -> Column:
    for attr in ("header", "name", "base"):
        hit = [c for c in cols if getattr(c, attr) == key]
        if len(hit) == 1:
            return hit[0]
        if len(hit) > 1:
            raise MeasurementError(f"{option}: {key!r} is ambiguous: columns "
                                   f"{', '.join(repr(c.header) for c in hit)}; use the header "
                                   "as written")
    have = ", ".join(repr(c.header) for c in cols)
    raise MeasurementError(f"{option}: no column {key!r} in the file; its columns are {have}")


def _mapped(opts: ReadOptions, cols: list[Column], plan: Plan) -> dict[str, dict[int, object]]:
    """Per option, column index -> value; unknown keys go to plan.file_problems."""
    out: dict[str, dict[int, object]] = {"columns": {}, "units": {}}
    for option in ("columns", "units"):
        for k, v in (getattr(opts, option) or {}).items():
            try:
                out[option][_resolve_key(option, k, cols).index] = v
            except MeasurementError as exc:
                plan.file_problems.append((str(exc), False))
    return out


def _apply_units(opts: ReadOptions, cols: list[Column], units: dict[int, object],
                 meta_unit: str | None) -> None:
    for c in cols:
        if c.index in units:
            u = str(units[c.index])
            if c.unit_source == "header" and not _same_unit(u, c.unit):
                c.fault(f"column {c.name!r}: units maps it to {u!r} but the header declares "
                        f"{c.unit!r}; drop the mapping or fix the header")
                continue
            if c.suffix is not None and not _same_unit(u, c.suffix):
                c.base, c.suffix = c.name, None  # the suffix was not a unit after all
            c.unit, c.unit_source = u, "mapping"
        elif c.unit is None and meta_unit:
            c.unit, c.unit_source = meta_unit.strip(), "comment"
        elif c.unit is None and opts.unit:
            c.unit, c.unit_source = opts.unit, "declared"


def plan_measurement(tab: _Table, opts: ReadOptions) -> Plan:
    """Assign every column a role, a unit and its problem for a measurement read."""
    cols = _columns_of(tab)
    plan = Plan(columns=cols)
    if opts.position_column or opts.elevation_column:
        plan.file_problems.append(("position_column/elevation_column: only rail profiles have "
                                   "them; use time_column for a measurement", False))
    mp = _mapped(opts, cols, plan)
    meta_unit = tab.meta.get("unit") or tab.meta.get("units")
    meta_q = tab.meta.get("quantity")
    if meta_q is not None and meta_q.strip().lower() not in ("acceleration", "velocity",
                                                             "displacement", "force"):
        plan.file_problems.append((f"comment line '# quantity: {meta_q}': unknown quantity",
                                   False))
        meta_q = None
    meta_q = meta_q.strip().lower() if meta_q else None
    _apply_units(opts, cols, mp["units"], meta_unit)
    dropped = {i for i, v in mp["columns"].items() if v is None}
    named = {i for i, v in mp["columns"].items() if v is not None}
    for c in cols:
        if c.index in dropped:
            c.role = "ignored"
    # the time column
    t: Column | None = None
    if opts.time_column:
        try:
            t = _resolve_key("time_column", opts.time_column, cols)
        except MeasurementError as exc:
            plan.file_problems.append((str(exc), False))
    else:
        live = [c for c in cols if c.index not in dropped and c.index not in named]
        t = next((c for c in live if _is_time(c.name) or _is_time(c.base)), None)
        if t is None:
            timed = [c for c in live if c.unit_source in ("header", "suffix", "mapping")
                     and _time_scale(c.unit) is not None]
            t = timed[0] if timed else None
    if t is not None:
        t.role, t.channel, t.sign = "time", None, None
        plan.time = t
        if t.unit_source not in ("header", "suffix", "mapping"):
            t.unit, t.unit_source = None, None
            t.fault(f"column {t.name!r}: the time unit is missing; write it in the header, "
                    f"e.g. '{t.name} [s]' or '{t.name} [ms]' (or '{t.name}_s'), or give it "
                    f"with units={{{t.name!r}: 's'}}", unit=True)
        elif _time_scale(t.unit) is None:
            t.fault(f"column {t.name!r}: unknown time unit {t.unit!r}; use one of "
                    f"{', '.join(sorted(_TIME_UNITS))}", unit=True)
        elif t.problem is None:
            scale = _time_scale(t.unit)
            try:
                plan.fs, plan.t0 = fs_from_time(
                    tab.columns[t.index] * scale, opts.replace(filename=""),
                    f"column {t.name!r}", lines=tab.lines,
                    resolution=tab.resolution[t.index] * scale)
            except MeasurementError as exc:
                t.fault(str(exc).removeprefix(": "))
    # the sample rate
    t0_meta = None
    try:
        t0_meta = _meta_float(opts, tab.meta, ("t0", "start_time"))
        fs_meta = _meta_float(opts, tab.meta, ("fs", "sample_rate", "sampling_rate",
                                               "sampling_frequency"))
    except MeasurementError as exc:
        plan.file_problems.append((str(exc).removeprefix(f"{opts.filename}: "), False))
        fs_meta = None
    if t is None:
        plan.t0 = t0_meta or 0.0
        plan.fs = fs_meta
    elif plan.fs is not None and fs_meta is not None and abs(fs_meta - plan.fs) > 0.01 * plan.fs:
        t.fault(f"'# fs: {fs_meta:g}' disagrees with the time column ({plan.fs:g} Hz)")
    if t is None or plan.fs is not None:
        try:
            plan.fs = resolve_fs(opts.replace(filename=""), plan.fs, "file")
        except MeasurementError as exc:
            plan.file_problems.append((str(exc).removeprefix(": "), False))
            plan.fs = None
    # the channels
    taken: dict[str, Column] = {}
    for c in cols:
        if c.role != "channel":
            continue
        c.channel = str(mp["columns"][c.index]) if c.index in named else c.base
        if c.channel in taken:
            c.fault(f"column {c.name!r}: channel name {c.channel!r} is already given to column "
                    f"{taken[c.channel].name!r}; map one of them to another name with columns")
        taken.setdefault(c.channel, c)
        _check_channel_unit(c, opts, meta_unit, meta_q, t)
    # signs: keyed by channel name or column
    for k, v in (opts.sign or {}).items():
        hit = [c for c in cols if c.role == "channel" and c.channel == k]
        if not hit:
            try:
                col = _resolve_key("sign", k, cols)
            except MeasurementError as exc:
                plan.file_problems.append((str(exc).replace(
                    "its columns are", "its channels and columns are"), False))
                continue
            if col.role != "channel":
                plan.file_problems.append((f"sign: column {col.name!r} is the {col.role} "
                                           "column, not a channel", False))
                continue
            hit = [col]
        hit[0].sign = int(v)
    if not any(c.role == "channel" for c in cols):
        plan.file_problems.append(("only a time column; no data channel" if t is not None else
                                   "no data channel (every column is dropped)", False))
    return plan


def _check_channel_unit(c: Column, opts: ReadOptions, meta_unit: str | None,
                        meta_q: str | None, t: Column | None) -> None:
    label = f"column {c.name!r}"
    hint = f"give it with units={{{c.name!r}: 'g'}}"
    if c.unit_source == "header" and opts.unit and not _same_unit(opts.unit, c.unit):
        c.fault(f"{label}: unit={opts.unit!r} was passed but the file declares {c.unit!r}; "
                "drop the argument or fix the file")
        return
    if c.unit_source == "suffix":
        declared = meta_unit or opts.unit
        if declared and not _same_unit(declared, c.unit):
            src = f"'# unit: {meta_unit}'" if meta_unit else f"unit={opts.unit!r}"
            c.fault(f"{label}: its name ends in the unit {c.unit!r} but {src} declares "
                    f"{declared.strip()!r}; give this column's unit with "
                    f"units={{{c.name!r}: '...'}}", unit=True)
            return
    if c.unit is None:
        try:
            parse_unit(None, opts.quantity)
        except UnitError as exc:
            c.fault(f"{label}: {exc}, or {hint}", unit=True)
        return
    if _time_scale(c.unit) is not None:
        if t is not None:
            c.fault(f"{label}: unit {c.unit!r} is a time unit but {t.name!r} is the time "
                    f"column; drop it with columns={{{c.name!r}: None}} (null in JSON) or "
                    "choose it with time_column", unit=True)
        else:
            c.fault(f"{label}: unit {c.unit!r} is a time unit; choose the time column with "
                    "time_column", unit=True)
        return
    origin = " (read from the name's suffix)" if c.unit_source == "suffix" else ""
    try:
        q, _canon, _f = parse_unit(c.unit, None)
    except UnitError as exc:
        c.fault(f"{label}: {exc}", unit=True)
        return
    c.quantity = q
    if meta_q is not None and meta_q != q:
        c.fault(f"{label}: the file says the quantity is {meta_q!r} but its unit {c.unit!r} "
                f"is a {q} unit", unit=True)
    elif opts.quantity is not None and opts.quantity != q:
        c.fault(f"{label}: unit {c.unit!r}{origin} is a {q} unit but quantity="
                f"{opts.quantity!r} was requested; pass quantity={q!r} (or None to take each "
                f"channel's quantity from its unit), or correct it with "
                f"units={{{c.name!r}: '...'}}", unit=True)


def read_csv(data: bytes, opts: ReadOptions) -> list:
    """Read a delimited-text measurement; one :class:`TimeSeries` per data column."""
    tab = _parse_table(data, opts)
    plan = plan_measurement(tab, opts)
    plan.raise_first(opts, opts.channel)
    chans = plan.used(opts.channel)
    chans = [c for c in chans if c.role == "channel"]
    if not chans:
        have = ", ".join(repr(c.channel) for c in plan.columns if c.role == "channel")
        raise fail(opts, f"channel {opts.channel!r} not found; the file has "
                         f"{have or 'no data channel'}")
    bare = opts.replace(unit=None, units=None)  # units resolved by the plan
    out = []
    for c in chans:
        steps = None
        if c.channel != c.base or c.unit_source not in ("header", None):
            steps = [ProcessingStep(name="map_column", parameters={
                "column": c.header, "channel": c.channel, "unit": c.unit,
                "unit_source": c.unit_source})]
        out.append(make_series(
            bare, FORMAT, c.channel, tab.columns[c.index], c.unit, plan.fs, plan.t0,
            quantity_in_file=c.quantity if tab.meta.get("quantity") else None,
            extra_steps=steps, label=f"column {c.name!r}", sign=c.sign))
    return out


# --------------------------------------------------------------------------------------
# Rail profiles
# --------------------------------------------------------------------------------------
def plan_profile(tab: _Table, opts: ReadOptions) -> Plan:
    """Assign the position and elevation columns of a rail profile, their units, problems."""
    cols = _columns_of(tab)
    plan = Plan(columns=cols)
    if opts.time_column:
        plan.file_problems.append(("time_column: a rail profile has no time column; use "
                                   "position_column", False))
    mp = _mapped(opts, cols, plan)
    for c in cols:
        c.channel = None
    meta_unit = tab.meta.get("unit")
    dropped = {i for i, v in mp["columns"].items() if v is None}
    for c in cols:
        c.role = "ignored" if c.index in dropped else "other"
    for c in cols:  # positions: their own unit only
        if c.index in mp["units"]:
            u = str(mp["units"][c.index])
            if c.unit_source == "header" and not _same_unit(u, c.unit):
                c.fault(f"column {c.name!r}: units maps it to {u!r} but the header declares "
                        f"{c.unit!r}; drop the mapping or fix the header")
            else:
                if c.suffix is not None and not _same_unit(u, c.suffix):
                    c.base, c.suffix = c.name, None
                c.unit, c.unit_source = u, "mapping"
    live = [c for c in cols if c.role != "ignored"]
    p: Column | None = None
    if opts.position_column:
        try:
            p = _resolve_key("position_column", opts.position_column, cols)
        except MeasurementError as exc:
            plan.file_problems.append((str(exc), False))
    else:
        p = next((c for c in live if _is_position(c.name) or _is_position(c.base)), None)
        if p is None:
            plan.file_problems.append((
                f"no position column; name one 'position [m]' or 'x_m', or choose it with "
                f"position_column (found {', '.join(repr(c.header) for c in cols)})", False))
    z: Column | None = None
    if opts.elevation_column:
        try:
            z = _resolve_key("elevation_column", opts.elevation_column, cols)
        except MeasurementError as exc:
            plan.file_problems.append((str(exc), False))
    elif p is not None:
        others = [c for c in live if c is not p]
        if len(others) != 1:
            plan.file_problems.append((
                f"a profile needs exactly one elevation column besides {p.name!r}; found "
                f"{len(others)}" + (f" ({', '.join(repr(c.header) for c in others)}); choose "
                                    "it with elevation_column or drop the others with "
                                    "columns={'name': None}" if others else ""), False))
        else:
            z = others[0]
    for c in cols:
        if c.role == "other":
            c.role = "ignored"
    if p is not None:
        p.role = "position"
        if p.unit is None:
            p.fault(f"column {p.name!r}: the position unit is missing; write '{p.name} [m]' "
                    f"or '{p.name} [mm]' (or '{p.name}_m'), or give it with "
                    f"units={{{p.name!r}: 'm'}}", unit=True)
        else:
            scale = _POSITION_UNITS.get(p.unit.strip()) or _POSITION_UNITS.get(
                p.unit.strip().lower())
            if scale is None:
                p.fault(f"column {p.name!r}: unknown position unit {p.unit!r}; use one of "
                        f"{', '.join(_POSITION_UNITS)}", unit=True)
            else:
                plan.position_scale = scale
                x = tab.columns[p.index] * scale
                if x.size < 2:
                    p.fault(f"column {p.name!r}: at least 2 points are needed, got {x.size}")
                elif p.problem is None and (np.diff(x) <= 0).any():
                    r = int(np.flatnonzero(np.diff(x) <= 0)[0]) + 1
                    p.fault(f"column {p.name!r}: positions must be strictly increasing; line "
                            f"{tab.lines[r]} does not exceed the line before")
    if z is not None and z is not p:
        z.role = "elevation"
        if z.index not in mp["units"]:
            if z.unit is None and meta_unit:
                z.unit, z.unit_source = meta_unit.strip(), "comment"
            if z.unit is not None and opts.unit is not None and not _same_unit(z.unit,
                                                                                 opts.unit):
                z.fault(f"column {z.name!r}: unit={opts.unit!r} was passed but the file "
                        f"declares {z.unit!r}")
            elif z.unit is None and opts.unit:
                z.unit, z.unit_source = opts.unit, "declared"
        try:
            _, _canon, plan.z_factor = parse_unit(z.unit, "displacement")
            z.quantity = "displacement"
        except UnitError as exc:
            z.fault(f"column {z.name!r}: {exc}", unit=True)
    for k, v in (opts.sign or {}).items():
        try:
            col = _resolve_key("sign", k, cols)
        except MeasurementError as exc:
            plan.file_problems.append((str(exc), False))
            continue
        if col is not z:
            plan.file_problems.append((f"sign: only the elevation column can be flipped, not "
                                       f"{col.name!r}", False))
            continue
        col.sign = int(v)
    return plan


def read_profile_csv(data: bytes, filename: str, *, unit: str | None = None,
                     opts: ReadOptions | None = None) -> RailProfile:
    """Read a rail profile: a position column and one elevation column, both lengths."""
    opts = (opts or ReadOptions(filename=filename)).replace(
        filename=filename, unit=unit if unit is not None else (opts.unit if opts else None),
        quantity="displacement")
    tab = _parse_table(data, opts)
    plan = plan_profile(tab, opts)
    plan.raise_first(opts)
    p = next(c for c in plan.columns if c.role == "position")
    z = next(c for c in plan.columns if c.role == "elevation")
    x = tab.columns[p.index] * plan.position_scale
    sign = z.sign or 1
    history = [ProcessingStep(name="read", parameters={"format": FORMAT, "file": filename,
                                                        "column": z.name}),
               ProcessingStep(name="convert_to_si", parameters={
                   "from_unit": z.unit, "to_unit": "m", "factor": plan.z_factor,
                   "position_factor": plan.position_scale})]
    if z.unit_source not in ("header", None) or p.unit_source not in ("header", None):
        history.insert(1, ProcessingStep(name="map_column", parameters={
            "position_column": p.header, "position_unit": p.unit,
            "position_unit_source": p.unit_source, "elevation_column": z.header,
            "elevation_unit": z.unit, "elevation_unit_source": z.unit_source}))
    if z.sign is not None:
        history.append(sign_step(z.sign))
    src = Source(file_name=filename, format=FORMAT, original_unit=z.unit,
                 conversion_factor=plan.z_factor, history=history)
    try:
        return RailProfile(position=x, elevation=tab.columns[z.index] * plan.z_factor * sign, source=src)
    except ValueError as exc:  # pydantic ValidationError is a ValueError
        raise MeasurementError(f"{filename}: {exc}") from None


# --------------------------------------------------------------------------------------
# Preview for the import step
# --------------------------------------------------------------------------------------
_DELIMITER_NAMES = {",": "comma", ";": "semicolon", "\t": "tab", " ": "whitespace",
                    None: "none (one column)"}


def preview_csv(data: bytes, opts: ReadOptions, kind: str = "measurement",
                rows: int = 10) -> dict:
    """What :func:`read_csv` (or :func:`read_profile_csv`) would make of a file, column by column.

    Returns a JSON-able dict: ``format``, ``delimiter``, ``decimal_comma``, ``header`` (True
    if the first row names the columns), ``meta`` (comment lines), ``n_rows``, ``rows`` (the
    first ``rows`` rows as written), ``columns`` (one :class:`Column` dict each: header, name,
    guessed role and unit with its source, channel, quantity, sign, problem), ``fs`` [Hz],
    ``t0`` [s], ``duration`` [s] (measurements), ``problems`` (file-level) and ``ok`` (True
    if the read with these options would succeed).

    Raises
    ------
    MeasurementError
        Only for a file that is not a table at all (binary, no rows, ragged rows, a header
        naming a column twice); anything about one column is in that column's ``problem``.
    """
    tab = _parse_table(data, opts, preview_rows=rows)
    plan = plan_profile(tab, opts) if kind == "profile" else plan_measurement(tab, opts)
    n = int(tab.columns[0].size) if tab.columns else 0
    ok = not plan.file_problems and not any(c.problem for c in plan.used(opts.channel))
    if kind != "profile" and not any(c.role == "channel" for c in plan.used(opts.channel)):
        ok = False
    out = {
        "format": FORMAT, "kind": kind, "filename": opts.filename,
        "delimiter": _DELIMITER_NAMES.get(tab.delimiter, repr(tab.delimiter)),
        "decimal_comma": bool(tab.decimal_comma), "header": bool(tab.has_header),
        "meta": dict(tab.meta), "n_rows": n, "rows": tab.raw_rows,
        "columns": [c.as_dict() for c in plan.columns],
        "problems": [m for m, _ in plan.file_problems], "ok": ok,
        "fs": None, "t0": None, "duration": None,
    }
    if kind != "profile" and plan.fs is not None:
        out.update(fs=float(plan.fs), t0=float(plan.t0), duration=n / float(plan.fs))
    if kind == "profile":
        p = next((c for c in plan.columns if c.role == "position"), None)
        if p is not None and p.problem is None and n >= 2:
            x = tab.columns[p.index] * plan.position_scale
            out.update(x_start=float(x[0]), x_end=float(x[-1]))
    return out
