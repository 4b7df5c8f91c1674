"""A diagnosis stored before its report was typed, read by the API, the HTML report and the CLI.

tests/data/results/diagnose-before-typed-report.json is a real diagnosis result written by the
code before the typed report (tests/data/README.md): its report only in ``info``.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from backend.api.schemas import ResultOut, clean
from backend.cli_core import print_diagnosis
from backend.report import render_html
from solvers.results import Result

LEGACY = Path(__file__).resolve().parents[1] / "data" / "results" / "diagnose-before-typed-report.json"


def _old(tmp_path) -> tuple[dict, Result]:
    m = json.loads(LEGACY.read_text())
    d = tmp_path / "r"
    d.mkdir()
    (d / "manifest.json").write_text(json.dumps(m))
    np.savez(d / "arrays.npz")
    return m, Result.load(d)


def test_the_api_answers_an_old_diagnosis_with_its_typed_report(tmp_path):
    m, r = _old(tmp_path)
    js = json.loads(ResultOut.of("j1", r, []).model_dump_json())
    info = m["info"]
    assert js["diagnosis"]["verdict"] == info["verdict"] and js["diagnosis"]["causes"] == info["causes"]
    f0 = js["diagnosis"]["findings"][0]
    assert f0["parameters"] == info["findings"][0]["parameters"]
    assert {p["name"]: p["unit"] for p in f0["parameter_table"]}.keys() == info["findings"][0]["parameters"].keys()
    assert js["info"] == clean(info)  # the old keys, as old clients read them


def test_the_html_report_and_the_cli_show_an_old_diagnosis(tmp_path, capsys):
    m, r = _old(tmp_path)
    info = m["info"]
    html = render_html(r)
    assert f"Diagnosis: {info['verdict']}" in html and "Every candidate (first round)" in html
    for row in info["findings"]:
        assert f"<td>{row['cause']}</td>" in html
    if info["accepted"]:
        top = info["accepted"][0]
        assert f"Cause: {top['cause']}" in html and f"{top['gain_pct']:.1f} %" in html
    print_diagnosis(r.diagnosis, r.warnings)
    out = capsys.readouterr().out
    assert f"verdict: {info['verdict']}" in out and f"cause(s): {', '.join(info['causes'])}" in out
    first = info["findings"][0]
    assert f"{first['cause']:<22} claimed={first['claimed']}" in out
    assert all(f"{k} = " in out for k in first["parameters"])


def test_the_cli_says_on_what_a_claim_rests(tmp_path, capsys):
    """A finding claimed on the agreement of two independent fits says so, and one whose two
    fits were compared says whether they agree (the typed report's claim_basis, agreement)."""
    m = json.loads(LEGACY.read_text())
    rows = m["info"]["findings"]
    rows[0].update(claimed=True, claim_basis="agreement", agreement=True)
    if len(rows) > 1:
        rows[1].update(claimed=False, claim_basis=None, agreement=False)
    d = tmp_path / "r"
    d.mkdir()
    (d / "manifest.json").write_text(json.dumps(m))
    np.savez(d / "arrays.npz")
    print_diagnosis(Result.load(d).diagnosis)
    out = capsys.readouterr().out
    assert f"{rows[0]['cause']:<22} claimed on agreement, two fits agree" in out
    if len(rows) > 1:
        assert f"{rows[1]['cause']:<22} claimed=False, two fits disagree" in out
