"""The rig (TRADYS, paper 004) in the dashboard: form from the schema, run, every plot group drawn."""
from __future__ import annotations

import pytest

from backend.client import metric_values
from tests.e2e.conftest import SHOT_WIDTHS, SHOTS, settle, shot
from tests.e2e.test_dashboard import plots, wait_succeeded

pytestmark = pytest.mark.e2e


def test_rig_form_run_and_plots(page, service):
    page.goto(service.url + "/")
    page.wait_for_selector("#preset-select")
    page.select_option("#preset-select", "tradys")
    page.click("#load-preset")
    page.wait_for_function("() => document.querySelector('#preset-desc').textContent.startsWith('tradys')")
    # the schema-driven form shows the rig's own fields with their units
    assert page.locator("#f-analysis").input_value() == "rig"
    assert page.locator("[data-path='analysis.alpha'] .unit").inner_text() == "1/s"
    assert page.locator("[data-path='analysis.sensor.natural_frequency'] .unit").text_content() == "Hz"  # in a folded group
    page.locator("[data-path='analysis.duration'] input").fill("2")
    for w in SHOT_WIDTHS:
        page.set_viewport_size({"width": w, "height": 900})
        settle(page, 800)
        page.locator("[data-path='analysis.alpha']").scroll_into_view_if_needed()
        shot(page, f"rig-form-{w}", full_page=False)
    page.click("#submit")
    page.wait_for_url("**/#/job/*")
    wait_succeeded(page)
    job_id = page.url.rsplit("/", 1)[-1]
    res = service.api("GET", f"/jobs/{job_id}/result").json()
    assert res["kind"] == "rig" and res["scenario"]["analysis"]["duration"] == 2
    assert 50 <= metric_values(res["metrics"])["amplification_peak_frequency [Hz]"] <= 60
    ps = plots(page, "#result")
    ids = {p["id"] for p in ps}
    assert {"plot-displacement", "plot-force", "plot-accelerogram", "plot-spectrum", "plot-transfer"} <= ids
    assert all(p["points"] > 0 for p in ps)
    # PSDs: one figure per unit, each with its unit on the axis
    spec = [p for p in ps if p["id"] == "plot-spectrum"]
    units = " | ".join(" ".join(p["titles"].values()) for p in spec)
    assert len(spec) >= 3 and "N²/Hz" in units.replace("^2", "²") and "m²/Hz" in units.replace("^2", "²")
    forces = next(p for p in ps if p["id"] == "plot-force")
    assert any("load-sensor" in n for n in forces["names"]) and any("actuator" in n for n in forces["names"])
    for w in SHOT_WIDTHS:
        page.set_viewport_size({"width": w, "height": 900})
        page.wait_for_timeout(1500)     # Plotly's responsive relayout after the resize
        shot(page, f"rig-result-{w}")
        for g in ("displacement", "force", "spectrum", "transfer"):
            page.locator(f"#plot-{g}").first.screenshot(path=str(SHOTS / f"rig-{g}-{w}.png"))
