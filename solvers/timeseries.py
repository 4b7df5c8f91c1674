"""Internal model of measured data: uniformly sampled time series and rail profiles.

Every format reader (``backend.io``) returns these models, always in SI units:

======================  =========
quantity                SI unit
======================  =========
``"acceleration"``      ``m/s^2``
``"velocity"``          ``m/s``
``"displacement"``      ``m``
``"force"``             ``N``
======================  =========

Arrays are held as read-only ``numpy.ndarray`` (float64) on access and serialised as plain
lists of numbers in JSON (``to_dict`` / ``from_dict``, ``model_dump(mode="json")``).

The design follows obspy's ``Trace``: a signal object wrapping a plain array, with the
provenance of the numbers (file, format, original unit, conversion factor) and a processing
history recorded on the object.
"""
from __future__ import annotations

import math
import re
import warnings
from typing import Annotated, Any, Literal, Optional

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PlainSerializer,
    PlainValidator,
    WithJsonSchema,
    field_validator,
    model_serializer,
    model_validator,
)

from solvers.constants import INCH, STANDARD_GRAVITY

__all__ = [
    "G_N",
    "SI_UNITS",
    "MeasurementError",
    "ProcessingStep",
    "Quantity",
    "RailProfile",
    "Source",
    "TimeSeries",
    "UnitError",
    "convert_to_si",
    "parse_unit",
    "quantity_of_unit",
    "upgrade_profile_dict",
]

#: Standard acceleration of gravity [m/s^2]: :data:`solvers.constants.STANDARD_GRAVITY`.
G_N = STANDARD_GRAVITY

Quantity = Literal["acceleration", "velocity", "displacement", "force"]

#: The SI unit string every :class:`TimeSeries` of a quantity carries.
SI_UNITS: dict[str, str] = {
    "acceleration": "m/s^2",
    "velocity": "m/s",
    "displacement": "m",
    "force": "N",
}

_INCH = INCH  # [m], exact (international inch, 1959)
_FOOT = 0.3048  # [m], exact
_LBF = 4.4482216152605  # [N], exact: 1 lb (0.45359237 kg) times g_n

# Canonical spelling -> factor to SI, per quantity. Canonical spellings use ASCII:
# "u" for micro, "^2" for squared, "/" for division (see _canonical).
_UNIT_TABLE: dict[str, dict[str, float]] = {
    "acceleration": {
        "m/s^2": 1.0,
        "mm/s^2": 1e-3,
        "cm/s^2": 1e-2,
        "um/s^2": 1e-6,
        "km/s^2": 1e3,
        "gal": 1e-2,
        "g": G_N,
        "gn": G_N,
        "g0": G_N,
        "mg": 1e-3 * G_N,  # milli-g, as printed on accelerometer data sheets
        "ug": 1e-6 * G_N,  # micro-g
        "in/s^2": _INCH,
        "ft/s^2": _FOOT,
    },
    "velocity": {
        "m/s": 1.0,
        "mm/s": 1e-3,
        "cm/s": 1e-2,
        "um/s": 1e-6,
        "nm/s": 1e-9,
        "km/h": 1.0 / 3.6,
        "in/s": _INCH,
        "ips": _INCH,
        "ft/s": _FOOT,
    },
    "displacement": {
        "m": 1.0,
        "mm": 1e-3,
        "cm": 1e-2,
        "um": 1e-6,
        "micron": 1e-6,
        "nm": 1e-9,
        "km": 1e3,
        "in": _INCH,
        "mil": 1e-3 * _INCH,
        "ft": _FOOT,
    },
    "force": {
        "N": 1.0,
        "mN": 1e-3,
        "kN": 1e3,
        "MN": 1e6,
        "lbf": _LBF,
        "kgf": G_N,
    },
}

_HOW_TO_DECLARE = (
    "declare it in the file (CSV header 'a [m/s^2]' or 'a (g)', or a comment line "
    "'# unit: g'; a 'unit' attribute in HDF5/TDMS; a '<name>_unit' string in MAT) "
    "or pass unit=... to the reader"
)


class UnitError(ValueError):
    """A unit is missing, unknown, or does not belong to the requested quantity."""


class MeasurementError(ValueError):
    """A measured-data file or its content cannot be turned into a valid series.

    The message names the file, the column/channel/field and the problem.
    """


# --------------------------------------------------------------------------------------
# Units
# --------------------------------------------------------------------------------------
_SUPERSCRIPTS = {"²": "^2", "³": "^3", "¹": "^1", "⁻": "^-", "⁰": "0"}


def _canonical(unit: str) -> str:
    """Normalise the spelling of a unit string (not its case)."""
    u = unit.strip()
    # strip enclosing brackets: "[g]", "(m/s^2)", "{mm}"
    while len(u) >= 2 and u[0] + u[-1] in ("[]", "()", "{}", "<>"):
        u = u[1:-1].strip()
    u = u.replace("µ", "u").replace("μ", "u")  # micro sign U+00B5 and Greek mu U+03BC
    u = u.replace("⁻²", "^-2").replace("⁻¹", "^-1")
    for k, v in _SUPERSCRIPTS.items():
        u = u.replace(k, v)
    u = u.replace("**", "^").replace("·", " ").replace("⋅", " ")
    u = re.sub(r"\^\s*\+?", "^", u)
    u = re.sub(r"\s*/\s*", "/", u)
    # spelled-out seconds
    u = re.sub(r"(?i)(?<=/)(sec|secs|second|seconds)\b", "s", u)
    # "/s/s" -> "/s^2", "/s2" -> "/s^2", "/s^1" -> "/s"
    u = re.sub(r"/s/s$", "/s^2", u)
    u = re.sub(r"/s\^?2$", "/s^2", u)
    u = re.sub(r"/s\^1$", "/s", u)
    # negative exponents: "m s^-2", "m*s-2", "m.s^-2", "ms^-2" -> "m/s^2"
    u = re.sub(r"^(.+?)[\s*.]*s\^?-2$", r"\1/s^2", u)
    u = re.sub(r"^(.+?)[\s*.]*s\^?-1$", r"\1/s", u)
    u = re.sub(r"\s+", " ", u).strip()
    # words
    low = u.lower()
    words = {
        "meter": "m", "meters": "m", "metre": "m", "metres": "m",
        "millimeter": "mm", "millimeters": "mm", "millimetre": "mm", "millimetres": "mm",
        "micrometer": "um", "micrometre": "um", "micrometers": "um", "micrometres": "um",
        "microns": "micron", "inch": "in", "inches": "in", "newton": "N", "newtons": "N",
        "kilonewton": "kN", "kilonewtons": "kN", "g's": "g", "gs": "g",
    }
    return words.get(low, u)


def _lookup(canon: str) -> list[tuple[str, str, float]]:
    """All (quantity, canonical unit, factor) matching ``canon``: exact case first."""
    exact = [(q, c, f) for q, tab in _UNIT_TABLE.items() for c, f in tab.items() if c == canon]
    if exact:
        return exact
    low = canon.lower()
    return [(q, c, f) for q, tab in _UNIT_TABLE.items() for c, f in tab.items()
            if c.lower() == low]


def parse_unit(unit: str | None, quantity: str | None = None) -> tuple[str, str, float]:
    """Identify a unit string.

    Parameters
    ----------
    unit : str
        Unit as written in a file or by a user, e.g. ``"g"``, ``"m/s²"``, ``"mm s^-2"``,
        ``"[µm]"``, ``"kN"``. Case and format tolerant; exact case is preferred where case
        matters (``mN`` against ``MN``).
    quantity : str, optional
        The quantity the unit must belong to. ``None``: whichever quantity the unit names.

    Returns
    -------
    quantity : str
        ``"acceleration"``, ``"velocity"``, ``"displacement"`` or ``"force"``.
    canonical : str
        Canonical ASCII spelling of the unit (``"m/s^2"``, ``"um"``, ...).
    factor : float
        Multiplier to SI: ``value_SI = factor * value``.

    Raises
    ------
    UnitError
        Missing or unknown unit, or a unit of another quantity than ``quantity``; the message
        says how to declare the unit.
    """
    if quantity is not None and quantity not in _UNIT_TABLE:
        raise UnitError(
            f"quantity: unknown quantity {quantity!r}; expected one of {sorted(_UNIT_TABLE)}"
        )
    if unit is None or not str(unit).strip() or str(unit).strip().upper() == "NONE":
        what = f"{quantity} " if quantity else ""
        raise UnitError(f"unit: the {what}unit is missing; {_HOW_TO_DECLARE}")
    canon = _canonical(str(unit))
    hits = _lookup(canon)
    if quantity is not None:
        mine = [h for h in hits if h[0] == quantity]
        if mine:
            return mine[0]
        if hits:
            other = hits[0][0]
            raise UnitError(
                f"unit: {unit!r} is a {other} unit but the quantity is {quantity!r}; "
                f"pass quantity={other!r} or give a unit of {quantity} such as "
                f"{', '.join(list(_UNIT_TABLE[quantity])[:4])}"
            )
        known = ", ".join(_UNIT_TABLE[quantity])
        raise UnitError(
            f"unit: unknown {quantity} unit {unit!r}; known: {known}; {_HOW_TO_DECLARE}"
        )
    if len({h[0] for h in hits}) == 1:
        return hits[0]
    if hits:
        raise UnitError(
            f"unit: {unit!r} is ambiguous ({', '.join(h[0] for h in hits)}); pass quantity=..."
        )
    known = "; ".join(f"{q}: {', '.join(t)}" for q, t in _UNIT_TABLE.items())
    raise UnitError(f"unit: unknown unit {unit!r}; known units are {known}; {_HOW_TO_DECLARE}")


def quantity_of_unit(unit: str) -> str:
    """Quantity (``"acceleration"``, ...) that ``unit`` measures; raises :class:`UnitError`."""
    return parse_unit(unit, None)[0]


def convert_to_si(values: Any, unit: str | None, quantity: str | None) -> tuple[np.ndarray, float]:
    """Convert values to the SI unit of their quantity.

    ``values_si = factor * values``, with ``factor`` from the unit tables of this module
    (g_n = 9.80665 m/s^2 exactly; inch = 0.0254 m exactly).

    Parameters
    ----------
    values : array_like
        Values in ``unit``.
    unit : str
        Unit of ``values`` (see :func:`parse_unit` for the accepted spellings).
    quantity : str or None
        ``"acceleration"``, ``"velocity"``, ``"displacement"`` or ``"force"``; ``None`` to
        take the quantity from the unit.

    Returns
    -------
    values_si : ndarray of float64
        Values in ``SI_UNITS[quantity]``.
    factor : float
        The multiplier that was applied [SI unit per ``unit``].

    Raises
    ------
    UnitError
        Missing/unknown unit or a unit of another quantity; the message says how to declare it.
    """
    _, _, factor = parse_unit(unit, quantity)
    x = np.asarray(values, dtype=float)
    return x * factor, float(factor)


# --------------------------------------------------------------------------------------
# Array field: numpy on access, list of numbers in JSON
# --------------------------------------------------------------------------------------
def _as_readonly_1d(v: Any) -> np.ndarray:
    if isinstance(v, np.ndarray) and v.dtype.kind == "c":
        raise ValueError("must be real, got complex values")
    try:
        a = np.array(v, dtype=float)  # copy: the model owns its data
    except (TypeError, ValueError) as exc:
        raise ValueError(f"must be a 1-D array of numbers ({exc})") from None
    except OverflowError:  # an integer past the float range (JSON allows any length)
        raise ValueError("must be a 1-D array of numbers within the float range "
                         "(an integer here is larger than 1.8e308)") from None
    if a.ndim != 1:
        raise ValueError(f"must be 1-D, got an array of shape {a.shape}")
    a.setflags(write=False)
    return a


FloatArray = Annotated[
    np.ndarray,
    PlainValidator(_as_readonly_1d),
    PlainSerializer(lambda a: a.tolist(), return_type=list, when_used="json"),
    WithJsonSchema({"type": "array", "items": {"type": "number"}}),
]


def _check_finite(a: np.ndarray, name: str) -> None:
    bad = ~np.isfinite(a)
    if bad.any():
        idx = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"{name}: {int(bad.sum())} non-finite value(s) (NaN or inf), first at sample "
            f"index {idx}"
        )


# --------------------------------------------------------------------------------------
# Models
# --------------------------------------------------------------------------------------
def _fields_equal(a: BaseModel, b: Any) -> bool:
    """Equality for models holding arrays (pydantic's default compares arrays ambiguously)."""
    if type(a) is not type(b):
        return NotImplemented  # type: ignore[return-value]
    for name in type(a).model_fields:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not np.array_equal(x, y):
                return False
        elif x != y:
            return False
    return True


class ProcessingStep(BaseModel):
    """One step applied to the numbers since they were read (obspy-style history)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field(description="Name of the step, e.g. 'read', 'convert_to_si', 'detrend'")
    parameters: dict[str, Any] = Field(
        default_factory=dict, description="Parameters of the step (JSON-able values)"
    )


class Source(BaseModel):
    """Where the numbers came from and what was done to them."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    file_name: str = Field("", description="Name of the file the data were read from")
    format: str = Field("", description="File format, e.g. 'csv', 'mat', 'uff58', 'tdms'")
    original_unit: str = Field("", description="Unit as written in the file (or declared)")
    conversion_factor: float = Field(
        1.0, description="Factor applied to the file values to obtain SI [SI unit per original]"
    )
    history: list[ProcessingStep] = Field(
        default_factory=list, description="Processing steps in the order applied"
    )


class TimeSeries(BaseModel):
    """A uniformly sampled, single-channel measured signal in SI units.

    Sample ``k`` (0-based) is at time ``t0 + k / fs`` [s].

    Examples
    --------
    >>> ts = TimeSeries(channel="a1", quantity="acceleration", unit="m/s^2", fs=1000.0,
    ...                 data=[0.0, 1.0, 0.0, -1.0])
    >>> ts.duration
    0.004
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    channel: str = Field(description="Channel name as in the file")
    quantity: Quantity = Field(description="Physical quantity of the samples")
    unit: str = Field(description="SI unit of the samples: m/s^2, m/s, m or N (see quantity)")
    fs: float = Field(description="Sample rate [Hz]")
    t0: float = Field(0.0, description="Time of the first sample [s]")
    data: FloatArray = Field(description="Samples [unit], finite, at least 2")
    source: Source = Field(default_factory=Source, description="Provenance of the samples")

    @field_validator("fs")
    @classmethod
    def _fs_positive(cls, v: float) -> float:
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"fs: sample rate must be a positive finite number [Hz], got {v!r}")
        return float(v)

    @field_validator("t0")
    @classmethod
    def _t0_finite(cls, v: float) -> float:
        if not math.isfinite(v):
            raise ValueError(f"t0: start time must be finite [s], got {v!r}")
        return float(v)

    @field_validator("data")
    @classmethod
    def _data_ok(cls, v: np.ndarray) -> np.ndarray:
        if v.size < 2:
            raise ValueError(f"data: at least 2 samples are needed, got {v.size}")
        _check_finite(v, "data")
        return v

    @model_validator(mode="after")
    def _unit_is_si(self) -> TimeSeries:
        want = SI_UNITS[self.quantity]
        if _canonical(self.unit) != want:
            raise ValueError(
                f"unit: a TimeSeries holds SI values; for quantity {self.quantity!r} the unit "
                f"must be {want!r}, got {self.unit!r} (convert with convert_to_si first)"
            )
        if self.unit != want:
            object.__setattr__(self, "unit", want)
        return self

    def __eq__(self, other: object) -> bool:
        return _fields_equal(self, other)

    __hash__ = None  # type: ignore[assignment]  # holds an array

    # ---- derived ------------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.data.size)

    @property
    def t(self) -> np.ndarray:
        """Time of each sample, ``t0 + k / fs`` [s]."""
        return self.t0 + np.arange(self.data.size) / self.fs

    @property
    def duration(self) -> float:
        """Record length ``N / fs`` [s] (the period of the DFT of the record)."""
        return self.data.size / self.fs

    # ---- serialisation ------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict (arrays as lists of numbers)."""
        return self.model_dump(mode="json")

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TimeSeries:
        """Inverse of :meth:`to_dict`; validates."""
        return cls.model_validate(d)

    def with_step(self, name: str, data: Any = None, **parameters: Any) -> TimeSeries:
        """Copy with a processing step appended to the history (and new data if given)."""
        src = self.source.model_copy(
            update={"history": [*self.source.history,
                                ProcessingStep(name=name, parameters=parameters)]}
        )
        d = {name: getattr(self, name) for name in type(self).model_fields}
        d["source"] = src
        if data is not None:
            d["data"] = data
        return TimeSeries(**d)


#: Deprecated field names of :class:`RailProfile` -> their names (the measured-profile model of
#: the readers used ``x``/``z`` before the one profile model; stored uploads and scenario JSON
#: written with them still load: see :meth:`RailProfile._old_names`).
RAIL_PROFILE_OLD_NAMES: dict[str, str] = {"x": "position", "z": "elevation"}


def upgrade_profile_dict(d: dict[str, Any]) -> dict[str, Any]:
    """A rail-profile dict with the deprecated keys ``x``/``z`` renamed to ``position``/``elevation``.

    For data TrackVib wrote itself (stored uploads' ``series.json``): renamed without a warning,
    since nobody has to change anything. A dict holding both spellings of one field is refused
    (ValueError naming it). Other dicts are returned unchanged.
    """
    if not isinstance(d, dict) or not (RAIL_PROFILE_OLD_NAMES.keys() & d.keys()):
        return d
    out = dict(d)
    for old, new in RAIL_PROFILE_OLD_NAMES.items():
        if old in out:
            if new in out:
                raise ValueError(f"{new}: given twice, as '{new}' and as its deprecated name '{old}'; "
                                 f"give '{new}' only")
            out[new] = out.pop(old)
    return out


class RailProfile(BaseModel):
    """Rail (or wheel) surface elevation against position, any sampling: the one profile model.

    ``elevation[i]`` is the elevation of the running surface (up positive) [m] at
    ``position[i]`` [m] along the track, ``position`` strictly increasing, so non-uniform
    survey spacing is allowed. Used by the scenario (``rail_profile``, the diagnosis
    passages), the rig (``analysis.profile``) and the readers (uploads).

    The names ``x`` and ``z`` (the readers' model before there was one) are accepted as
    deprecated aliases with a :class:`DeprecationWarning`; they will be refused in
    TrackVib 1.0. The API and CLI report the warning (see ``docs/nomenclature.md``).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    position: FloatArray = Field(description="Positions along the track, strictly increasing [m]",
                                 json_schema_extra={"minItems": 2})
    elevation: FloatArray = Field(description="Vertical rail profile: elevation of the running surface, "
                                              "up positive [m]", json_schema_extra={"minItems": 2})
    source: Optional[Source] = Field(None, description="Provenance of the samples (file, unit, processing); "
                                                       "set by the readers [-]")

    @model_validator(mode="before")
    @classmethod
    def _old_names(cls, d: Any) -> Any:
        if isinstance(d, dict) and RAIL_PROFILE_OLD_NAMES.keys() & d.keys():
            old = sorted(RAIL_PROFILE_OLD_NAMES.keys() & d.keys())
            d = upgrade_profile_dict(d)
            warnings.warn(
                f"rail profile: {' and '.join(repr(o) for o in old)} are deprecated names; write "
                f"{' and '.join(repr(RAIL_PROFILE_OLD_NAMES[o]) for o in old)} (the old names are refused "
                "from TrackVib 1.0)", DeprecationWarning, stacklevel=2)
        return d

    @field_validator("position")
    @classmethod
    def _position_ok(cls, v: np.ndarray) -> np.ndarray:
        if v.size < 2:
            raise ValueError(f"position: at least 2 points are needed, got {v.size}")
        _check_finite(v, "position")
        d = np.diff(v)
        if (d <= 0).any():
            i = int(np.flatnonzero(d <= 0)[0])
            raise ValueError(
                f"position: must be strictly increasing; position[{i + 1}] = {float(v[i + 1])!r} m "
                f"does not exceed position[{i}] = {float(v[i])!r} m"
            )
        return v

    @field_validator("elevation")
    @classmethod
    def _elevation_ok(cls, v: np.ndarray) -> np.ndarray:
        _check_finite(v, "elevation")
        return v

    @model_validator(mode="after")
    def _same_length(self) -> RailProfile:
        if self.position.size != self.elevation.size:
            raise ValueError(
                f"elevation: {self.elevation.size} elevations for {self.position.size} positions; "
                "lengths must match"
            )
        return self

    @model_serializer(mode="wrap")
    def _drop_unset_source(self, handler):
        # a profile typed into a scenario has no source: its JSON (and the scenario hash) stays
        # {"position", "elevation"} as it was before the profile carried provenance
        d = handler(self)
        if isinstance(d, dict) and d.get("source", 0) is None:
            d.pop("source")
        return d

    def __eq__(self, other: object) -> bool:
        return _fields_equal(self, other)

    __hash__ = None  # type: ignore[assignment]  # holds arrays

    @property
    def x(self) -> np.ndarray:
        """Deprecated name of :attr:`position` (removed in TrackVib 1.0)."""
        warnings.warn("RailProfile.x is deprecated; use RailProfile.position", DeprecationWarning, stacklevel=2)
        return self.position

    @property
    def z(self) -> np.ndarray:
        """Deprecated name of :attr:`elevation` (removed in TrackVib 1.0)."""
        warnings.warn("RailProfile.z is deprecated; use RailProfile.elevation", DeprecationWarning, stacklevel=2)
        return self.elevation

    @property
    def n_points(self) -> int:
        """Number of points."""
        return int(self.position.size)

    @property
    def length(self) -> float:
        """Surveyed length ``position[-1] - position[0]`` [m]."""
        return float(self.position[-1] - self.position[0])

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict (arrays as lists of numbers)."""
        return self.model_dump(mode="json")

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RailProfile:
        """Inverse of :meth:`to_dict`; validates. Stored dicts with the deprecated keys
        ``x``/``z`` load without a warning (:func:`upgrade_profile_dict`)."""
        return cls.model_validate(upgrade_profile_dict(d))
