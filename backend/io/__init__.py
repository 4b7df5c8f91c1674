"""Readers of measured data: one registry of formats, one internal model.

Every reader returns :class:`solvers.timeseries.TimeSeries` in SI units (or a
:class:`solvers.timeseries.RailProfile`). Formats are plug-ins as in obspy: each has an
``is_<fmt>(path_or_bytes)`` that looks at the first bytes and a ``read_<fmt>`` that parses.
No reader executes content: no pickle, no eval; MAT via ``scipy.io.loadmat`` / h5py numeric
datasets, UFF via pyuff, TDMS via npTDMS, WAV via ``scipy.io.wavfile``.

Errors a file or a caller can cause raise :class:`MeasurementError` or :class:`UnitError`
(both ``ValueError``), with the file name, the column/channel/field and the problem in the
message; exceptions of the third-party parsers are wrapped, never passed through.

>>> series = read_measurement(open("run.csv", "rb").read(), "run.csv")   # doctest: +SKIP
>>> series[0].fs, series[0].unit                                        # doctest: +SKIP
(2048.0, 'm/s^2')
"""
from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import PurePath
from typing import NamedTuple

from solvers.timeseries import MeasurementError, RailProfile, TimeSeries, UnitError

from ._common import MAX_SAMPLES, ReadOptions, apply_mapping, check_mapping, sample_budget
from .hdf5 import is_hdf5, read_hdf5
from .matlab import is_mat, read_mat
from .tdms import is_tdms, read_tdms
from .text import is_csv, preview_csv, read_csv, read_profile_csv, suffix_unit
from .uff import is_uff, read_uff
from .wav import is_wav, read_wav

__all__ = [
    "FORMATS",
    "MeasurementError",
    "ReadOptions",
    "UnitError",
    "check_mapping",
    "check_size",
    "detect_format",
    "is_csv",
    "is_hdf5",
    "is_mat",
    "is_tdms",
    "is_uff",
    "is_wav",
    "preview",
    "read_measurement",
    "read_profile",
    "suffix_unit",
]


class Format(NamedTuple):
    name: str
    description: str
    extensions: tuple[str, ...]
    is_format: Callable
    read: Callable


#: The registry, in detection order: binary magic numbers first, text formats last
#: (MAT before HDF5 because a v7.3 MAT-file is an HDF5 file with a MATLAB header).
FORMATS: dict[str, Format] = {f.name: f for f in (
    Format("mat", "MATLAB MAT-file v5/v7/v7.3", (".mat",), is_mat, read_mat),
    Format("hdf5", "HDF5 with unit/fs attributes", (".h5", ".hdf5", ".hdf", ".he5"),
           is_hdf5, read_hdf5),
    Format("tdms", "NI TDMS", (".tdms",), is_tdms, read_tdms),
    Format("wav", "WAV (needs unit and calibration)", (".wav", ".wave"), is_wav, read_wav),
    Format("uff58", "Universal File Format dataset 58, ASCII or binary", (".uff", ".unv"),
           is_uff, read_uff),
    Format("csv", "delimited text: 'time [s], a [g]' or 'time_s, a_g' header",
           (".csv", ".txt", ".dat", ".tsv"),
           is_csv, read_csv),
)}


def check_size(nbytes: int, limit: int) -> None:
    """Refuse a file larger than ``limit`` bytes (or empty).

    Parameters
    ----------
    nbytes : int
        Size of the upload [bytes].
    limit : int
        Largest accepted size [bytes].

    Raises
    ------
    MeasurementError
        ``nbytes`` is 0 or exceeds ``limit``; the message gives both sizes.
    """
    if limit <= 0:
        raise ValueError(f"limit: must be a positive number of bytes, got {limit!r}")
    if nbytes <= 0:
        raise MeasurementError("file: the file is empty (0 bytes)")
    if nbytes > limit:
        raise MeasurementError(
            f"file: {nbytes / 1e6:.3g} MB ({nbytes} bytes) exceeds the size limit of "
            f"{limit / 1e6:.3g} MB ({limit} bytes)"
        )


def _supported() -> str:
    return "; ".join(f"{f.name} ({', '.join(f.extensions)})" for f in FORMATS.values())


def detect_format(data: bytes, filename: str = "") -> str:
    """Name of the format of ``data`` (a key of :data:`FORMATS`).

    Content decides (magic numbers, then text layout); when the content matches nothing but the
    extension names a binary format, that format is returned so that its reader reports what
    is wrong with the file (truncated, corrupt) instead of a bare "unknown format".

    Raises
    ------
    MeasurementError
        Empty data, or no format recognised; the message lists the supported formats.
    """
    name = filename or "<data>"
    if len(data) == 0:
        raise MeasurementError(f"{name}: the file is empty (0 bytes)")
    for f in FORMATS.values():
        if f.is_format(data):
            return f.name
    ext = PurePath(filename).suffix.lower()
    for f in FORMATS.values():
        if ext in f.extensions and f.name != "csv":
            return f.name
    raise MeasurementError(f"{name}: unknown file format; supported: {_supported()}")


def read_measurement(
    data: bytes,
    filename: str,
    *,
    unit: str | None = None,
    quantity: str | None = "acceleration",
    fs: float | None = None,
    channel: str | None = None,
    calibration: float | None = None,
    format: str | None = None,
    columns: dict[str, str | None] | None = None,
    units: dict[str, str] | None = None,
    sign: dict[str, int] | None = None,
    time_column: str | None = None,
    max_samples: int | None = None,
) -> list[TimeSeries]:
    """Read a measurement file into SI time series.

    Parameters
    ----------
    data : bytes
        Content of the file.
    filename : str
        Its name (quoted in messages and recorded in each series' source; the extension only
        breaks ties when the content is not recognised).
    unit : str, optional
        Unit of channels whose unit the file does not state (e.g. ``"g"``). A file that states
        a different unit is an error, not an override.
    quantity : {"acceleration", "velocity", "displacement", "force"} or None
        Quantity expected; a channel whose unit belongs to another quantity is an error. ``None``
        takes each channel's quantity from its unit.
    fs : float, optional
        Sample rate [Hz] for files without a time axis or rate; checked against the file's.
    channel : str, optional
        Return only this channel (its name in the file or the one ``columns`` gives it).
    calibration : float, optional
        WAV: value in ``unit`` of a full-scale sample. Ignored by the other formats.
    format : str, optional
        Force a format (a key of :data:`FORMATS`) instead of detecting it.
    columns : dict, optional
        Column (CSV header as written, or its name without the unit) or channel -> channel
        name, e.g. ``{"sleeper_accel_m_s2": "sleeper"}``; ``None`` drops the column.
    units : dict, optional
        Column or channel -> unit, for columns whose unit the file does not state or whose
        unit was guessed from a name suffix (``{"acc": "g"}``). A unit the file states in
        brackets or metadata that disagrees is an error.
    sign : dict, optional
        Channel (mapped name) or column -> +1 or -1 (recorded as a ``sign`` step).
    time_column : str, optional
        Delimited text: the time column, when its name does not say so.
    max_samples : int, optional
        Most numbers read from the file, all channels together (default
        :data:`backend.io._common.MAX_SAMPLES`); sizes are checked before reading.

    Returns
    -------
    list of TimeSeries
        One per channel, in file order, SI units, ``source`` filled.

    Raises
    ------
    MeasurementError, UnitError
        Anything wrong with the file or the declarations, naming file, column/field, problem.
    """
    if quantity is not None and quantity not in ("acceleration", "velocity", "displacement",
                                                 "force"):
        raise UnitError(f"quantity: unknown quantity {quantity!r}; expected acceleration, "
                        "velocity, displacement, force or None")
    if fs is not None and not (isinstance(fs, (int, float)) and fs > 0 and fs < float("inf")):
        raise MeasurementError(f"fs: must be a positive number [Hz], got {fs!r}")
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise MeasurementError(f"data: expected the file content as bytes, got "
                               f"{type(data).__name__}")
    data = bytes(data)
    name = os.path.basename(filename) or "<data>"
    if format is None:
        format = detect_format(data, name)
    elif format not in FORMATS:
        raise MeasurementError(f"format: unknown format {format!r}; supported: {_supported()}")
    mapping = check_mapping(columns, units, sign, time_column, where=name)
    opts = ReadOptions(filename=name, unit=unit, quantity=quantity, fs=fs, channel=channel,
                       calibration=calibration, **mapping)
    if format != "csv" and time_column is not None:
        raise MeasurementError(f"{name}: time_column: only delimited text has columns; this "
                               f"file is {format}, whose reader finds the time axis itself")
    with sample_budget(max_samples or MAX_SAMPLES):
        if format == "csv" or not (opts.columns or opts.sign):
            return FORMATS[format].read(data, opts)
        from ._common import select
        series = apply_mapping(opts, FORMATS[format].read(data, opts.replace(channel=None)))
        return select(opts, series)


def read_profile(data: bytes, filename: str, *, unit: str | None = None,
                 columns: dict[str, str | None] | None = None,
                 units: dict[str, str] | None = None, sign: dict[str, int] | None = None,
                 position_column: str | None = None,
                 elevation_column: str | None = None,
                 max_samples: int | None = None) -> RailProfile:
    """Read a rail profile (delimited text with a position column and an elevation column).

    Parameters
    ----------
    data : bytes
        File content.
    filename : str
        Its name (for messages and the source record).
    unit : str, optional
        Elevation unit when the header does not state it (e.g. ``"um"``).
    columns, units, sign : dict, optional
        As for :func:`read_measurement`: ``columns={"z_right_mm": None}`` drops a column,
        ``units={"x": "m"}`` declares a unit, ``sign={"z": -1}`` flips the elevation.
    position_column, elevation_column : str, optional
        The columns to use when their names do not say (``x``/``position``/``distance``/
        ``chainage``; the one other column).

    Returns
    -------
    RailProfile
        Position ``position`` [m] (strictly increasing) and ``elevation`` [m].
    """
    name = os.path.basename(filename) or "<data>"
    if len(data) == 0:
        raise MeasurementError(f"{name}: the file is empty (0 bytes)")
    fmt = detect_format(data, name)
    if fmt != "csv":
        raise MeasurementError(f"{name}: rail profiles are read from delimited text "
                               f"('position [m], z [um]'); this file is {fmt}")
    mapping = check_mapping(columns, units, sign, None, position_column, elevation_column,
                            where=name)
    opts = ReadOptions(filename=name, unit=unit, quantity="displacement", **mapping)
    with sample_budget(max_samples or MAX_SAMPLES):
        return read_profile_csv(bytes(data), name, unit=unit, opts=opts)


def preview(data: bytes, filename: str, *, kind: str = "measurement", rows: int = 10,
            unit: str | None = None, quantity: str | None = "acceleration",
            fs: float | None = None, channel: str | None = None,
            calibration: float | None = None, columns: dict | None = None,
            units: dict | None = None, sign: dict | None = None,
            time_column: str | None = None, position_column: str | None = None,
            elevation_column: str | None = None) -> dict:
    """What the readers make of a file, for an import step that shows it before reading.

    Delimited text (:func:`backend.io.text.preview_csv`): the first ``rows`` rows as written
    and every column with its guessed role (time, channel, position, elevation, ignored),
    unit and where it came from (header brackets, name suffix, mapping, comment, argument),
    channel name, quantity, sign and the problem that stops it being read, if any. Other
    formats: one entry per channel as read, the first ``rows`` samples of each, or the
    reader's refusal in ``problems``. The same options as :func:`read_measurement` /
    :func:`read_profile`; ``ok`` says whether reading with them would succeed.

    Raises
    ------
    MeasurementError
        Empty or unrecognised data, a file that is not a table, a malformed option.
    """
    if kind not in ("measurement", "profile"):
        raise MeasurementError(f"kind: expected 'measurement' or 'profile', got {kind!r}")
    if not isinstance(rows, int) or not 0 <= rows <= 200:
        raise MeasurementError(f"rows: expected an integer from 0 to 200, got {rows!r}")
    name = os.path.basename(filename) or "<data>"
    data = bytes(data)
    fmt = detect_format(data, name)
    mapping = check_mapping(columns, units, sign, time_column, position_column,
                            elevation_column, where=name)
    if fmt == "csv":
        opts = ReadOptions(filename=name, unit=unit,
                           quantity="displacement" if kind == "profile" else quantity,
                           fs=fs, channel=channel, calibration=calibration, **mapping)
        return preview_csv(data, opts, kind=kind, rows=rows)
    out: dict = {"format": fmt, "kind": kind, "filename": name, "delimiter": None,
                 "decimal_comma": False, "header": True, "meta": {}, "n_rows": 0, "rows": [],
                 "columns": [], "problems": [], "ok": False, "fs": None, "t0": None,
                 "duration": None}
    if kind == "profile":
        out["problems"].append(f"{name}: rail profiles are read from delimited text "
                               f"('position [m], z [um]'); this file is {fmt}")
        return out
    try:
        series = read_measurement(data, name, unit=unit, quantity=quantity, fs=fs,
                                  channel=channel, calibration=calibration, format=fmt,
                                  columns=mapping["columns"], units=mapping["units"],
                                  sign=mapping["sign"], time_column=mapping["time_column"])
    except (MeasurementError, UnitError) as exc:
        out["problems"].append(str(exc))
        return out
    out["ok"] = True
    out["n_rows"] = max(s.n_samples for s in series)
    out["fs"], out["t0"] = series[0].fs, series[0].t0
    out["duration"] = series[0].duration
    def _sign_of(s: TimeSeries) -> int:
        return next((int(st.parameters["factor"]) for st in s.source.history
                     if st.name == "sign"), 1)

    for i, s in enumerate(series):
        sg = next((st.parameters.get("factor") for st in s.source.history
                   if st.name == "sign"), None)
        out["columns"].append({"index": i, "header": s.channel, "name": s.channel,
                               "unit": s.source.original_unit, "unit_source": "file",
                               "role": "channel", "channel": s.channel,
                               "quantity": s.quantity, "sign": sg, "problem": None})
    n = min(rows, out["n_rows"])
    out["rows"] = [[f"{float(s.data[k] / s.source.conversion_factor / _sign_of(s)):.6g}"
                    if k < s.n_samples else "" for s in series] for k in range(n)]
    return out
