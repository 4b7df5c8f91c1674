"""`trackvib diagnose` from files, as a user runs it: CSV passages + a nominal scenario file."""
import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import truth_world as tw  # noqa: E402

from backend.cli import main  # noqa: E402

#: every test here diagnoses the truth-world site of the module fixture (~1 min)
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    d = tmp_path_factory.mktemp("diag")
    # a flat of 5 cm on the second axle, hidden in the richer truth world
    scn, passages = tw.make_passages(tw.Hidden(flat=(1, 0.05, 1.0)), seed=3)
    (d / "nominal.json").write_text(scn.model_dump_json())
    files, pf = tw.write_passage_files(d, passages)
    return d, files, [p["reported_speed"] for p in passages], [p["first_axle_time"] for p in passages], pf


def test_diagnose_from_files_names_the_flat(site, capsys):
    d, files, speeds, firsts, pf = site
    out = d / "out"
    args = ["diagnose", "--scenario", str(d / "nominal.json"), *map(str, files), "--profile", str(pf),
            "--out", str(out), "--quiet"]
    for v in speeds:
        args += ["--speed", str(v)]
    for t in firsts:
        args += ["--first-axle", str(t)]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "cause(s): wheel_flat" in printed
    assert "length_m = " in printed  # the fitted parameters, from the typed report
    manifest = json.loads((out / "result.json").read_text())
    from solvers.diagnosis_report import DiagnosisReport
    report = DiagnosisReport.model_validate(manifest["diagnosis"])  # the typed report, as stored
    assert report.causes[0] == "wheel_flat" and report.accepted[0].cause == "wheel_flat"
    assert {p.name: p.unit for p in report.accepted[0].parameter_table}["length_m"] == "m"
    assert manifest["info"]["causes"][0] == "wheel_flat"  # the deprecated copy, for old clients
    assert (out / "report.html").stat().st_size > 10_000
    assert json.loads((out / "extended_scenario.json").read_text())["defects"]["wheel_flats"]


def test_diagnose_bad_input_exits_2(site, capsys):
    d, files, speeds, _, _ = site
    assert main(["diagnose", "--scenario", str(d / "nominal.json"), str(files[0])]) == 2
    assert "--speed: give one reported speed" in capsys.readouterr().err
    assert main(["diagnose", "--scenario", str(d / "nominal.json"), str(d / "missing.csv"), "--speed", "18"]) == 2
    assert "no such measurement file" in capsys.readouterr().err
    bad = d / "nounit.csv"
    bad.write_text("time [s],sleeper\n0,1\n0.001,2\n0.002,3\n")
    assert main(["diagnose", "--scenario", str(d / "nominal.json"), str(bad), "--speed", "18"]) == 2
    err = capsys.readouterr().err
    assert "unit" in err and "Traceback" not in err
