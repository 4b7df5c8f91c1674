"""Paper 003's scaled bogie in the dashboard: the schema form (vehicle, contact, track sections), a run,
and every plot group drawn (wheelsets, accelerations, angular velocities, forces, spectra, hunting, plan)."""
from __future__ import annotations

import pytest

from backend.client import metric_values
from tests.e2e.conftest import SHOT_WIDTHS, SHOTS, settle, shot
from tests.e2e.test_dashboard import plots, wait_succeeded

pytestmark = pytest.mark.e2e


def test_vehicle_dynamics_form_run_and_plots(page, service):
    page.goto(service.url + "/")
    page.wait_for_selector("#preset-select")
    page.select_option("#preset-select", "seville-scaled-bogie")
    page.click("#load-preset")
    page.wait_for_function("() => document.querySelector('#preset-desc').textContent.startsWith('seville-scaled-bogie')")
    assert page.locator("#f-analysis").input_value() == "vehicle_dynamics"
    # the unit beside a field: a select of display units (SI selected until the user picks
    # another) where the unit has some, else a tag
    unit = "(el) => el.tagName === 'SELECT' ? el.value : el.textContent"
    assert page.locator("[data-path='analysis.contact.flange.clearance'] .unit").evaluate(unit) == "m"  # in a folded group
    assert page.locator("[data-path='analysis.vehicle.primary.ky'] .unit").evaluate(unit) == "N/m"
    page.locator("[data-path='analysis.distance'] input").fill("16")
    page.set_viewport_size({"width": SHOT_WIDTHS[0], "height": 900})  # 1440 with screenshots
    settle(page, 800)
    page.locator("[data-path='analysis.distance']").scroll_into_view_if_needed()
    shot(page, "vehicle-dynamics-form-1440", full_page=False)
    page.click("#submit")
    page.wait_for_url("**/#/job/*")
    wait_succeeded(page)
    job_id = page.url.rsplit("/", 1)[-1]
    res = service.api("GET", f"/jobs/{job_id}/result").json()
    assert res["kind"] == "vehicle_dynamics" and res["scenario"]["analysis"]["distance"] == 16
    assert 1.5 < metric_values(res["metrics"])["hunting_frequency_linear [Hz]"] < 1.9
    ps = plots(page, "#result")
    ids = {p["id"] for p in ps}
    assert {"plot-wheelset", "plot-accelerogram", "plot-angular_velocity", "plot-force", "plot-spectrum", "plot-hunting",
            "plot-plan"} <= ids, ids
    assert all(p["points"] > 0 for p in ps)
    hunting = next(p for p in ps if p["id"] == "plot-hunting")
    assert any("Klingel" in n for n in hunting["names"])
    page.wait_for_timeout(1500)
    shot(page, "vehicle-dynamics-result-1440")
    for g in ("wheelset", "hunting", "plan", "force"):
        page.locator(f"#plot-{g}").first.screenshot(path=str(SHOTS / f"vehicle-dynamics-{g}-1440.png"))
