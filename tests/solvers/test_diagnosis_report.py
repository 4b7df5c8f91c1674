"""The typed diagnosis report (solvers/diagnosis_report.py; issue 10 item 5, issue 17 item 1).

The stored result in tests/data/results/diagnose-before-typed-report.json is a real diagnosis
(truth world, a 5 cm flat on the second axle, seed 3; tests/data/README.md) written by the
code before the report was typed: its report is only in ``info``. It must load, with its
report typed from there, and agree with what was stored key by key.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from solvers.diagnosis_report import (DIMENSIONLESS, DataSetAssessment, DiagnosisReport, Finding, FindingParameter,
                                      UnexplainedEvent, UnexplainedResidual, parameter_unit)
from solvers.results import Result

LEGACY = Path(__file__).resolve().parents[1] / "data" / "results" / "diagnose-before-typed-report.json"
MODELS = (DiagnosisReport, Finding, FindingParameter, UnexplainedResidual, DataSetAssessment, UnexplainedEvent)


@pytest.fixture(scope="module")
def legacy() -> dict:
    return json.loads(LEGACY.read_text())


def _store(d: Path, manifest: dict) -> Path:
    d.mkdir(parents=True)
    (d / "manifest.json").write_text(json.dumps(manifest))
    np.savez(d / "arrays.npz")
    return d


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.__name__)
def test_every_field_states_meaning_and_unit(model):
    fields = {**model.model_fields, **model.model_computed_fields}
    for name, f in fields.items():
        desc = f.description or ""
        assert re.search(r"\S.* \[[^\]]+\]\S*$", desc), f"{model.__name__}.{name}: description {desc!r} lacks meaning or '[unit]'"


def test_parameter_units_come_from_the_names():
    """The rule that keeps parameters a free mapping: the name's suffix is its unit."""
    assert [parameter_unit(n) for n in ("length_m", "true_speed_m_s", "frequency_at_speed_hz", "gain_pct", "spacing_m")] \
        == ["m", "m/s", "Hz", "%", "m"]
    assert {parameter_unit(n) for n in ("speed_factor", "damping_ratio", *DIMENSIONLESS)} == {"-"}
    assert parameter_unit("spacing") == ""   # a dimensional name without its unit is flagged, not guessed


def test_a_result_stored_before_the_typed_report_loads(legacy, tmp_path):
    assert "diagnosis" not in legacy and legacy["kind"] == "diagnose"
    info = legacy["info"]
    r = Result.load(_store(tmp_path / "old", legacy))
    d = r.diagnosis
    assert isinstance(d, DiagnosisReport)
    assert (d.verdict, d.causes, d.top_cause, d.headline, d.split) == \
        (info["verdict"], info["causes"], info["top_cause"], info["headline"], info["split"])
    assert [f.cause for f in d.findings] == [f["cause"] for f in info["findings"]]
    assert [f.rank for f in d.findings] == list(range(1, len(info["findings"]) + 1))
    for f, raw in zip(d.findings, info["findings"]):
        assert f.parameters == raw["parameters"] and f.claimed == raw["claimed"] and f.gain_pct == raw["gain_pct"]
        for data in ("calibration", "validation"):
            for when in ("before", "after"):
                assert f.misfit(data, f.metric, when) == raw[f"{data}_{raw['metric']}_{when}"]
        assert f.uncertainty == raw["uncertainty"]
        # every parameter the catalogue reported has a stated unit
        assert all(p.unit for p in f.parameter_table), [(p.name, p.unit) for p in f.parameter_table]
    assert [a.cause for a in d.accepted] == [a["cause"] for a in info["accepted"]]
    assert d.unexplained_residual.unexplained == info["unexplained_residual"]["unexplained"]
    assert d.extended_scenario == info["extended_scenario"]
    assert r.info == info  # the stored extras stay as they were
    # saved again, the typed report is stored beside info and reads back equal
    again = Result.load(r.save(tmp_path / "again"))
    assert json.loads((tmp_path / "again" / "manifest.json").read_text())["diagnosis"]["verdict"] == info["verdict"]
    assert again.diagnosis == d


def test_the_stored_flat_is_typed_with_units(legacy, tmp_path):
    d = Result.load(_store(tmp_path / "old", legacy)).diagnosis
    flat = next(f for f in d.findings if f.cause == "wheel_flat")
    table = {p.name: p for p in flat.parameter_table}
    assert table["length_m"].unit == "m" and table["axle"].unit == "-"
    assert table["length_m"].value == flat.parameters["length_m"]
    assert table["length_m"].uncertainty == flat.uncertainty.get("length_m")


def test_a_stored_diagnosis_that_does_not_read_as_a_report_still_loads(legacy, tmp_path):
    bad = json.loads(json.dumps(legacy))
    bad["info"]["findings"][0]["cause"] = "loose_bolt"   # not a cause of the catalogue
    with pytest.warns(UserWarning, match="does not read as a report"):
        r = Result.load(_store(tmp_path / "bad", bad))
    assert r.diagnosis is None and r.info == bad["info"]


def test_the_report_refuses_what_it_does_not_declare(legacy):
    """A new result is validated strictly: a key the diagnosis writes must be in the schema."""
    d = DiagnosisReport.from_info(legacy["info"])
    js = d.model_dump(mode="json")
    assert DiagnosisReport.model_validate(js) == d  # computed parameter_table read back
    js["findings"][0]["spurious_key"] = 1.0
    with pytest.raises(ValueError, match="spurious_key"):
        DiagnosisReport.model_validate(js)
    js["findings"][0].pop("spurious_key")
    js["top_cause"] = "corrugation" if js["causes"][0] != "corrugation" else "wheel_flat"
    with pytest.raises(ValueError, match="top_cause"):
        DiagnosisReport.model_validate(js)
