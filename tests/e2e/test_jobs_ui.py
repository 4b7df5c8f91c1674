"""Jobs list: duration, sort, search; "clone and edit" on a job loads the scenario it was
submitted with (GET /jobs/{id}/scenario, any state) into the form, and the edited copy runs."""
from __future__ import annotations

import time

import pytest

from tests.e2e.conftest import SHOT_WIDTHS, SHOTS
from tests.e2e.test_dashboard import scenario, submit

pytestmark = pytest.mark.e2e


def wait_state(service, jid, states=("succeeded", "failed", "cancelled"), timeout=120):
    end = time.monotonic() + timeout
    j = service.api("GET", f"/jobs/{jid}").json()
    while j["state"] not in states and time.monotonic() < end:
        j = service.api("GET", f"/jobs/{jid}", params={"wait": 10}).json()
    return j


def test_jobs_sorted_searched_with_duration_and_clone_and_edit(page, service):
    ok = []
    for n in (2, 3):
        sc = scenario(service, "ldv-reference", kind="hammer", n_impacts=n)
        sc["name"] = f"hammer x{n}"
        ok.append(wait_state(service, submit(service, sc)["id"]))
    assert all(j["state"] == "succeeded" for j in ok), ok
    base = scenario(service, "ldv-reference", kind="hammer", n_impacts=2)
    base["name"] = "to be cloned"
    fixed_id = wait_state(service, submit(service, base)["id"])["id"]

    page.goto(service.url + "/#/jobs")
    page.wait_for_selector("table.jobs")
    # duration of every finished job, from started_at to finished_at
    for j in ok:
        row = page.locator(f"tr[data-id='{j['id']}']")
        d = float(row.get_attribute("data-duration"))
        from datetime import datetime
        exp = (datetime.fromisoformat(j["finished_at"]) - datetime.fromisoformat(j["started_at"])).total_seconds()
        assert d == pytest.approx(exp, abs=0.01) and row.locator("td.duration").inner_text().endswith("s")
    # search narrows the rows, sorting by name orders them
    page.fill("#filter-search", "hammer x")
    names = page.locator("table.jobs tbody tr td:nth-child(2)").all_inner_texts()
    assert sorted(names) == ["hammer x2", "hammer x3"], names
    assert "2 of" in page.inner_text("#jobs-count")
    page.click("button[data-sort='name']")
    names = page.locator("table.jobs tbody tr td:nth-child(2)").all_inner_texts()
    assert names == sorted(names, key=str.lower)
    page.click("button[data-sort='name']")
    assert page.locator("table.jobs tbody tr td:nth-child(2)").all_inner_texts() == sorted(names, key=str.lower, reverse=True)
    page.click("button[data-sort='duration']")
    ds = [float(x or -1) for x in page.eval_on_selector_all("table.jobs tbody tr", "rs => rs.map(r => r.dataset.duration)")]
    assert ds == sorted(ds)
    for w in SHOT_WIDTHS:
        page.set_viewport_size({"width": w, "height": 900})
        page.screenshot(path=str(SHOTS / f"27-jobs-{w}.png"))
    page.set_viewport_size({"width": 1280, "height": 900})
    # clone and edit: the form holds the job's scenario; change a field; the copy runs
    page.fill("#filter-search", "")
    page.locator(f"tr[data-id='{fixed_id}'] a.clone").click()
    page.wait_for_function("() => document.querySelector('#preset-desc') && document.querySelector('#preset-desc').dataset.clone")
    assert page.input_value("[data-path='name'] input") == "to be cloned (copy)"
    assert page.input_value("#f-analysis") == "hammer"
    page.fill("[data-path='analysis.n_impacts'] input", "4")
    page.click("#submit")
    page.wait_for_url("**/#/job/*")
    new_id = page.url.rsplit("/", 1)[-1]
    assert new_id != fixed_id
    sc = service.api("GET", f"/jobs/{new_id}/scenario").json()
    assert sc["name"] == "to be cloned (copy)" and sc["analysis"]["n_impacts"] == 4
    assert {k: v for k, v in sc["track"].items()} == service.api("GET", f"/jobs/{fixed_id}/scenario").json()["track"]
