"""The turnouts (paper 001) in the dashboard: presets run, impact velocity vs speed, crossing-nose
accelerogram with its 500 Hz low-pass, the dB table, mode shapes and the ballast sweep drawn."""
from __future__ import annotations

import pytest

from tests.e2e.conftest import SHOT_WIDTHS, SHOTS, settle, shot
from tests.e2e.test_dashboard import plots, wait_succeeded

pytestmark = pytest.mark.e2e


def _run_preset(page, service, name):
    page.goto(service.url + "/")
    page.wait_for_selector("#preset-select")
    page.select_option("#preset-select", name)
    page.click("#load-preset")
    page.wait_for_function(f"() => document.querySelector('#preset-desc').textContent.startsWith('{name}')")
    page.click("#submit")
    page.wait_for_url("**/#/job/*")
    wait_succeeded(page)
    return page.url.rsplit("/", 1)[-1]


def test_turnout_impact_and_modes_plots(page, service):
    job = _run_preset(page, service, "ratp-metro-turnout")
    res = service.api("GET", f"/jobs/{job}/result").json()
    assert res["kind"] == "turnout_impact" and len({t["name"]: t["rows"] for t in res["tables"]}["levels_db"]) == 3
    ps = plots(page, "#result")
    ids = {p["id"] for p in ps}
    assert {"plot-impact_velocity", "plot-impact_point", "plot-accelerogram", "plot-force",
            "plot-study_accelerograms", "plot-speed_study"} <= ids, ids
    assert all(p["points"] > 0 for p in ps)
    acc = [p for p in ps if p["id"] == "plot-accelerogram"]
    assert any("low-passed 500 Hz" in n for p in acc for n in p["names"])
    vz = next(p for p in ps if p["id"] == "plot-impact_velocity")
    assert "speed" in " ".join(vz["titles"].values()).lower()
    assert "measurement vs TrackVib [dB]" in page.locator("#result").text_content()  # the dB table (folded section)
    page.set_viewport_size({"width": SHOT_WIDTHS[0], "height": 900})  # 1440 with screenshots
    settle(page, 1200)
    shot(page, "turnout-impact-result-1440")
    for g in ("impact_velocity", "accelerogram"):
        page.locator(f"#plot-{g}").first.screenshot(path=str(SHOTS / f"turnout-{g}-1440.png"))

    job = _run_preset(page, service, "delijn-tram-turnout-modes")
    res = service.api("GET", f"/jobs/{job}/result").json()
    assert res["kind"] == "modes" and "trend_vs_reference" in {t["name"] for t in res["tables"]}
    ps = plots(page, "#result")
    ids = {p["id"] for p in ps}
    assert {"plot-mode_shapes", "plot-modal_sweep"} <= ids, ids
    sweep = next(p for p in ps if p["id"] == "plot-modal_sweep")
    assert any("table 2" in n for n in sweep["names"]) and any("TrackVib" in n for n in sweep["names"])
    page.wait_for_timeout(1200)
    shot(page, "turnout-modes-result-1440")
    for g in ("mode_shapes", "modal_sweep"):
        page.locator(f"#plot-{g}").first.screenshot(path=str(SHOTS / f"turnout-{g}-1440.png"))


def test_turnout_passage_plots(page, service):
    job = _run_preset(page, service, "ratp-metro-turnout-passage")
    res = service.api("GET", f"/jobs/{job}/result").json()
    assert res["kind"] == "turnout_passage" and len({t["name"]: t["rows"] for t in res["tables"]}["axles"]) == 4
    ps = plots(page, "#result")
    ids = {p["id"] for p in ps}
    assert {"plot-accelerogram", "plot-force", "plot-displacement", "plot-profile"} <= ids, ids
    assert all(p["points"] > 0 for p in ps)
    page.set_viewport_size({"width": SHOT_WIDTHS[0], "height": 900})  # 1440 with screenshots
    page.wait_for_timeout(1200)
    page.locator("#plot-profile").first.screenshot(path=str(SHOTS / "turnout-passage-profile-1440.png"))
    page.locator("#plot-accelerogram").first.screenshot(path=str(SHOTS / "turnout-passage-accelerogram-1440.png"))
