"""The HTML report (backend/report.py) reads the typed result: each metric's name, value, unit
and meaning in columns of their own, the tables under their names, the provenance's fields and
processing steps (issue 17), also for a result stored by older code."""
from __future__ import annotations

from backend.report import render_html
from solvers.results import Result
from tests.solvers.test_results import old_result_dir


def test_report_of_an_old_result_shows_typed_metrics_tables_and_provenance(tmp_path):
    html = render_html(Result.load(old_result_dir(tmp_path)))
    assert "<th>metric</th><th>value</th><th>unit</th><th>meaning</th>" in html
    assert ("<tr><td>sleeper.max_peak</td><td>3.25</td><td>m/s^2</td>"
            "<td>largest (positive) acceleration at the sensor</td></tr>") in html
    assert "<h3>springs</h3>" in html and "<td>pad</td><td>2e+08</td>" in html
    assert "<td>passage chain</td><td>0.1.0</td><td>" + "ab" * 32 + "</td>" in html
    assert '<td>bandpass</td><td>{&quot;f_low&quot;: 1.0, &quot;f_high&quot;: 500.0}</td>' in html
