"""Result of an analysis: named arrays, scalar metrics, tables, and provenance.

A result is stored as files: ``manifest.json`` (everything but the arrays) and
``arrays.npz``; both are written to a temporary name and renamed, so a task that runs
twice never leaves a half-written result.
"""
from __future__ import annotations

import functools
import json
import os
import tempfile
import warnings
from collections.abc import Iterator, Mapping, MutableMapping
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, ClassVar, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, RootModel, computed_field, model_validator

import solvers
from solvers.diagnosis_report import DiagnosisReport
from solvers.timeseries import ProcessingStep  # the one definition; re-exported here for the analyses


class SeriesMeta(BaseModel):
    """Describes one array of a result: what it is and its unit."""

    model_config = ConfigDict(extra="forbid")
    name: str = Field(..., description="Array key in arrays.npz [-]")
    quantity: str = Field(..., description="Physical quantity, e.g. 'acceleration' [-]")
    unit: str = Field(..., description="SI unit of the values [-]")
    axis: Optional[str] = Field(None, description="Key of the abscissa array (time, frequency, depth) [-]")
    label: str = Field("", description="Human label for plots [-]")
    group: str = Field("", description="Plot group: accelerogram, spectrum, third_octave, attenuation, transfer, force, diagnosis [-]")


class Provenance(BaseModel):
    model: str = Field(..., description="Model name and reference [-]")
    package_version: str = Field(default_factory=lambda: solvers.__version__, description="TrackVib version [-]")
    scenario_hash: str = Field("", description="SHA-256 of the canonical scenario JSON [-]")
    inputs_hash: str = Field("", description="SHA-256 of the measured inputs beside the scenario (records' samples, rates, start times, channels and units; speeds, detector times, surveys; options), empty when the analysis has none [-]")
    created: str = Field(default_factory=lambda: datetime.now(timezone.utc).isoformat(), description="UTC time of creation [-]")
    steps: list[ProcessingStep] = Field(default_factory=list, description="Processing steps with their parameters [-]")


def split_key(key: str) -> tuple[str, str]:
    """``'sleeper.max_peak [m/s^2]'`` → ``('sleeper.max_peak', 'm/s^2')``; ValueError naming the
    key when it does not end with its unit in brackets."""
    i = key.rfind(" [")
    if i <= 0 or not key.endswith("]") or i + 3 >= len(key):
        raise ValueError(f"metric key {key!r}: must be 'name [unit]', e.g. 'sleeper.max_peak [m/s^2]' ('[-]' when dimensionless)")
    return key[:i], key[i + 2:-1]


class Metric(BaseModel):
    """One scalar result: a stable name, its unit, its value and what it means.

    ``key`` (``'name [unit]'``) is the identifier the gates (``trackvib submit --fail-if``),
    ``GET /api/v1/metrics`` and the metrics CSV use; ``solvers/metrics.py`` lists every name.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str = Field(..., min_length=1, description="Stable metric name without its unit, e.g. 'sleeper.max_peak' (GET /api/v1/metrics lists them) [-]")
    unit: str = Field(..., min_length=1, description="Unit of the value: SI unless the name says otherwise ('-' when dimensionless; dB values state their reference in the description) [-]")
    value: Optional[float] = Field(..., description="The value [unit]; null in JSON when not finite (NaN, infinity) [-]")
    description: str = Field("", description="What the value is (from the catalogue solvers/metrics.py) [-]")

    @model_validator(mode="before")
    @classmethod
    def _drop_key(cls, data: Any) -> Any:
        # ``key`` is derived (serialised for the clients' convenience); accept it back only when it agrees
        if isinstance(data, Mapping) and "key" in data:
            data = dict(data)
            key = data.pop("key")
            if key != f"{data.get('name')} [{data.get('unit')}]":
                raise ValueError(f"metric key {key!r}: disagrees with name {data.get('name')!r} and unit {data.get('unit')!r}")
        return data

    @computed_field(description="'name [unit]', the identifier gates and GET /api/v1/metrics use [-]")
    @property
    def key(self) -> str:
        return f"{self.name} [{self.unit}]"

    @classmethod
    def of(cls, key: str, value: Any, description: str = "") -> "Metric":
        name, unit = split_key(key)
        try:
            v = None if value is None else float(value)
        except (TypeError, ValueError):
            raise ValueError(f"metric {key!r}: value {value!r} is not a number") from None
        return cls(name=name, unit=unit, value=v, description=description)


class Metrics(RootModel[list[Metric]], MutableMapping):
    """The scalar results of a run: a list of :class:`Metric` in JSON (and OpenAPI); in Python
    also a mapping ``'name [unit]'`` → value, so ``result.metrics['k1 [N/m]'] = 2e8`` and
    ``result.metrics['k1 [N/m]']`` work as they did when the metrics were a dict.

    Reads the form manifests written before the typed metrics, ``{"name [unit]": value}``, and
    converts it (no stored result is lost).
    """

    root: list[Metric] = Field(default_factory=list)
    _index: dict[str, int] = PrivateAttr(default_factory=dict)

    @model_validator(mode="before")
    @classmethod
    def _from_mapping(cls, data: Any) -> Any:
        if isinstance(data, Metrics):
            return data.root
        if isinstance(data, Mapping):  # the old manifest form {"name [unit]": value}
            return [Metric.of(str(k), v) for k, v in data.items()]
        return data

    @model_validator(mode="after")
    def _unique(self) -> "Metrics":
        seen: set[str] = set()
        for m in self.root:
            if m.key in seen:
                raise ValueError(f"metric {m.key!r}: given twice")
            seen.add(m.key)
        return self

    def _find(self, key: str) -> Optional[int]:
        i = self._index.get(key)
        if i is not None and i < len(self.root) and self.root[i].key == key:
            return i
        if i is not None or len(self._index) != len(self.root):  # stale: rebuild
            self._index = {m.key: j for j, m in enumerate(self.root)}
            return self._index.get(key)
        return None

    def metric(self, key: str) -> Metric:
        """The :class:`Metric` of ``key``; KeyError naming the available keys."""
        i = self._find(key)
        if i is None:
            raise KeyError(f"metric {key!r}: not in the result; available: {', '.join(self.keys())}")
        return self.root[i]

    def __getitem__(self, key: str) -> Optional[float]:
        i = self._find(key)
        if i is None:
            raise KeyError(key)
        return self.root[i].value

    def __setitem__(self, key: str, value: Any) -> None:
        i = self._find(key)
        if i is None:
            self.root.append(Metric.of(key, value))
            self._index[key] = len(self.root) - 1
        else:
            self.root[i] = Metric.of(key, value, self.root[i].description)

    def __delitem__(self, key: str) -> None:
        i = self._find(key)
        if i is None:
            raise KeyError(key)
        del self.root[i]
        self._index = {}

    def __iter__(self) -> Iterator[str]:  # keys, as a dict's
        return iter([m.key for m in self.root])

    def __len__(self) -> int:
        return len(self.root)

    def __contains__(self, key: object) -> bool:
        return isinstance(key, str) and self._find(key) is not None

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Mapping):
            return dict(self.items()) == dict(other.items())
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Metrics({dict(self.items())!r})"

    __str__ = __repr__

    def describe(self, kind: str) -> None:
        """Fill empty descriptions from the catalogue of ``kind`` (solvers/metrics.py)."""
        for j, m in enumerate(self.root):
            if not m.description:
                meaning = _meaning(kind, m.key)
                if meaning:  # fields of a validated Metric: no second validation (a job list does this often)
                    self.root[j] = Metric.model_construct(name=m.name, unit=m.unit, value=m.value, description=meaning)


@functools.lru_cache(maxsize=8192)
def _meaning(kind: str, key: str) -> str:
    """The catalogue's meaning of a metric key of ``kind``, '' when it has none (cached: a job
    list describes the same keys again and again)."""
    from solvers import metrics as catalogue  # solvers.metrics imports nothing of solvers
    if kind not in catalogue.CATALOGUE:
        return ""
    spec = catalogue.lookup(kind, key)
    return spec.meaning if spec is not None else ""


#: A table cell: a number, a label, a flag, or empty.
Cell = Optional[Union[bool, int, float, str]]


class Column(BaseModel):
    """One column of a :class:`Table`, named as its rows' keys are (``'name [unit]'`` or a bare label)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    key: str = Field(..., description="The rows' key of this column, e.g. 'peak force [N]' [-]")
    name: str = Field(..., description="The key without its unit [-]")
    unit: str = Field("", description="The unit in the key's brackets; empty for labels and counts without one [-]")


class Table(BaseModel):
    """A table of a result, e.g. the calibration criteria or the hits of a hammer test."""

    model_config = ConfigDict(extra="forbid")
    name: str = Field(..., description="Table name, e.g. 'hits' [-]")
    columns: list[Column] = Field(default_factory=list, description="The columns, in the order they first appear in the rows [-]")
    rows: list[dict[str, Union[Cell, list[Cell]]]] = Field(default_factory=list, description="Rows, each a mapping column key → cell (numbers in the column's unit; null when not finite) [-]")

    @classmethod
    def of(cls, name: str, rows: list[dict]) -> "Table":
        keys: dict[str, None] = {}
        for r in rows:
            keys.update(dict.fromkeys(r))
        cols = []
        for k in keys:
            try:
                n, u = split_key(k)
            except ValueError:
                n, u = k, ""
            cols.append(Column(key=k, name=n, unit=u))
        return cls(name=name, columns=cols, rows=rows)


class Result(BaseModel):
    """What every analysis returns."""

    model_config = ConfigDict(arbitrary_types_allowed=True, validate_assignment=True)
    kind: str = Field(..., description="Analysis kind [-]")
    scenario: dict = Field(default_factory=dict, description="The scenario as run (JSON) [-]")
    metrics: Metrics = Field(default_factory=Metrics, description="Scalar results, each with its name, unit and value; keyed in Python by 'name [unit]', e.g. 'sleeper.max_peak [m/s^2]' (manifests that stored {'name [unit]': value} are read and converted) [-]")
    tables: dict[str, list[dict[str, Any]]] = Field(default_factory=dict, description="Tables by name, each a list of rows (column key → cell), e.g. the calibration criteria; typed by table_list() [-]")
    series: list[SeriesMeta] = Field(default_factory=list, description="Descriptions of the arrays [-]")
    info: dict[str, Any] = Field(default_factory=dict, description="Other JSON-able results of the analysis, free-form per kind (e.g. the hammer fit's details); a diagnosis also copies its report's keys here, deprecated: read 'diagnosis' (the copy goes in 0.2; docs/ci.md) [-]")
    diagnosis: Optional[DiagnosisReport] = Field(None, description="The typed report of a diagnosis (kind 'diagnose'): verdict, causes, findings with parameters, misfits and gains, evidence, unexplained residual, extended scenario; null for other kinds [-]")
    warnings: list[str] = Field(default_factory=list, description="Warnings raised during the run [-]")
    provenance: Provenance
    arrays: dict[str, np.ndarray] = Field(default_factory=dict, exclude=True)

    @model_validator(mode="before")
    @classmethod
    def _stored_diagnosis(cls, data: Any) -> Any:
        """A diagnosis stored before its report was typed (the report's keys only in ``info``)
        gets its report from there; one that cannot be read so keeps ``info`` alone (the
        browser and the CLI fall back to it) and loads all the same."""
        if (isinstance(data, Mapping) and data.get("kind") == "diagnose" and data.get("diagnosis") is None
                and isinstance(data.get("info"), Mapping) and ("causes" in data["info"] or "findings" in data["info"])):
            try:
                report = DiagnosisReport.from_info(dict(data["info"]))
            except ValueError as exc:  # pydantic's ValidationError is a ValueError
                warnings.warn(f"result manifest: the diagnosis in 'info' does not read as a report ({exc.__class__.__name__}: "
                              f"{str(exc).splitlines()[0]}); 'diagnosis' stays empty", stacklevel=2)
            else:
                data = {**data, "diagnosis": report}
        return data

    def add(self, name: str, values, *, quantity: str, unit: str, axis: str | None = None,
            label: str = "", group: str = "") -> None:
        """Add an array with its metadata."""
        self.arrays[name] = np.asarray(values)
        self.series = [s for s in self.series if s.name != name]
        self.series.append(SeriesMeta(name=name, quantity=quantity, unit=unit, axis=axis,
                                      label=label or name, group=group))

    def table_list(self) -> list[Table]:
        """The tables as :class:`Table` (name, columns with units, rows)."""
        return [Table.of(k, v) for k, v in self.tables.items()]

    def manifest(self) -> dict:
        self.metrics.describe(self.kind)
        return self.model_dump(mode="json")

    def save(self, directory: str | os.PathLike) -> Path:
        """Write manifest.json and arrays.npz atomically into ``directory``."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        for prefix, suffix, name, write in (
                (".arrays.", ".npz", "arrays.npz", lambda fh: np.savez_compressed(fh, **self.arrays)),
                (".manifest.", ".json", "manifest.json",
                 lambda fh: fh.write(json.dumps(self.manifest(), allow_nan=True).encode()))):
            fd, tmp = tempfile.mkstemp(dir=d, prefix=prefix, suffix=suffix)
            try:
                with os.fdopen(fd, "wb") as fh:
                    write(fh)
                os.replace(tmp, d / name)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
        return d

    #: Names of the temporary files :meth:`save` writes before renaming them.
    TEMP_PATTERNS: ClassVar[tuple[str, ...]] = (".arrays.*.npz", ".manifest.*.json")

    @classmethod
    def load(cls, directory: str | os.PathLike) -> "Result":
        d = Path(directory)
        with open(d / "manifest.json") as fh:
            data = json.load(fh)
        with np.load(d / "arrays.npz", allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
        r = cls.model_validate(data)
        r.arrays = arrays
        return r
