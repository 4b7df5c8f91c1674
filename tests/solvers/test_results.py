"""The typed result contract (solvers/results.py): metrics are Metric(name, unit, value,
description) in JSON, keyed by ``'name [unit]'`` in Python, and a manifest written before the
typed metrics (``{"name [unit]": value}``) still loads (issue 17 item 1)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pydantic import ValidationError

from solvers.results import Metric, Metrics, Provenance, Result, Table

#: manifest.json as solvers/results.py wrote it before the typed metrics (main at 7e1afd5,
#: generated with that code: metrics a dict keyed by 'name [unit]', NaN written as NaN).
OLD_MANIFEST = (
    '{"kind": "passage", "scenario": {"name": "old"}, "metrics": {"sleeper.max_peak [m/s^2]": 3.25, '
    '"k1 [N/m]": 150000000.0, "sleeper.decay_time [s]": NaN}, "tables": {"springs": [{"element": "pad", '
    '"stiffness [N/m]": 200000000.0}]}, "series": [{"name": "t", "quantity": "time", "unit": "s", "axis": null, '
    '"label": "t", "group": ""}, {"name": "acc_sleeper", "quantity": "acceleration", "unit": "m/s^2", "axis": "t", '
    '"label": "acc_sleeper", "group": "accelerogram"}], "info": {}, "warnings": [], "provenance": {"model": '
    '"passage chain", "package_version": "0.1.0", "scenario_hash": "abababababababababababababababababababababab'
    'abababababababababab", "inputs_hash": "", "created": "2026-11-01T00:00:00+00:00", "steps": [{"name": '
    '"bandpass", "parameters": {"f_low": 1.0, "f_high": 500.0}}]}}')


def old_result_dir(tmp_path):
    d = tmp_path / "old"
    d.mkdir()
    (d / "manifest.json").write_text(OLD_MANIFEST)
    np.savez_compressed(d / "arrays.npz", t=np.array([0.0, 0.5, 1.0]), acc_sleeper=np.array([0.0, 3.25, -1.0]))
    return d


def test_an_old_format_manifest_loads_with_typed_metrics(tmp_path):
    r = Result.load(old_result_dir(tmp_path))
    assert isinstance(r.metrics, Metrics) and len(r.metrics) == 3
    m = r.metrics.metric("sleeper.max_peak [m/s^2]")
    assert (m.name, m.unit, m.value) == ("sleeper.max_peak", "m/s^2", 3.25)
    assert r.metrics["k1 [N/m]"] == 1.5e8 and math.isnan(r.metrics["sleeper.decay_time [s]"])
    assert list(r.metrics) == ["sleeper.max_peak [m/s^2]", "k1 [N/m]", "sleeper.decay_time [s]"]  # order kept
    assert r.provenance.steps[0].parameters == {"f_low": 1.0, "f_high": 500.0}
    assert r.arrays["acc_sleeper"][1] == 3.25
    # saved again, it is the typed form, described from the catalogue, and reads back equal
    r.save(tmp_path / "new")
    stored = json.loads((tmp_path / "new" / "manifest.json").read_text())
    first = stored["metrics"][0]
    assert first["key"] == "sleeper.max_peak [m/s^2]" and first["name"] == "sleeper.max_peak" and first["unit"] == "m/s^2"
    assert first["value"] == 3.25 and first["description"] == "largest (positive) acceleration at the sensor"
    back = Result.load(tmp_path / "new")
    assert back.metrics["k1 [N/m]"] == 1.5e8 and back.metrics.metric("k1 [N/m]").description.startswith("equivalent track spring")


def test_metrics_behave_as_the_mapping_the_solvers_write():
    r = Result(kind="passage", provenance=Provenance(model="m"), metrics={"k1 [N/m]": 2e8})
    r.metrics["a.rms [m/s^2]"] = np.float64(0.5)
    r.metrics.update({"k1 [N/m]": 3e8, "n [-]": np.int64(4)})
    assert dict(r.metrics) == {"k1 [N/m]": 3e8, "a.rms [m/s^2]": 0.5, "n [-]": 4.0}  # replaced in place, order kept
    assert "n [-]" in r.metrics and "n" not in r.metrics and {**r.metrics}["n [-]"] == 4.0
    assert type(r.metrics.metric("n [-]").value) is float
    r.metrics = {"x [s]": 1.0}  # an assignment is validated too
    assert isinstance(r.metrics, Metrics) and r.metrics.metric("x [s]").unit == "s"


@pytest.mark.parametrize("key", ["max_peak", "max_peak []", "[m] x", "peak [m/s^2"])
def test_a_metric_key_without_its_unit_is_refused_naming_it(key):
    m = Metrics()
    with pytest.raises(ValueError, match=r"metric key .*must be 'name \[unit\]'"):
        m[key] = 1.0
    with pytest.raises(ValidationError, match="must be 'name"):
        Metrics.model_validate({key: 1.0})


def test_a_metric_value_that_is_not_a_number_and_a_repeated_metric_are_refused():
    with pytest.raises(ValueError, match=r"metric 'a \[-\]': value 'high' is not a number"):
        Metrics()["a [-]"] = "high"
    with pytest.raises(ValidationError, match=r"metric 'a \[-\]': given twice"):
        Metrics.model_validate([{"name": "a", "unit": "-", "value": 1.0}, {"name": "a", "unit": "-", "value": 2.0}])
    with pytest.raises(ValidationError, match="disagrees with name"):
        Metric.model_validate({"name": "a", "unit": "-", "value": 1.0, "key": "b [-]"})


def test_table_columns_carry_the_units_of_the_row_keys():
    t = Table.of("hits", [{"hit": 1, "peak force [N]": 950.0}, {"hit": 2, "peak force [N]": 990.0, "accepted": True}])
    assert [(c.key, c.name, c.unit) for c in t.columns] == [("hit", "hit", ""), ("peak force [N]", "peak force", "N"),
                                                            ("accepted", "accepted", "")]
    assert t.rows[1]["accepted"] is True and t.rows[0]["hit"] == 1
