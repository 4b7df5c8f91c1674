"""Measurement uploads through the API (readers of backend.io; reference files in tests/data,
synthetic 100 Hz sine of 0.5 g, see tests/data/README.md)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[1] / "data"
G = 9.80665  # standard gravity [m/s²], CGPM 1901


@pytest.fixture
def c(app_env):
    return app_env["client"]


def up(c, H, name, content, **form):
    return c.post("/api/v1/measurements", files={"file": (name, content)}, data=form, headers=H)


@pytest.mark.parametrize("fname,form", [("sine_comma.csv", {}), ("sine_v5.mat", {}), ("sine_v73.mat", {}),
                                        ("sine_ascii.uff", {}), ("sine_binary.uff", {}), ("sine.tdms", {}),
                                        ("sine.h5", {}), ("sine_int16.wav", {"unit": "g", "calibration": "2.0"})])
def test_every_format_reads_to_si(c, app_env, fname, form):
    A = app_env["alice"]
    r = up(c, A, fname, (DATA / fname).read_bytes(), **form)
    assert r.status_code == 201, r.text
    m = r.json()
    assert m["channels"][0]["unit"] == "m/s^2" and m["channels"][0]["fs"] == pytest.approx(2048, rel=1e-5)
    d = c.get(f"/api/v1/measurements/{m['id']}/data", headers=A).json()
    a = np.asarray(d["series"][0]["data"])
    # amplitude 0.5 g → 4.903325 m/s²; WAV quantisation ≤ 6.1e-5 relative (README)
    assert np.max(np.abs(a)) == pytest.approx(0.5 * G, rel=2e-4)


def test_profile_upload(c, app_env):
    A = app_env["alice"]
    r = up(c, A, "profile.csv", (DATA / "profile.csv").read_bytes(), kind="profile")
    assert r.status_code == 201, r.text
    assert r.json()["kind"] == "profile" and r.json()["channels"][0]["unit"] == "m"


def test_bad_uploads_are_4xx_and_nothing_is_lost(c, app_env):
    A = app_env["alice"]
    keep = up(c, A, "keep.csv", (DATA / "sine_comma.csv").read_bytes()).json()
    # 0-byte file
    r = up(c, A, "empty.csv", b"")
    assert r.status_code == 422 and "empty" in r.json()["detail"]
    # over the limit (200 kB in this app)
    r = up(c, A, "big.csv", b"time [s],a [g]\n" + b"0.0,1.0\n" * 40_000)
    assert r.status_code == 413 and "limit" in r.json()["detail"]
    # no unit: rejected with how to declare it
    r = up(c, A, "nounit.csv", b"time [s],a1\n0,0.1\n0.001,0.2\n0.002,0.1\n0.003,0.0\n")
    assert r.status_code == 422 and "unit" in r.json()["detail"].lower()
    assert up(c, A, "nounit.csv", b"time [s],a1\n0,0.1\n0.001,0.2\n0.002,0.1\n0.003,0.0\n", unit="g").status_code == 201
    # wrong units: a velocity where an acceleration is expected
    r = up(c, A, "vel.csv", b"time [s],v [mm/s]\n0,0.1\n0.001,0.2\n0.002,0.1\n")
    assert r.status_code == 422 and "mm/s" in r.json()["detail"]
    # NaNs
    r = up(c, A, "nan.csv", b"time [s],a [g]\n0,0.1\n0.001,nan\n0.002,0.1\n0.003,0.0\n")
    assert r.status_code == 422 and ("nan" in r.json()["detail"].lower() or "finite" in r.json()["detail"].lower())
    # truncated / corrupt binaries
    for f in ("sine_v5.mat", "sine.tdms", "sine.h5", "sine_binary.uff"):
        raw = (DATA / f).read_bytes()
        r = up(c, A, f, raw[: len(raw) // 3])
        assert 400 <= r.status_code < 500, (f, r.status_code, r.text)
        assert r.json()["detail"], f
    r = up(c, A, "noise.bin", bytes(range(256)) * 10)
    assert r.status_code == 422 and "format" in r.json()["detail"]
    assert c.get("/api/v1/health").json()["status"] == "ok"
    assert c.get(f"/api/v1/measurements/{keep['id']}", headers=A).status_code == 200
    assert len(c.get(f"/api/v1/measurements/{keep['id']}/data", headers=A).json()["series"]) == 2


def test_upload_filename_cannot_escape_the_data_dir(c, app_env):
    A = app_env["alice"]
    data_dir = app_env["settings"].data_dir.resolve()
    r = up(c, A, "../../../../tmp/evil.csv", (DATA / "sine_comma.csv").read_bytes())
    assert r.status_code == 201
    m = r.json()
    assert m["filename"] == "evil.csv"
    files = [p.resolve() for p in data_dir.rglob("*") if p.is_file()]
    assert all(p.is_relative_to(data_dir) for p in files)
    assert not Path("/tmp/evil.csv").exists()


def test_measurements_are_per_user_and_deletable(c, app_env):
    A, B = app_env["alice"], app_env["bob"]
    m = up(c, A, "mine.csv", (DATA / "sine_comma.csv").read_bytes()).json()
    for url in (f"/api/v1/measurements/{m['id']}", f"/api/v1/measurements/{m['id']}/data"):
        assert c.get(url, headers=B).status_code == 404
    assert c.delete(f"/api/v1/measurements/{m['id']}", headers=B).status_code == 404
    assert m["id"] not in [x["id"] for x in c.get("/api/v1/measurements", headers=B).json()["measurements"]]
    assert m["id"] in [x["id"] for x in c.get("/api/v1/measurements", headers=A).json()["measurements"]]
    assert c.delete(f"/api/v1/measurements/{m['id']}", headers=A).status_code == 204
    assert c.get(f"/api/v1/measurements/{m['id']}", headers=A).status_code == 404


def test_calibration_refers_to_an_upload_by_id(c, app_env):
    import json

    from tests.backend.conftest import base_scenario
    A, B = app_env["alice"], app_env["bob"]
    m = up(c, A, "cal.csv", (DATA / "sine_comma.csv").read_bytes()).json()  # channels a1, a2
    sc = base_scenario()
    sc["analysis"] = {"kind": "calibration", "sensor": "sleeper", "measurement_id": m["id"]}
    r = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r.status_code == 422 and "ID:channel" in r.json()["detail"]
    sc["analysis"]["measurement_id"] = m["id"] + ":a1"
    assert c.post("/api/v1/jobs", json={"scenario": sc}, headers=B).status_code == 404  # not bob's
    sc["analysis"]["measurement_id"] = m["id"] + ":zz"
    r = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r.status_code == 422 and "no channel 'zz'" in r.json()["detail"]
    sc["analysis"]["measurement_id"] = m["id"] + ":a1"
    r = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    c.delete(f"/api/v1/jobs/{jid}", headers=A)  # the fit itself is not under test here
    stored = json.loads(app_env["app"].state.store.get(jid).scenario_json)
    meas = stored["analysis"]["measured"]
    assert meas["channel"] == "a1" and meas["unit"] == "m/s^2" and meas["fs"] == pytest.approx(2048)
    assert max(meas["data"]) == pytest.approx(0.5 * G, rel=1e-6)  # the data travel with the job


def test_streamed_upload_without_length_is_cut_at_the_limit(c, app_env):
    A = app_env["alice"]
    boundary = "tvboundary"
    head = (f"--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"big.csv\"\r\n"
            "Content-Type: text/csv\r\n\r\ntime [s],a [g]\r\n").encode()

    def body():  # chunked: no Content-Length, 400 kB in all (limit 200 kB)
        yield head
        for _ in range(50):
            yield b"0.0,1.0\n" * 1000
        yield f"\r\n--{boundary}--\r\n".encode()
    r = c.post("/api/v1/measurements", content=body(),
               headers={**A, "content-type": f"multipart/form-data; boundary={boundary}"})
    assert r.status_code == 413 and "limit" in r.json()["detail"]
    assert c.get("/api/v1/health").json()["status"] == "ok"


def test_rig_refers_to_a_profile_or_a_displacement_record_by_id(c, app_env):
    """The rig's input r(t) from an uploaded rail profile (profile_id) or displacement record (measurement_id)."""
    import json

    from solvers.presets.tradys import tradys
    A = app_env["alice"]
    prof = up(c, A, "profile.csv", (DATA / "profile.csv").read_bytes(), kind="profile").json()
    acc = up(c, A, "cal.csv", (DATA / "sine_comma.csv").read_bytes()).json()
    sc = tradys().model_dump(mode="json")
    sc["analysis"].update(input="profile", profile_id=acc["id"])
    r = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r.status_code == 422 and "not a rail profile" in r.json()["detail"]
    sc["analysis"]["profile_id"] = prof["id"]
    r = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    c.delete(f"/api/v1/jobs/{jid}", headers=A)
    stored = json.loads(app_env["app"].state.store.get(jid).scenario_json)
    assert len(stored["analysis"]["profile"]["position"]) == prof["channels"][0]["n_samples"]
    assert stored["analysis"]["profile"]["source"]["file_name"] == "profile.csv"  # the provenance goes along
    sc["analysis"].update(input="record", profile_id=None, measurement_id=acc["id"] + ":a1")
    r = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r.status_code == 422 and "the rig imposes a displacement" in r.json()["detail"]


def test_profile_stored_with_the_old_names_still_loads(c, app_env):
    """A rail-profile upload stored before the one profile model (series.json with x/z) is
    served as position/elevation, with the same numbers, and resolves into a rig job; a
    scenario typed with x/z is accepted and stored in today's spelling."""
    import json

    from solvers.presets.tradys import tradys
    A = app_env["alice"]
    m = up(c, A, "profile.csv", (DATA / "profile.csv").read_bytes(), kind="profile").json()
    new = c.get(f"/api/v1/measurements/{m['id']}/data", headers=A).json()["series"][0]
    assert set(new) == {"position", "elevation", "source"}
    f = app_env["settings"].data_dir / app_env["app"].state.store.measurement(m["id"], None).path / "series.json"
    old = [{"source": new["source"], "x": new["position"], "z": new["elevation"]}]  # as written before
    f.write_text(json.dumps(old))
    got = c.get(f"/api/v1/measurements/{m['id']}/data", headers=A).json()["series"][0]
    assert got == new  # same keys, same numbers
    assert json.loads(f.read_text())[0].keys() == new.keys()  # rewritten once, in today's spelling
    assert (f.parent / "original").read_bytes() == (DATA / "profile.csv").read_bytes()  # the upload itself stays
    f.write_text(json.dumps(old))  # and an old file also resolves at submission, without the data route
    sc = tradys().model_dump(mode="json")
    sc["analysis"].update(input="profile", profile_id=m["id"])
    r = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r.status_code == 202, r.text
    c.delete(f"/api/v1/jobs/{r.json()['id']}", headers=A)
    stored = json.loads(app_env["app"].state.store.get(r.json()["id"]).scenario_json)
    assert stored["analysis"]["profile"]["position"] == new["position"]
    # a scenario typed with the old names: accepted, stored with the new ones, same hash
    sc = tradys().model_dump(mode="json")
    sc["analysis"].update(input="profile", profile={"x": new["position"], "z": new["elevation"]})
    r1 = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r1.status_code == 202, r1.text
    c.delete(f"/api/v1/jobs/{r1.json()['id']}", headers=A)
    assert "deprecated" in r1.headers.get("Warning", "") and "'position'" in r1.headers["Warning"]
    sc["analysis"]["profile"] = {"position": new["position"], "elevation": new["elevation"]}
    r2 = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r2.status_code == 202 and "Warning" not in r2.headers
    c.delete(f"/api/v1/jobs/{r2.json()['id']}", headers=A)
    assert r1.json()["scenario_hash"] == r2.json()["scenario_hash"]
    stored = json.loads(app_env["app"].state.store.get(r1.json()["id"]).scenario_json)
    assert set(stored["analysis"]["profile"]) == {"position", "elevation"}
    # the old names are bounded by the profile limit too (TRACKVIB_MAX_PROFILE_POINTS)
    lim = app_env["settings"].max_profile_points
    sc["analysis"]["profile"] = {"x": list(range(lim + 1)), "z": [0.0] * (lim + 1)}
    r = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r.status_code == 422 and "TRACKVIB_MAX_PROFILE_POINTS" in r.text


def test_vehicle_dynamics_survey_from_uploaded_profiles(c, app_env):
    """Paper 003's irregularities from uploads: one profile upload per form of eq 6 (survey_ids) → the survey."""
    import json

    from solvers.presets import get_preset
    A = app_env["alice"]
    prof = up(c, A, "profile.csv", (DATA / "profile.csv").read_bytes(), kind="profile").json()
    acc = up(c, A, "cal.csv", (DATA / "sine_comma.csv").read_bytes()).json()
    sc = get_preset("seville-scaled-bogie").model_dump(mode="json")
    sc["analysis"]["irregularities"] = {"source": "survey", "survey_ids": {"vertical": acc["id"]}}
    r = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r.status_code == 422 and "not a profile" in r.json()["detail"]
    assert "survey_ids.vertical" in r.json()["detail"]
    sc["analysis"]["irregularities"]["survey_ids"] = {"vertical": prof["id"], "alignment": prof["id"]}
    r = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    c.delete(f"/api/v1/jobs/{jid}", headers=A)
    sv = json.loads(app_env["app"].state.store.get(jid).scenario_json)["analysis"]["irregularities"]["survey"]
    n = prof["channels"][0]["n_samples"]
    assert len(sv["position"]) == n and sv["vertical"] == sv["alignment"] and sv["gauge"] == [0.0] * n
    assert max(abs(v) for v in sv["vertical"]) > 0


def test_hammer_record_refers_to_an_upload_with_force_and_response_channels(c, app_env):
    """A hammer test's CSV (force in kN, acceleration in g) uploaded with quantity 'any'; the job
    names the upload and its two channels; the data travel with the job in SI."""
    import json

    from solvers.transfer.synthetic import impact_record, sdof_receptance
    from tests.backend.conftest import base_scenario
    A = app_env["alice"]
    t, x, y = impact_record(lambda f: sdof_receptance(f, 200.0, 1e8, 2e4), 2048.0, times=[0.2, 0.6, 1.0], duration=1.3)
    text = "time [s],F [kN],a [g]\n" + "\n".join(f"{t[k]:.7f},{x[k] / 1e3:.6g},{y[k] / G:.6g}" for k in range(t.size))
    m = up(c, A, "hammer.csv", text.encode(), quantity="any").json()
    sc = base_scenario()
    sc["analysis"] = {"kind": "hammer_record", "measurement_id": m["id"], "force_channel": "F"}
    r = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r.status_code == 422 and "analysis.response_channel" in r.json()["detail"]
    sc["analysis"]["response_channel"] = "F"
    r = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r.status_code == 422 and "response must be an acceleration" in r.text
    sc["analysis"]["response_channel"] = "a"
    r = c.post("/api/v1/jobs", json={"scenario": sc}, headers=A)
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    c.delete(f"/api/v1/jobs/{jid}", headers=A)
    stored = json.loads(app_env["app"].state.store.get(jid).scenario_json)["analysis"]
    assert stored["force"]["unit"] == "N" and max(stored["force"]["data"]) == pytest.approx(x.max(), rel=1e-5)
    assert stored["response"]["unit"] == "m/s^2" and stored["response"]["quantity"] == "acceleration"
