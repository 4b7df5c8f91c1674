"""The trackvib command line: presets, run, validate, bad input."""
import json
import subprocess
import sys

import pytest

from backend.cli import main


def test_presets_lists_solares(capsys):
    assert main(["presets"]) == 0
    assert "solares-feve" in capsys.readouterr().out


@pytest.mark.slow  # > 10 s: full suite only (make test)
def test_run_preset_writes_json_csv_html(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "--preset", "solares-feve", "--out", str(out), "--quiet"]) == 0
    manifest = json.loads((out / "result.json").read_text())
    assert manifest["kind"] == "passage"
    assert (out / "t.csv").read_text().splitlines()[0].startswith("t [s],acc_sleeper [m/s^2]")
    html = (out / "report.html").read_text()
    for title in ("Predicted accelerograms", "Amplitude spectra", "1/3-octave", "Attenuation with depth"):
        assert title in html
    assert "plotly" in html.lower()


def test_bad_scenario_names_the_field(tmp_path, capsys):
    from solvers.presets import get_preset
    data = get_preset("solares-feve").model_dump(mode="json")
    data["track"]["layers"][2]["nu"] = 0.7
    data["train"]["cars"][0]["unsprung_mass"] = -1
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(data))
    assert main(["run", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "track.layers.2.nu" in err and "0.5" in err
    assert "train.cars.0.unsprung_mass" in err


def test_malformed_json_and_unknown_preset(tmp_path, capsys):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    assert main(["run", str(p)]) == 2
    assert "not valid JSON" in capsys.readouterr().err
    assert main(["run", "--preset", "nope"]) == 2
    assert "unknown preset 'nope'" in capsys.readouterr().err


def test_unsorted_profile_is_refused(tmp_path, capsys):
    p = tmp_path / "s.json"
    p.write_text(json.dumps({"preset": "solares-feve", "changes": {
        "rail_profile": {"position": [0, 2, 1], "elevation": [0, 0, 0]}}}))
    assert main(["run", str(p)]) == 2
    assert "strictly increasing" in capsys.readouterr().err


def test_console_script_exits_nonzero_on_error():
    r = subprocess.run([sys.executable, "-m", "backend.cli", "run", "/nonexistent.json"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "no such scenario file" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_run_the_tradys_rig(tmp_path, capsys):
    """`trackvib run` on the rig (short form of the preset): CSVs, report with one PSD figure per unit, and a
    bad Baumgarte constant named."""
    p = tmp_path / "rig.json"
    p.write_text(json.dumps({"preset": "tradys", "changes": {"analysis.duration": 1.5}}))
    out = tmp_path / "rig"
    assert main(["run", str(p), "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "rig" in printed and "amplification_peak_frequency [Hz]" in printed
    assert (out / "time.csv").read_text().splitlines()[0].startswith("time [s],rig.imposed [m],rig.achieved [m]")
    html = (out / "report.html").read_text()
    assert "Amplitude spectra [N^2/Hz]" in html and "Amplitude spectra [m^2/Hz]" in html
    p.write_text(json.dumps({"preset": "tradys", "changes": {"analysis.alpha": 0}}))
    assert main(["run", str(p), "--out", str(out)]) == 2
    assert "analysis.alpha" in capsys.readouterr().err


@pytest.mark.slow
def test_run_the_seville_scaled_bogie(tmp_path, capsys):
    """`trackvib run` on paper 003's scaled bogie (the preset shortened to the 15 m tangent): CSVs with the
    wheelset's lateral displacement, the hunting metrics; a negative conicity and a run past the track's end named."""
    p = tmp_path / "vd.json"
    p.write_text(json.dumps({"preset": "seville-scaled-bogie", "changes": {"analysis.distance": 20.0}}))
    out = tmp_path / "vd"
    assert main(["run", str(p), "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "vehicle_dynamics" in printed and "hunting_frequency_linear [Hz]" in printed and "critical_speed [m/s]" in printed
    head = (out / "time.csv").read_text().splitlines()[0]
    assert head.startswith("time [s],") and "wheelset1.lateral_displacement [m]" in head
    assert "Y_over_Q" in (out / "time.csv").read_text().splitlines()[0]
    p.write_text(json.dumps({"preset": "seville-scaled-bogie", "changes": {"analysis.contact.conicity": -0.1}}))
    assert main(["run", str(p), "--out", str(out)]) == 2
    assert "analysis.contact.conicity" in capsys.readouterr().err
    p.write_text(json.dumps({"preset": "seville-scaled-bogie", "changes": {"analysis.distance": 95.0}}))
    assert main(["run", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "analysis.distance" in err and "Traceback" not in err


def _hammer_csv(path, double=None):
    from solvers.transfer.synthetic import impact_record, sdof_receptance
    H = lambda f: sdof_receptance(f, 200.0, 1e8, 2e4)  # noqa: E731
    t, x, y = impact_record(H, 4096.0, times=[0.5, 1.5, 2.5], duration=3.5, double=double, noise_response=0.01)
    rows = ["time [s],F [kN],a [g]"] + [f"{t[i]:.8f},{x[i] / 1e3:.9g},{y[i] / 9.80665:.9g}" for i in range(t.size)]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_hammer_command_reports_hits_and_fits(tmp_path, capsys):
    f = _hammer_csv(tmp_path / "hammer.csv", double={1: (0.004, 0.4)})
    rc = main(["hammer", str(f), "--force-channel", "F", "--response-channel", "a", "--location", "sleeper",
               "--fit", "track.ballast.stiffness", "--max-frequencies", "30", "--out", str(tmp_path / "out"), "--no-html"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "3 hits, 2 accepted" in out and "REJECTED: double hit" in out
    assert "fitted track.ballast.stiffness" in out
    sc = json.loads((tmp_path / "out" / "fitted_scenario.json").read_text())
    assert sc["analysis"]["kind"] == "receptance"
    assert json.loads((tmp_path / "out" / "result.json").read_text())["kind"] == "hammer_record"


def test_hammer_command_errors_name_the_option(tmp_path, capsys):
    f = _hammer_csv(tmp_path / "hammer.csv")
    assert main(["hammer", str(f), "--force-channel", "X", "--response-channel", "a"]) == 2
    assert "--force-channel: hammer.csv has no channel 'X'; channels: F, a" in capsys.readouterr().err
    # the force given as the response: refused by the contract, naming the field
    assert main(["hammer", str(f), "--force-channel", "a", "--response-channel", "F", "--out", str(tmp_path / "o")]) == 2
    assert "hammer channel must be a force" in capsys.readouterr().err


def test_decay_command_prints_the_bands(tmp_path, capsys):
    import numpy as np

    from solvers.transfer.synthetic import impact_record, sdof_receptance
    pts = []
    for i, xn in enumerate([0.0, 0.5, 1.0, 1.5, 2.0, 3.0]):
        H = lambda f, xn=xn: sdof_receptance(f, 200.0, 1e8, 2e4) * np.exp(-0.8 * xn)  # noqa: E731
        t, x, y = impact_record(H, 4096.0, times=[0.2, 0.7], duration=1.2)
        p = tmp_path / f"x{i}.csv"
        p.write_text("time [s],F [N],a [m/s^2]\n" + "\n".join(f"{t[k]:.8f},{x[k]:.9g},{y[k]:.9g}" for k in range(t.size)))
        pts += ["--point", f"{xn}={p}"]
    rc = main(["decay", *pts, "--force-channel", "F", "--response-channel", "a", "--f-max", "1000",
               "--out", str(tmp_path / "out"), "--no-html"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "decay rate from 6 hammer tests (0–3 m)" in out and "no limit curve" in out
    assert "model [dB/m]" in out and "misfit to the model" in out
    assert main(["decay", "--point", "zero=a.csv", "--force-channel", "F", "--response-channel", "a"]) == 2
    assert "--point: expected DISTANCE=FILE" in capsys.readouterr().err


def test_laser_command_estimates_a_compliance(tmp_path, capsys):
    # the spot over 0.2 m sleepers at 0.6 m at 10 m/s; the "track" a pure compliance 1e-9 m/N
    # (velocity by central difference: sin(ωΔt)/(ωΔt) ≥ 0.98 up to 500 Hz at 10 kHz)
    import numpy as np
    fs, n = 10000.0, 20000
    rng = np.random.default_rng(1)
    F = 1e5 + 1e4 * rng.standard_normal(n)
    v = 1e-9 * np.gradient(F, 1 / fs)
    p = tmp_path / "laser.csv"
    p.write_text("time [s],Fc [kN],ldv [mm/s]\n" + "\n".join(f"{k / fs:.6f},{F[k] / 1e3:.9g},{v[k] * 1e3:.9g}" for k in range(n)))
    rc = main(["laser", str(p), "--force-channel", "Fc", "--velocity-channel", "ldv", "--wheel-position", "-0.3",
               "--speed", "10", "--sleeper-spacing", "0.6", "--sleeper-width", "0.2", "--no-model",
               "--out", str(tmp_path / "out"), "--no-html"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "33 sleepers, 199 samples" in out or "33 sleepers, 200 samples" in out   # d/v·fs = 200, strict '<' of eq 10
    res = json.loads((tmp_path / "out" / "result.json").read_text())
    assert res["kind"] == "laser_record"
    import csv
    rows = list(csv.DictReader((tmp_path / "out" / "frequency.csv").open()))
    mag = [float(r["laser.H1.magnitude [m/N]"]) for r in rows if 150 <= float(r["frequency [Hz]"]) <= 500]
    assert len(mag) > 10 and all(abs(m / 1e-9 - 1) < 0.05 for m in mag)
    assert main(["laser", str(p), "--force-channel", "Fc", "--velocity-channel", "v", "--wheel-position", "0"]) == 2
    assert "--velocity-channel: laser.csv has no channel 'v'" in capsys.readouterr().err
    # the hammer reference file's channels are named by their own options
    assert main(["laser", str(p), "--force-channel", "Fc", "--velocity-channel", "ldv", "--wheel-position", "0",
                 "--hammer", str(p), "--hammer-force-channel", "X", "--hammer-response-channel", "ldv"]) == 2
    assert "--hammer-force-channel: laser.csv has no channel 'X'" in capsys.readouterr().err


def test_scenario_file_with_the_old_profile_names_loads_with_a_warning(tmp_path, capsys):
    """A scenario JSON written when the rail profile's arrays were x/z still loads, to the same
    scenario (same hash), and the command line says which names to write instead."""
    from backend.cli_core import load_scenario
    from solvers.presets import get_preset
    ref = get_preset("solares-feve")
    d = ref.model_dump(mode="json")
    prof = d["rail_profile"]
    d["rail_profile"] = {"x": prof["position"], "z": prof["elevation"]}
    p = tmp_path / "old.json"
    p.write_text(json.dumps(d))
    sc = load_scenario(str(p))
    assert sc.scenario_hash() == ref.scenario_hash()
    err = capsys.readouterr().err
    assert "warning" in err and "'x' and 'z' are deprecated" in err and "'position' and 'elevation'" in err
    p.write_text(json.dumps(ref.model_dump(mode="json")))
    assert load_scenario(str(p)).scenario_hash() == ref.scenario_hash()
    assert "deprecated" not in capsys.readouterr().err


def test_changes_reach_a_sample_of_the_rail_profile():
    """Dotted changes address one sample of a profile array (sweeps, fits, preset changes)."""
    from solvers.config import get_field, with_changes
    from solvers.presets import get_preset
    s = get_preset("solares-feve")
    z3 = float(s.rail_profile.elevation[3])
    assert get_field(s, "rail_profile.elevation.3") == z3
    s2 = with_changes(s, {"rail_profile.elevation.3": z3 + 1e-4})
    assert s2.rail_profile.elevation[3] == z3 + 1e-4 and s2.rail_profile.elevation[4] == s.rail_profile.elevation[4]
    assert s.rail_profile.elevation[3] == z3  # the original is untouched (frozen, read-only arrays)
    with pytest.raises(ValueError, match="rail_profile.elevation.100000: no such scenario field"):
        get_field(s, "rail_profile.elevation.100000")
