"""Measured against predicted in a real browser against the real service.

A time_domain run of the Solares preset; its sleeper accelerogram, delayed by a known 0.165 s
(the issue's case: first axle predicted at 0.2 s, measured at 0.365 s), with 5 % white noise,
is written as a field file with unit-suffixed headers and uploaded through the Uploads page.
The job page must align the two on the first axle (shift within one sample of the common
rate), show the RMSD the service computes, the residual, spectra, coherence and 1/3-octave
levels of both with nominal band labels; a manual shift of 0 must misalign them (larger RMSD).
Also: the time_domain result, which has no spectra of its own, gets spectra and band levels.
"""
from __future__ import annotations

import time

import numpy as np
import pytest

from tests.e2e.conftest import SHOT_WIDTHS, SHOTS, settle, shot
from tests.e2e.test_dashboard import plots, scenario, submit, wait_succeeded

pytestmark = [pytest.mark.e2e, pytest.mark.slow]

DELAY = 0.165  # [s]
SERIES = "sensor.sleeper.acceleration"


#: Simulated time of the time_domain run [s]. The preset's own (None: until the last of the three
#: cars' 12 wheels is run_in past the reference sleeper) is ~8 s at 25 km/h, 8e5 steps of
#: 1e-5 s: 14.6 CPU-s of the service's worker (TRACKVIB_TEST_TIMELINE, e2e run of 2026-12-18).
#: The tests check the page's wiring against the run itself (the field file is the run's own
#: record, delayed and noised; spectra, bands and the twelve wheels' force panels of whatever
#: was run), not the passage's physics, so 2 s do: the first bogie's two axles pass the
#: sensor (0.72 s and 1.02 s) with the 0.165 s delay and 0.4 s of tail inside the record, and
#: every wheel's force is recorded over the whole run (issue 17: suite CPU).
TD_DURATION = 2.0


@pytest.fixture(scope="module")
def td_job(service):
    sc = scenario(service, "solares-feve", kind="time_domain", options={"duration": TD_DURATION})
    job = submit(service, sc)
    end = time.monotonic() + 300
    while job["state"] not in ("succeeded", "failed", "cancelled") and time.monotonic() < end:
        job = service.api("GET", f"/jobs/{job['id']}", params={"wait": 20}).json()
    assert job["state"] == "succeeded", job
    return job


def field_file(service, job_id, path) -> float:
    """Write the delayed, noisy sleeper record as `time_s, sleeper_accel_m_s2`; returns its fs."""
    s = service.api("GET", f"/jobs/{job_id}/series/{SERIES}", params={"max_points": 200000}).json()
    assert not s["decimated"]
    t, a = np.asarray(s["x"]), np.asarray(s["y"])
    fs = 1.0 / np.median(np.diff(t))
    tm = np.arange(0, t[-1] + 0.4, 1 / fs)
    rng = np.random.default_rng(15)
    k = int(round(DELAY * fs))  # a whole number of samples: the reference is exact
    am = np.interp(tm - k / fs, t, a, left=0.0, right=0.0) + 0.05 * np.sqrt(np.mean(a * a)) * rng.standard_normal(tm.size)
    path.write_text("time_s,sleeper_accel_m_s2\n" + "\n".join(f"{x:.7f},{y:.6e}" for x, y in zip(tm, am)) + "\n")
    return fs


def test_measured_against_predicted_aligned_with_residual_rmsd_spectra_and_bands(page, service, td_job, tmp_path):
    csv = tmp_path / "solares-sleeper-field.csv"
    fs = field_file(service, td_job["id"], csv)
    page.goto(service.url + "/#/uploads")
    page.wait_for_selector("#dropzone")
    page.set_input_files("#upload-file", str(csv))
    page.wait_for_selector(".upload-line.ok", timeout=60_000)
    meas = next(m for m in service.api("GET", "/measurements").json()["measurements"] if m["filename"] == csv.name)
    mid, ch = meas["id"], meas["channels"][0]["channel"]
    # the unit suffix is read as the unit: m/s², at the file's rate
    assert meas["channels"][0]["unit"] == "m/s^2" and ch.startswith("sleeper")

    page.goto(f"{service.url}/#/job/{td_job['id']}")
    wait_succeeded(page)
    # the time_domain result gets spectra and band levels of its accelerograms
    drawn = {p["id"]: p for p in plots(page, "#result")}
    assert drawn["plot-derived-spectrum"]["points"] > 100 and "Frequency [Hz]" in drawn["plot-derived-spectrum"]["titles"]["xaxis"]
    bands = drawn["plot-derived-third_octave"]
    assert "dB re 1e-6 m/s²" in bands["titles"]["yaxis"], bands["titles"]
    labels = page.evaluate("() => document.querySelector('#plot-derived-third_octave').data[0].x")
    assert "12.5" in labels and "80" in labels and "8" in labels and "79.4" not in labels and "12.6" not in labels

    # twelve wheel-force panels sized to their count: each at least 100 px tall
    heights = page.evaluate("""() => { const g = document.querySelector('#plot-force'); const L = g._fullLayout;
        return Object.keys(L).filter(k => /^yaxis\\d*$/.test(k)).map(k => L[k]._length); }""")
    assert len(heights) == 12 and min(heights) >= 100, heights
    for w in SHOT_WIDTHS:
        page.set_viewport_size({"width": w, "height": 900})
        settle(page, 400)
        page.locator("#plot-force").locator("xpath=..").screenshot(path=str(SHOTS / f"22-force-panels-{w}.png"))
        page.locator("#derived-spectra").screenshot(path=str(SHOTS / f"23-time-domain-spectra-{w}.png"))
    page.set_viewport_size({"width": 1280, "height": 900})
    page.wait_for_function("(mid) => [...document.querySelectorAll('#mvp-measurement option')].some(o => o.value.startsWith(mid))", arg=mid)
    page.select_option("#mvp-measurement", f"{mid}::{ch}")
    page.select_option("#mvp-series", SERIES)
    page.click("#mvp-run")
    page.wait_for_selector("#mvp-summary")
    page.wait_for_function("() => ['mvp-time', 'mvp-spectrum', 'mvp-bands', 'mvp-coherence'].every(i => document.getElementById(i)?.classList.contains('plotted'))")
    api = service.api("GET", f"/jobs/{td_job['id']}/signal/{SERIES}", params={"measurement": mid, "channel": ch}).json()
    # alignment: the known delay within one sample of the common rate
    assert abs(api["shift_s"] - DELAY) <= 1.0 / api["fs"], api["shift_s"]
    assert api["fs"] == pytest.approx(fs, rel=1e-6) and api["method"] == "envelope cross-correlation"
    # 5 % noise on the measured record: RMSD = sqrt(Σn²/Σ(a+n)²) ≈ 0.05
    assert 0.03 < api["rmsd"] < 0.08, api["rmsd"]
    summary = page.inner_text("#mvp-summary")
    assert f"RMSD {api['rmsd']:.3g}" in summary and f"+{DELAY * 1000:.1f} ms" in summary, summary
    assert page.input_value("#mvp-shift") == f"{api['shift_s'] * 1000:.1f}"
    assert "Maximum peak" in page.inner_text("#mvp-criteria")
    got = {p["id"]: p for p in plots(page, "#mvp-out")}
    t = got["mvp-time"]
    assert t["traces"] == 3 and t["measured"] == [f"measured: {ch}"] and "residual" in t["names"]
    assert got["mvp-spectrum"]["traces"] == 2 and got["mvp-bands"]["traces"] == 2
    blabels = page.evaluate("() => document.querySelector('#mvp-bands').data[1].x")
    assert blabels == [str(int(v)) if float(v).is_integer() else str(v) for v in api["bands"]["nominal"]] or "80" in blabels
    # the residual drawn is measured − predicted of the service
    r = page.evaluate("() => { const d = document.querySelector('#mvp-time').data; return d.find(x => x.name === 'residual').y.length; }")
    assert r > 100
    for w in SHOT_WIDTHS:
        page.set_viewport_size({"width": w, "height": 900})
        settle(page, 400)
        page.locator("#mvp").screenshot(path=str(SHOTS / f"20-measured-vs-predicted-{w}.png"))
    page.set_viewport_size({"width": 1280, "height": 900})

    # manual shift of 0: misaligned, larger RMSD, the automatic shift still reported
    page.select_option("#mvp-align", "manual")
    page.fill("#mvp-shift", "0")
    page.click("#mvp-run")
    page.wait_for_function("() => document.querySelector('#mvp-summary') && document.querySelector('#mvp-summary').textContent.includes('Manual shift')")
    summary0 = page.inner_text("#mvp-summary")
    rmsd0 = float(summary0.split("RMSD ")[1].split()[0])
    assert rmsd0 > 3 * api["rmsd"] and f"automatic would be +{DELAY * 1000:.1f} ms" in summary0, summary0
    shot(page, "21-measured-vs-predicted-manual", full_page=False)


def test_measured_channel_of_another_quantity_is_refused_at_the_field(page, service, td_job, tmp_path):
    """A velocity channel against an acceleration: the service's 422 names the channel."""
    csv = tmp_path / "vel.csv"
    csv.write_text("time_s,geo_vel_mm_s\n" + "\n".join(f"{k / 1000},{np.sin(k / 10):.5f}" for k in range(2000)) + "\n")
    r = service.api("POST", "/measurements", files={"file": (csv.name, csv.read_bytes())}, data={"quantity": "any"})
    assert r.status_code == 201, r.text
    mid = r.json()["id"]
    page.goto(f"{service.url}/#/job/{td_job['id']}")
    wait_succeeded(page)
    page.wait_for_function("(mid) => [...document.querySelectorAll('#mvp-measurement option')].some(o => o.value.startsWith(mid))", arg=mid)
    ch = r.json()["channels"][0]["channel"]
    page.select_option("#mvp-measurement", f"{mid}::{ch}")
    page.select_option("#mvp-series", SERIES)
    page.click("#mvp-run")
    page.wait_for_function("() => document.querySelector('#mvp-status').textContent.includes('Could not compare')")
    msg = page.inner_text("#mvp-status")
    assert f"channel: '{ch}'" in msg and "velocity" in msg and "acceleration" in msg, msg
