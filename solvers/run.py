"""One entry point for every analysis: ``run(scenario, progress) -> Result``.

Analyses register themselves with :func:`register` (kind → runner). An analysis that fans
out (sweeps, calibration, diagnosis candidates) also registers ``split`` (scenario → list
of independent sub-scenarios) and ``merge`` (scenario, sub-results → Result); the job
engine runs the sub-scenarios in parallel, and :func:`run` runs them in sequence.

Plug-ins add a kind with :func:`register_analysis` (config model + run function + metric
list; docs/plugins.md). They are found by :func:`load_plugins`: the modules of the
``trackvib.analyses`` entry-point group, and the modules the caller names (the service's
``TRACKVIB_ANALYSIS_MODULES``).
"""
from __future__ import annotations

import importlib
import importlib.metadata
from dataclasses import dataclass
from typing import Callable, Iterable, Optional

from solvers.config import Scenario
from solvers.results import Result

Progress = Optional[Callable[[float, str], None]]


@dataclass(frozen=True)
class AnalysisSpec:
    kind: str
    run: Callable[[Scenario, Progress], Result]
    split: Optional[Callable[[Scenario], list]] = None
    merge: Optional[Callable[[Scenario, list], Result]] = None


_ANALYSES: dict[str, AnalysisSpec] = {}
#: kind → cost estimator ``f(scenario) -> solvers.costs.Cost``; kept here, beside the analyses
#: it describes, so that registering one does not import the cost model (and the cost model,
#: which imports the analyses for their sizes, does not form a cycle with this registry).
_ESTIMATES: dict[str, Callable] = {}
_MODULES = ["solvers.passage", "solvers.track.analyses", "solvers.sweep", "solvers.calibration",
            "solvers.diagnosis", "solvers.rig.analysis", "solvers.costs",
            "solvers.turnout.analysis", "solvers.turnout.passage", "solvers.vehicle_dynamics.analysis",
            "solvers.transfer.analysis"]


def register(kind: str, run, split=None, merge=None, estimate=None) -> None:
    """Register analysis ``kind``. ``estimate(scenario) -> solvers.costs.Cost`` predicts its
    memory and time from the sizes and raises ValueError for input ``run`` would refuse
    (checked at submission); without one the service uses a generic estimate."""
    _ANALYSES[kind] = AnalysisSpec(kind, run, split, merge)
    if estimate is not None:
        register_estimate(kind, estimate)


def register_analysis(config, run, metrics: Iterable = (), split=None, merge=None, estimate=None) -> str:
    """Add an analysis kind (a plug-in, docs/plugins.md); returns the kind.

    Parameters
    ----------
    config : type[pydantic.BaseModel]
        The analysis config, with ``kind: Literal['<name>'] = '<name>'``; it joins the
        ``Scenario.analysis`` union (so the API, the CLI and the schema accept it).
    run : callable
        ``run(scenario, progress=None) -> Result``, pure, calling ``progress(fraction, message)``.
    metrics : iterable of (pattern, meaning)
        The metric keys the run writes, ``"name [unit]"`` (``trackvib metrics`` lists them).
    split, merge, estimate
        As for :func:`register`.
    """
    from solvers import config as cfg
    from solvers import metrics as M
    rows = [tuple(r) for r in metrics]
    kind = cfg._kind_of(config)
    M.check_rows(kind, rows)  # before anything is registered: a bad list leaves no half a plug-in
    cfg.register_analysis_model(config)
    M.register(kind, rows)
    register(kind, run, split=split, merge=merge, estimate=estimate)
    return kind


#: Entry-point group of analysis plug-ins: ``name = "package.module"`` (imported; its import
#: calls register_analysis) or ``"package.module:function"`` (imported, then called).
ENTRY_POINT_GROUP = "trackvib.analyses"
_PLUGINS_LOADED: set[str] = set()


def load_plugins(modules: Iterable[str] = (), builtin: bool = True) -> list[str]:
    """Import the built-in analyses (unless ``builtin`` is False: a process that only needs the
    contract), the ``trackvib.analyses`` entry points (once per process) and ``modules``;
    returns the analysis kinds registered. A plug-in that fails to import raises, naming it:
    a service must not start without an analysis it was told to offer."""
    if builtin:
        _load()
    if ENTRY_POINT_GROUP not in _PLUGINS_LOADED:
        for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            try:
                obj = ep.load()
            except Exception as exc:  # any error of a third-party import: name the entry point
                raise ImportError(f"analysis plug-in {ep.name} = {ep.value!r} (entry point {ENTRY_POINT_GROUP}): "
                                  f"{type(exc).__name__}: {exc}") from exc
            if callable(obj) and ep.attr:
                obj()
        _PLUGINS_LOADED.add(ENTRY_POINT_GROUP)
    for m in modules:
        importlib.import_module(m)
    return sorted(_ANALYSES)


def register_estimate(kind: str, estimate: Callable) -> None:
    """Register the cost estimator (and up-front checks) ``estimate(scenario) -> Cost`` of ``kind``."""
    _ESTIMATES[kind] = estimate


def _load() -> None:
    for m in _MODULES:
        try:
            importlib.import_module(m)
        except ModuleNotFoundError as exc:
            if exc.name != m:  # a real missing dependency inside an existing module
                raise


def analyses() -> dict[str, AnalysisSpec]:
    _load()
    return dict(_ANALYSES)


def spec(kind: str) -> AnalysisSpec:
    a = analyses()
    if kind not in a:
        raise ValueError(f"analysis.kind: {kind!r} is not available; available: {', '.join(sorted(a))}")
    return a[kind]


def split(scenario: Scenario) -> Optional[list]:
    """Independent sub-tasks of a fan-out analysis, or None."""
    s = spec(scenario.analysis.kind)
    return s.split(scenario) if s.split else None


def check_finite(result: Result, kind: str) -> Result:
    """Refuse a result whose arrays hold NaN or infinite values (ValueError naming them).

    Metrics are not checked here: a NaN metric is the service's "undefined" (null in JSON, and a
    gate on it fails, see backend/client.py); the analyses that can diverge refuse that themselves.
    """
    import numpy as np
    bad = [k for k, a in result.arrays.items()
           if np.asarray(a).dtype.kind in "fc" and not np.all(np.isfinite(a))]
    if bad:
        more = f" and {len(bad) - 5} more" if len(bad) > 5 else ""
        raise ValueError(f"analysis.kind = {kind!r}: the result holds non-finite values in {', '.join(bad[:5])}{more}; "
                         "the model diverged or an input is out of its range (check analysis.options)")
    return result


def merge(scenario: Scenario, results: list) -> Result:
    return check_finite(spec(scenario.analysis.kind).merge(scenario, results), scenario.analysis.kind)


def run(scenario: Scenario, progress: Progress = None) -> Result:
    """Run the scenario's analysis. ``progress(fraction, message)`` may raise to cancel."""
    s = spec(scenario.analysis.kind)
    if s.split is not None:
        parts = s.split(scenario)
        results = []
        for i, p in enumerate(parts):
            sub = None if progress is None else (
                lambda f, m, i=i: progress((i + f) / len(parts), m))
            results.append(run_part(p, sub))
        return check_finite(s.merge(scenario, results), scenario.analysis.kind)
    return check_finite(s.run(scenario, progress), scenario.analysis.kind)


def run_part(part, progress: Progress = None):
    """Run one sub-task produced by ``split``: a Scenario, or a (callable, args) pair."""
    if isinstance(part, Scenario):
        return run(part, progress)
    func, args = part
    return func(*args, progress=progress)
