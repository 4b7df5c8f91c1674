"""Replace references to uploads in a scenario by the uploaded data (at submission).

The solvers take measured data inline (``calibration.measured``, ``diagnose.passages[i]
.records``); users give the ids of their uploads instead. Resolving at submission means
the job carries its data (the scenario hash covers it, a re-run needs no upload), and
ownership is checked against the submitting user (someone else's id is "not found").

- ``analysis.measurement_id = "ID"`` or ``"ID:channel"`` (calibration) → ``analysis.measured``
- ``analysis.passages[i].measurement_id`` (or ``measurement_ids``) → ``records`` (every
  channel of each upload), ``rail_profile_id`` → ``rail_profile``.
- hammer_record: ``analysis.measurement_id`` (one upload holding both channels) with
  ``force_channel`` and ``response_channel`` → ``analysis.force`` and ``analysis.response``;
  decay_rate: the same for each ``analysis.tests[i]``; laser_record: ``force_channel`` and
  ``velocity_channel`` → ``analysis.force``/``analysis.velocity``, and ``analysis.hammer`` as a hammer test.
- rig: ``analysis.profile_id`` (a rail-profile upload) → ``analysis.profile``;
  ``analysis.measurement_id = "ID"`` or ``"ID:channel"`` (a displacement record) → ``analysis.record``.
- vehicle_dynamics: ``analysis.irregularities.survey_ids = {form: ID}`` (profile uploads, one per
  irregularity form of paper 003 eq 6) → ``analysis.irregularities.survey``.

The work happens in a request process (:mod:`backend.api.prepare`): :func:`upload_refs`
lists the ids a scenario names, the API checks them against the database (ownership), and
:func:`resolve_with` reads the parsed series files of the owned ones.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

from solvers.config import Scenario
from solvers.timeseries import upgrade_profile_dict

from .errors import RequestError

#: ref -> {"path": absolute path of series.json, "kind": "measurement"|"profile", "channels": [names]}
Uploads = dict[str, dict]


def upload_refs(scenario: Scenario) -> list[tuple[str, str]]:
    """(measurement id, field) of every upload a scenario refers to."""
    a = scenario.analysis
    out = []
    if a.kind == "calibration" and getattr(a, "measured", None) is None and getattr(a, "measurement_id", None):
        out.append((str(a.measurement_id).partition(":")[0], "analysis.measurement_id"))
    if a.kind == "hammer_record" and (a.force is None or a.response is None) and a.measurement_id:
        out.append((str(a.measurement_id).partition(":")[0], "analysis.measurement_id"))
    if a.kind == "laser_record":
        if (a.force is None or a.velocity is None) and a.measurement_id:
            out.append((str(a.measurement_id).partition(":")[0], "analysis.measurement_id"))
        h = a.hammer
        if h is not None and (h.force is None or h.response is None) and h.measurement_id:
            out.append((str(h.measurement_id).partition(":")[0], "analysis.hammer.measurement_id"))
    if a.kind == "decay_rate":
        for i, t in enumerate(a.tests):
            if (t.force is None or t.response is None) and t.measurement_id:
                out.append((str(t.measurement_id).partition(":")[0], f"analysis.tests.{i}.measurement_id"))
    if a.kind == "rig":
        if a.input == "profile" and a.profile is None and a.profile_id:
            out.append((str(a.profile_id).partition(":")[0], "analysis.profile_id"))
        if a.input == "record" and a.record is None and a.measurement_id:
            out.append((str(a.measurement_id).partition(":")[0], "analysis.measurement_id"))
    if a.kind == "vehicle_dynamics" and a.irregularities.survey is None:
        for form, ref in a.irregularities.survey_ids.items():
            out.append((str(ref).partition(":")[0], f"analysis.irregularities.survey_ids.{form}"))
    if a.kind == "diagnose":
        for i, p in enumerate(a.passages):
            if not isinstance(p, dict):
                continue
            refs = p.get("measurement_ids") or ([p["measurement_id"]] if "measurement_id" in p else [])
            if not isinstance(refs, list):
                raise RequestError(422, f"analysis.passages.{i}.measurement_ids: must be a list of upload ids")
            for r in refs:
                out.append((str(r).partition(":")[0], f"analysis.passages.{i}.measurement_id"))
            if "rail_profile_id" in p:
                out.append((str(p["rail_profile_id"]).partition(":")[0], f"analysis.passages.{i}.rail_profile_id"))
    return out


def _reader(uploads: Uploads) -> Callable[[str, str], tuple[list[dict], str]]:
    def series(ref: str, field: str) -> tuple[list[dict], str]:
        mid, _, channel = str(ref).partition(":")
        m = uploads.get(mid)
        if m is None:
            raise RequestError(404, f"{field}: measurement {mid!r} not found (upload it to /api/v1/measurements)")
        s = json.loads(Path(m["path"]).read_text())
        if m["kind"] == "profile":  # uploads stored before the one profile model say x, z
            s = [upgrade_profile_dict(x) for x in s]
        if channel:
            s = [x for x in s if x.get("channel") == channel]
            if not s:
                raise RequestError(422, f"{field}: measurement {mid!r} has no channel {channel!r}; channels: "
                                        f"{', '.join(m.get('channels', []))}")
        return s, m["kind"]
    return series


def resolve_with(scenario: Scenario, uploads: Uploads) -> Scenario:
    """The scenario with every upload reference replaced by the upload's data."""
    read = _reader(uploads)
    a = scenario.analysis
    kind = a.kind
    if kind == "calibration" and getattr(a, "measured", None) is None and getattr(a, "measurement_id", None):
        series, mkind = read(a.measurement_id, "analysis.measurement_id")
        if mkind != "measurement":
            raise RequestError(422, f"analysis.measurement_id: {a.measurement_id!r} is a rail profile, not a time series")
        if len(series) != 1:
            raise RequestError(422, f"analysis.measurement_id: measurement has {len(series)} channels "
                                    f"({', '.join(s['channel'] for s in series)}); write 'ID:channel'")
        d = scenario.model_dump(mode="json")
        d["analysis"]["measured"] = series[0]
        return Scenario.model_validate(d)
    if kind == "hammer_record" and (a.force is None or a.response is None) and a.measurement_id:
        d = scenario.model_dump(mode="json")
        _hammer_channels(read, a, d["analysis"], "analysis")
        return Scenario.model_validate(d)
    if kind == "laser_record" and (((a.force is None or a.velocity is None) and a.measurement_id)
                                   or (a.hammer is not None and (a.hammer.force is None or a.hammer.response is None)
                                       and a.hammer.measurement_id)):
        d = scenario.model_dump(mode="json")
        if (a.force is None or a.velocity is None) and a.measurement_id:
            _channels(read, a, d["analysis"], "analysis", (("force", "force"), ("velocity", "velocity")))
        h = a.hammer
        if h is not None and (h.force is None or h.response is None) and h.measurement_id:
            _hammer_channels(read, h, d["analysis"]["hammer"], "analysis.hammer")
        return Scenario.model_validate(d)
    if kind == "decay_rate" and any((t.force is None or t.response is None) and t.measurement_id for t in a.tests):
        d = scenario.model_dump(mode="json")
        for i, t in enumerate(a.tests):
            if (t.force is None or t.response is None) and t.measurement_id:
                _hammer_channels(read, t, d["analysis"]["tests"][i], f"analysis.tests.{i}")
        return Scenario.model_validate(d)
    if kind == "diagnose" and any(isinstance(p, dict) and ({"measurement_id", "measurement_ids", "rail_profile_id", "survey_datum"} & set(p))
                                  for p in a.passages):
        d = scenario.model_dump(mode="json")
        out = []
        for i, p in enumerate(d["analysis"]["passages"]):
            p = dict(p)
            refs = p.pop("measurement_ids", None) or ([p.pop("measurement_id")] if "measurement_id" in p else [])
            if refs:
                recs = list(p.get("records") or [])
                for r in refs:
                    recs += read(r, f"analysis.passages.{i}.measurement_id")[0]
                p["records"] = recs
            if "rail_profile_id" in p:
                s, mkind = read(p.pop("rail_profile_id"), f"analysis.passages.{i}.rail_profile_id")
                if mkind != "profile":
                    raise RequestError(422, f"analysis.passages.{i}.rail_profile_id: not a rail profile upload")
                p["rail_profile"] = _place_survey(s[0]["position"], s[0]["elevation"], p, i)
            out.append(p)
        d["analysis"]["passages"] = out
        return Scenario.model_validate(d)
    if kind == "rig" and ((a.input == "profile" and a.profile is None and a.profile_id)
                          or (a.input == "record" and a.record is None and a.measurement_id)):
        d = scenario.model_dump(mode="json")
        if a.input == "profile":
            series, mkind = read(a.profile_id, "analysis.profile_id")
            if mkind != "profile":
                raise RequestError(422, f"analysis.profile_id: {a.profile_id!r} is a time series, not a rail profile "
                                        "(upload the profile with kind 'profile', or use input 'record')")
            d["analysis"]["profile"] = series[0]  # with its source: the file, units and processing
        else:
            series, mkind = read(a.measurement_id, "analysis.measurement_id")
            if mkind != "measurement":
                raise RequestError(422, f"analysis.measurement_id: {a.measurement_id!r} is a rail profile; use input 'profile' "
                                        "and analysis.profile_id")
            if len(series) != 1:
                raise RequestError(422, f"analysis.measurement_id: measurement has {len(series)} channels "
                                        f"({', '.join(x['channel'] for x in series)}); write 'ID:channel'")
            if series[0].get("quantity") != "displacement":
                raise RequestError(422, f"analysis.measurement_id: channel {series[0].get('channel')!r} is a "
                                        f"{series[0].get('quantity')} record; the rig imposes a displacement [m]")
            d["analysis"]["record"] = series[0]
        return Scenario.model_validate(d)
    if kind == "vehicle_dynamics" and a.irregularities.survey is None and a.irregularities.survey_ids:
        import numpy as np
        prof = {}
        for form, ref in a.irregularities.survey_ids.items():
            series, mkind = read(ref, f"analysis.irregularities.survey_ids.{form}")
            if mkind != "profile":
                raise RequestError(422, f"analysis.irregularities.survey_ids.{form}: {ref!r} is a time series, not a profile "
                                        "(upload it with kind 'profile': a position column and the irregularity [m])")
            prof[form] = (np.asarray(series[0]["position"], float), np.asarray(series[0]["elevation"], float))
        x = next(iter(prof.values()))[0]
        d = scenario.model_dump(mode="json")
        d["analysis"]["irregularities"]["survey"] = {"position": x.tolist(), **{
            f: (np.interp(x, *prof[f]).tolist() if f in prof else [0.0] * x.size)
            for f in ("gauge", "alignment", "cross_level", "vertical")}}
        return Scenario.model_validate(d)
    return scenario


def _hammer_channels(read, a, out: dict, where: str) -> None:
    """Put the force and response channels of ``a.measurement_id`` into ``out`` (a hammer test)."""
    _channels(read, a, out, where, (("force", "force"), ("response", "response")))


def _channels(read, a, out: dict, where: str, roles) -> None:
    """Put the channels named by ``a.<role>_channel`` of ``a.measurement_id`` into ``out[<role>]``."""
    series, mkind = read(str(a.measurement_id).partition(":")[0], f"{where}.measurement_id")
    if mkind != "measurement":
        raise RequestError(422, f"{where}.measurement_id: {a.measurement_id!r} is a rail profile, not a time series")
    names = [x.get("channel") for x in series]
    for role, _ in roles:
        ch = getattr(a, f"{role}_channel")
        if getattr(a, role) is not None:
            continue
        if not ch:
            raise RequestError(422, f"{where}.{role}_channel: name the {role} channel of the upload ({', '.join(names)})")
        pick = [x for x in series if x.get("channel") == ch]
        if not pick:
            raise RequestError(422, f"{where}.{role}_channel: measurement has no channel {ch!r}; channels: {', '.join(names)}")
        out[role] = pick[0]


def _place_survey(x, z, p: dict, i: int) -> dict:
    """An uploaded survey in the scenario's coordinates: ``survey_datum`` [m] is the survey
    chainage of the scenario's x = 0 (default 0), ``survey_direction`` 'increasing' (default)
    or 'decreasing' chainage in the direction of travel, ``survey_positive`` 'up' (default) or
    'down' (dips positive). The keys are taken out of the passage."""
    import math

    datum = p.pop("survey_datum", 0.0)
    direction = p.pop("survey_direction", "increasing")
    positive = p.pop("survey_positive", "up")
    where = f"analysis.passages.{i}"
    if not isinstance(datum, (int, float)) or isinstance(datum, bool) or not math.isfinite(datum):
        raise RequestError(422, f"{where}.survey_datum: a chainage in metres (a finite number), got {datum!r}")
    if direction not in ("increasing", "decreasing"):
        raise RequestError(422, f"{where}.survey_direction: 'increasing' or 'decreasing', got {direction!r}")
    if positive not in ("up", "down"):
        raise RequestError(422, f"{where}.survey_positive: 'up' or 'down', got {positive!r}")
    sx = -1.0 if direction == "decreasing" else 1.0
    sz = -1.0 if positive == "down" else 1.0
    pts = sorted((sx * (float(a) - datum), sz * float(b)) for a, b in zip(x, z))
    return {"position": [a for a, _ in pts], "elevation": [b for _, b in pts]}  # solvers.timeseries.RailProfile
