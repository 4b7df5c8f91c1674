"""A hammer test from a field file whose header names no units, all in the browser: the Uploads
page previews it, the engineer names the channels and declares the units in the column mapping,
uploads; on the Run page the hammer analysis takes the upload and its force/response channels
from selects (no ids typed), submits, and the result draws H1/H2/coherence (issue 19)."""
from __future__ import annotations

import pytest

from backend.client import metric_values
from tests.e2e.conftest import shot
from tests.e2e.test_dashboard import plots, wait_succeeded

pytestmark = pytest.mark.e2e
G = 9.80665


def test_hammer_upload_mapped_and_submitted_from_the_form(page, service, tmp_path):
    from solvers.transfer.synthetic import impact_record, sdof_receptance
    t, x, y = impact_record(lambda f: sdof_receptance(f, 200.0, 1e8, 2e4), 4096.0, times=[0.3, 1.0, 1.7],
                            duration=2.5, noise_response=0.01)
    f = tmp_path / "field_hammer.csv"
    f.write_text("time_s,hammer,acc\n" + "\n".join(f"{t[k]:.7f},{x[k] / 1e3:.6g},{y[k] / G:.6g}" for k in range(t.size)))
    page.goto(service.url + "/#/uploads")
    page.wait_for_selector("#dropzone")
    # the page has listed the earlier uploads (its controls are final)
    page.wait_for_function("() => document.querySelector('#uploads-list .empty, #uploads-list article')")
    page.select_option("#upload-kind", "measurement")
    page.select_option("#upload-quantity", "any")
    page.check("#upload-map")
    page.set_input_files("#upload-file", str(f))
    page.wait_for_selector("#upload-mapping:not([hidden])")
    assert page.locator("#upload-mapping tr[data-header='acc']").count() == 1, page.inner_text("#upload-mapping")
    # no units in the header: the preview says so per column
    assert "unit" in page.inner_text("#mapping-status").lower()
    page.fill("#upload-mapping tr[data-header='hammer'] .map-channel", "F")
    page.fill("#upload-mapping tr[data-header='hammer'] .map-unit", "kN")
    page.fill("#upload-mapping tr[data-header='acc'] .map-channel", "a")
    page.fill("#upload-mapping tr[data-header='acc'] .map-unit", "g")
    page.click("#mapping-check")
    page.wait_for_function("() => document.querySelector('#mapping-status').textContent.startsWith('Readable')")
    shot(page, "hammer-upload-mapping", full_page=False)
    page.click("#mapping-upload")
    page.wait_for_function("() => [...document.querySelectorAll('.upload-line')].some(l => !l.textContent.startsWith('Uploading'))")
    assert page.locator(".upload-line.ok").count() == 1, page.inner_text("#upload-messages")
    line = page.wait_for_selector(".upload-line.ok")
    meta = line.inner_text()
    assert "F: force in N (file: kN)" in meta and "a: acceleration in m/s² (file: g)" in meta, meta
    card = page.wait_for_selector("article.upload.fresh")
    mid = card.get_attribute("data-id")
    # ---- the Run page: the hammer analysis from the form, the channels from selects
    page.goto(service.url + "/")
    page.wait_for_selector("#preset-select")
    page.select_option("#preset-select", "ldv-reference")
    page.click("#load-preset")
    page.wait_for_function("() => document.querySelector('#preset-desc').textContent.startsWith('ldv-reference')")
    page.select_option("#f-analysis", "hammer_record")
    page.wait_for_selector("#channel-mapping")
    assert page.locator("[data-path='analysis.force_channel'] input").count() == 0   # no names to type
    page.wait_for_function("(id) => document.querySelector(`#f-analysis-measurement_id option[value='${id}']`)", arg=mid)
    page.select_option("#f-analysis-measurement_id", mid)
    # one channel of each quantity: picked at once, and shown
    assert page.eval_on_selector("#f-analysis-force_channel", "s => s.value") == "F"
    assert page.eval_on_selector("#f-analysis-response_channel", "s => s.value") == "a"
    # the wrong channel for a role is refused at its select, before submission
    page.select_option("#f-analysis-force_channel", "a")
    page.click("#submit")
    err = page.wait_for_selector("#f-analysis-force_channel-err:not(:empty)")
    assert "'a' is a acceleration record" in err.inner_text() or "acceleration" in err.inner_text()
    page.select_option("#f-analysis-force_channel", "F")
    page.select_option("[data-path='analysis.location'] select", "sleeper")
    page.click("#submit")
    page.wait_for_url("**/#/job/*")
    wait_succeeded(page)
    job_id = page.url.rsplit("/", 1)[-1]
    res = service.api("GET", f"/jobs/{job_id}/result").json()
    assert res["kind"] == "hammer_record" and metric_values(res["metrics"])["hits_accepted [-]"] == 3
    assert res["scenario"]["analysis"]["force"]["unit"] == "N"      # resolved from the upload
    page.wait_for_function("() => document.querySelector('#plot-transfer .js-plotly-plot')")
    names = [n for p in plots(page, "#result") if p["id"] == "plot-transfer" for n in p["names"]]
    assert any("receptance H1" in n for n in names) and any("receptance H2" in n for n in names)
    shot(page, "hammer-upload-result")


def test_laser_record_upload_and_form(page, service, tmp_path):
    # a train-borne laser record: the spot over 0.2 m sleepers every 0.6 m at 10 m/s; the "track"
    # a pure compliance 1e-9 m/N (velocity by central difference, exact to 2 % below 500 Hz)
    import numpy as np
    fs, n = 10000.0, 12000
    rng = np.random.default_rng(1)
    F = 1e5 + 1e4 * rng.standard_normal(n)
    v = 1e-9 * np.gradient(F, 1 / fs)
    f = tmp_path / "laser_run.csv"
    f.write_text("time [s],Fc [kN],ldv [mm/s]\n" + "\n".join(f"{k / fs:.6f},{F[k] / 1e3:.9g},{v[k] * 1e3:.9g}" for k in range(n)))
    page.goto(service.url + "/#/uploads")
    page.wait_for_selector("#dropzone")
    page.wait_for_function("() => document.querySelector('#uploads-list .empty, #uploads-list article')")
    page.select_option("#upload-quantity", "any")
    page.set_input_files("#upload-file", str(f))
    card = page.wait_for_selector("article.upload.fresh h2:has-text('laser_run.csv')")
    mid = card.evaluate("h => h.closest('article').dataset.id")
    page.goto(service.url + "/")
    page.wait_for_selector("#preset-select")
    page.select_option("#preset-select", "ldv-reference")
    page.click("#load-preset")
    page.wait_for_function("() => document.querySelector('#preset-desc').textContent.startsWith('ldv-reference')")
    page.select_option("#f-analysis", "laser_record")
    page.wait_for_function("(id) => document.querySelector(`#f-analysis-measurement_id option[value='${id}']`)", arg=mid)
    page.select_option("#f-analysis-measurement_id", mid)
    assert page.eval_on_selector("#f-analysis-force_channel", "s => s.value") == "Fc"
    assert page.eval_on_selector("#f-analysis-velocity_channel", "s => s.value") == "ldv"
    for k, val in (("wheel_position", "-0.3"), ("speed", "10"), ("sleeper_spacing", "0.6"), ("sleeper_width", "0.2")):
        page.fill(f"[data-path='analysis.{k}'] input", val)
    page.click("#submit")
    page.wait_for_url("**/#/job/*")
    wait_succeeded(page)
    job_id = page.url.rsplit("/", 1)[-1]
    res = service.api("GET", f"/jobs/{job_id}/result").json()
    assert res["kind"] == "laser_record" and metric_values(res["metrics"])["sleepers [-]"] == 20   # spot −0.3 → 11.7 m: sleepers 0 … 19
    # one unit (m/N): the figure is #plot-transfer itself, not a part inside it
    page.wait_for_function("() => document.querySelector('#plot-transfer.js-plotly-plot, #plot-transfer .js-plotly-plot')")
    names = [n for p in plots(page, "#result") if p["id"] == "plot-transfer" for n in p["names"]]
    assert any("H1 over 20 sleepers" in n for n in names) and any("model sleeper receptance" in n for n in names), names[:8]
    shot(page, "laser-record-result")
