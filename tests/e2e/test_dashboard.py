"""The dashboard in a real browser (Debian's chromium) against the real service.

Each test drives the pages as a user would (clicks, typing, file drops) and then checks what
the page shows against what the service holds. Screenshots go to tests/e2e/screenshots/.
"""
from __future__ import annotations

import json
import math
import time

import pytest

from tests.e2e.conftest import SHOTS, settle, shot

pytestmark = pytest.mark.e2e

JOB_TIMEOUT = 180_000  # [ms] a passage on 2 shared cores


# ------------------------------------------------------------------ helpers
def plots(page, root: str = "main") -> list[dict]:
    """Every drawn Plotly figure under `root`: its container id, trace count, finite points,
    axis titles and trace metadata."""
    return page.evaluate("""(root) => [...document.querySelector(root).querySelectorAll('.js-plotly-plot')].map(g => {
        const lay = g._fullLayout || {};
        const axes = Object.keys(lay).filter(k => /^[xy]axis\\d*$/.test(k));
        return {
          id: g.closest('[id^=plot-], [id^=compare-]') ? g.closest('[id^=plot-], [id^=compare-]').id : g.id,
          traces: (g.data || []).length,
          points: (g.data || []).reduce((n, t) => n + (t.y || []).filter(v => v !== null && Number.isFinite(Number(v))).length, 0),
          titles: Object.fromEntries(axes.map(k => [k, (lay[k].title && lay[k].title.text) || ''])),
          matches: Object.fromEntries(axes.map(k => [k, lay[k].matches || null])),
          names: (g.data || []).map(t => t.name),
          measured: (g.data || []).filter(t => t.meta && t.meta.measured).map(t => t.name),
        };
    })""", root)


def wait_succeeded(page, timeout=JOB_TIMEOUT) -> list[float]:
    """Wait on the job page until the job succeeded; return the percentages seen.

    The page itself samples the percentage and the state every 100 ms (the predicate of one
    ``wait_for_function``), as a loop here did with two ``inner_text`` calls per sample: the
    same samples without ~20 round trips a second to the browser while a job runs (0.7-1.0
    CPU-s of chromium and Playwright's driver less per 25 s of a running job, measured on a
    12-value sweep's page, issue 17)."""
    page.evaluate("() => { window.__seenPct = []; }")   # the page's own: a hash route keeps the window
    state = page.wait_for_function("""() => {
        const p = document.querySelector('#job-percent'), s = document.querySelector('#job-state');
        if (!p || !s) return false;
        const seen = window.__seenPct || (window.__seenPct = []), v = parseFloat(p.textContent.replace('%', ''));
        if (Number.isFinite(v) && (!seen.length || seen[seen.length - 1] !== v)) seen.push(v);
        const t = s.textContent;
        return t.includes('failed') || t.includes('cancelled') || t.includes('succeeded') ? t : false;
    }""", polling=100, timeout=timeout).json_value()
    seen = page.evaluate("() => window.__seenPct")
    if "failed" in state or "cancelled" in state:
        raise AssertionError(f"job ended {state}: {page.inner_text('main')[:1500]}")
    # the figures are appended and drawn one after another: every figure present being drawn
    # says nothing of the next one; the result region is aria-busy until the last is drawn
    page.wait_for_selector("#result[aria-busy='false']", timeout=timeout)
    page.wait_for_selector("#result .plot.plotted", timeout=timeout)
    page.wait_for_function("() => [...document.querySelectorAll('#result .plot')].every(p => p.classList.contains('plotted') || p.querySelector('.error'))")
    seen.append(float(page.inner_text("#job-percent").replace("%", "")))
    return seen


def scenario(service, preset: str, **analysis) -> dict:
    sc = service.api("GET", f"/presets/{preset}").json()
    if analysis:
        sc["analysis"] = analysis
    return sc


def submit(service, sc: dict, wait: float = 0) -> dict:
    r = service.api("POST", "/jobs", json={"scenario": sc})
    assert r.status_code == 202, r.text
    job = r.json()
    if wait:
        job = service.api("GET", f"/jobs/{job['id']}", params={"wait": wait}).json()
        assert job["state"] == "succeeded", job
    return job


def groups_of(service, job_id: str) -> set[str]:
    """Plot groups the result holds (series with an abscissa)."""
    res = service.api("GET", f"/jobs/{job_id}/result").json()
    return {s["group"] or "other" for s in res["series"] if s["axis"]}


# ------------------------------------------------------------------ tests
#: The cases of the verification page's test: a closed form that passes and two published numbers
#: the model does not reproduce (known discrepancies, each shown with its reason). The page draws
#: every row the same way, so a few rows check what the whole table did; the table of every case
#: cost ~28 CPU-s of the browser service's worker (`trackvib validate`: 69 cases, 28.7 CPU-s; these
#: three 1.6 beyond the imports), and its cases are each run by tests/validation/test_validate.py
#: (issue 17: suite CPU). ``#/validation?cases=`` is the page's link to a few cases.
VERIFICATION_CASES = ("hertz-circular", "levels-paper001-ratp", "solares-published")


@pytest.fixture(scope="module", autouse=True)
def verification_table(service):
    """The verification table of VERIFICATION_CASES computes while this file's tests run, for
    test_verification_table_page. Started here rather than with the service: the browser tests
    run in two xdist groups with a service each (tests/conftest.py), and only the one holding
    this file needs the table."""
    service.api("POST", "/validation", json={"cases": list(VERIFICATION_CASES)})


def test_service_serves_plotly(service):
    """The dashboard needs plotly.js from the service itself (no CDN): the installed
    plotly package's plotly.min.js at /vendor/plotly.min.js (or /static/vendor/...)."""
    assert service.served_plotly() is not None, (
        "the service does not serve plotly.js; add a route /vendor/plotly.min.js returning "
        "plotly/package_data/plotly.min.js of the installed plotly package (before the static mount of frontend/)")


def test_landing_one_click_runs_default_preset_and_shows_every_plot(page, service):
    """The newcomer's path: open the page, press the one button, watch the progress reach
    100 %, see the passage's accelerograms, spectra, 1/3-octave levels and attenuation."""
    page.goto(service.url + "/")
    btn = page.wait_for_selector("#run-default")
    page.wait_for_selector("[data-path='speed'] input")
    shot(page, "01-landing", full_page=False)
    presets = service.api("GET", "/presets").json()
    default = next((p for p in presets if p["analysis"] == "passage"), presets[0])
    assert default["name"] in btn.inner_text() or default["title"] in btn.inner_text()
    btn.click()
    page.wait_for_url("**/#/job/*")
    page.wait_for_selector("#job-progress")
    settle(page, 1500)
    shot(page, "02-progress", full_page=False)
    seen = wait_succeeded(page)
    assert seen[-1] == 100.0 and page.get_attribute("#job-progress", "value") == "1"
    job_id = page.url.rsplit("/", 1)[-1]
    # every group the result holds is drawn: wait_succeeded waited for the result region's
    # aria-busy="false", which the job view sets only after renderResult has drawn the groups one
    # after another (frontend/js/views/job.js), so no further wait is needed (a 30 s poll here
    # added nothing but 30 s to a failing run; CI once checked before the velocity plot was
    # drawn, when the test waited for the first plot only)
    want = {f"plot-{g}" for g in groups_of(service, job_id)}
    drawn = {p["id"]: p for p in plots(page, "#result")}
    assert want <= set(drawn), sorted(want - set(drawn))
    for p in drawn.values():
        assert p["points"] > 0, p
        assert all("[" in t for t in p["titles"].values() if t), p["titles"]  # a unit on every axis title
    res = service.api("GET", f"/jobs/{job_id}/result").json()
    assert res["kind"] == "passage"
    # the metrics table reads the typed metrics: a row per Metric, its name, value and unit, the meaning as a tooltip
    assert page.locator("#metrics tbody tr").count() == len(res["metrics"]) > 0
    m0 = next(m for m in res["metrics"] if m["key"] == "sleeper.max_peak [m/s^2]")
    cells = page.locator(f"#metrics tr[data-metric='{m0['key']}'] td")
    assert cells.nth(0).text_content() == "sleeper.max_peak" and cells.nth(0).get_attribute("title") == m0["description"] != ""
    assert cells.nth(2).text_content() == "m/s²" and float(cells.nth(1).text_content()) == pytest.approx(m0["value"], rel=1e-3)
    n_sensors = len(res["scenario"]["sensors"])
    acc = drawn["plot-accelerogram"]
    assert acc["traces"] == n_sensors and acc["points"] > 1000
    assert any("Time [s]" in t for t in acc["titles"].values()) and any("m/s²" in t for t in acc["titles"].values())
    spec = drawn["plot-spectrum"]
    assert spec["traces"] == n_sensors and "Frequency [Hz]" in spec["titles"]["xaxis"]
    third = drawn["plot-third_octave"]
    assert third["points"] > 0 and "dB re 1e-9 m/s" in third["titles"]["yaxis"]
    att = drawn["plot-attenuation"]
    assert att["names"] == ["peak", "RMS"] and "Depth below sleeper top [m]" == att["titles"]["xaxis"]
    shot(page, "03-default-result")
    for g in ("accelerogram", "spectrum", "third_octave", "attenuation"):
        page.locator(f"#plot-{g}").locator("xpath=..").screenshot(path=str(SHOTS / f"03-{g}.png"))


def test_preset_form_change_field_submit_progress_and_transfer_plots(page, service):
    page.goto(service.url + "/")
    page.wait_for_selector("#preset-select")
    page.select_option("#preset-select", "ldv-reference")
    page.click("#load-preset")
    page.wait_for_function("() => document.querySelector('#preset-desc').textContent.startsWith('ldv-reference')")
    # change the analysis to a hammer test and one of its fields
    page.select_option("#f-analysis", "hammer")
    field = page.locator("[data-path='analysis.n_impacts'] input")
    field.fill("3")
    assert page.locator("[data-path='analysis.n_impacts'] .unit").count() == 0  # dimensionless: no unit tag
    assert page.locator("[data-path='speed'] select.unit").input_value() == "m/s"  # SI until the user picks km/h
    shot(page, "04-form-hammer", full_page=False)
    page.click("#submit")
    page.wait_for_url("**/#/job/*")
    seen = wait_succeeded(page)
    assert seen[-1] == 100.0
    job_id = page.url.rsplit("/", 1)[-1]
    res = service.api("GET", f"/jobs/{job_id}/result").json()
    assert res["kind"] == "hammer" and res["scenario"]["analysis"]["n_impacts"] == 3
    by = {p["id"]: p for p in plots(page, "#result")}
    tf = by["plot-transfer"]
    titles = " | ".join(tf["titles"].values())
    assert "dB re 1 m/N" in titles and "Phase [°]" in titles and "Coherence [–]" in titles
    assert tf["points"] > 0
    assert by["plot-accelerogram"]["points"] > 0
    # downloads: PNG of a figure, the result JSON with the arrays, the HTML report with inline SVG
    with page.expect_download() as d:
        page.locator("#plot-transfer").locator("xpath=..").get_by_role("button", name="PNG", exact=True).click()
    assert d.value.suggested_filename.endswith(".png")
    with open(d.value.path(), "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    with page.expect_download() as d:
        page.click("#download-json")
    body = json.loads(open(d.value.path()).read())
    assert body["kind"] == "hammer" and "arrays" in body
    with page.expect_download(timeout=60_000) as d:
        page.click("#download-report")
    html = open(d.value.path(), encoding="utf-8").read()
    assert "<h2>Metrics</h2>" in html and html.count("data:image/svg+xml") >= 2
    # the report's metrics table reads the typed metrics: name, unit and meaning in columns of their own
    import html as H
    assert "<th>metric</th><th>value</th><th>unit</th><th>meaning</th>" in html
    assert all(f"<td>{H.escape(m['name'])}</td>" in html for m in res["metrics"]) and res["metrics"]
    shot(page, "05-hammer-result")


def test_validation_errors_inline_and_from_the_service(page, service):
    page.goto(service.url + "/")
    speed = page.wait_for_selector("[data-path='speed'] input")
    n_jobs = len(service.api("GET", "/jobs").json()["jobs"])
    speed.fill("-5")
    err = page.locator("[data-path='speed'] .field-error")
    assert err.inner_text() == "Input should be greater than 0 m/s"
    assert speed.get_attribute("aria-invalid") == "true"
    page.click("#submit")
    assert "Not submitted" in page.inner_text("#submit-message")
    assert "speed: Input should be greater than 0 m/s" in page.inner_text(".form-errors")
    speed.scroll_into_view_if_needed()
    shot(page, "06-inline-error", full_page=False)
    assert len(service.api("GET", "/jobs").json()["jobs"]) == n_jobs  # nothing was submitted
    # a rule the schema cannot express (f_min < f_max) comes back from the service (422)
    speed.fill("10")
    assert err.inner_text() == ""
    page.select_option("#f-analysis", "receptance")
    page.fill("[data-path='analysis.f_min'] input", "3000")
    page.click("#submit")
    page.wait_for_function("() => document.querySelector('#submit-message').textContent.includes('refused')")
    msg = page.inner_text("#submit-message")
    assert "f_min" in msg and "must be below" in msg
    assert "must be below" in page.inner_text(".form-errors")
    # shown at the field it names, which has the focus
    assert "must be below" in page.inner_text("[data-path='analysis.f_min'] .field-error")
    assert page.evaluate("document.activeElement.name") == "analysis.f_min"
    shot(page, "07-service-error", full_page=False)
    assert len(service.api("GET", "/jobs").json()["jobs"]) == n_jobs


def test_upload_plotted_at_once_refusal_and_overlay(page, service, tmp_path):
    fs, n = 1000.0, 2000
    good = tmp_path / "passage-a1.csv"
    good.write_text("t [s],a1 [g]\n" + "\n".join(f"{k / fs},{0.05 * math.sin(2 * math.pi * 40 * k / fs)}" for k in range(n)) + "\n")
    bad = tmp_path / "no-unit.csv"
    bad.write_text("t,a1\n" + "\n".join(f"{k / fs},0.1" for k in range(50)) + "\n")
    page.goto(service.url + "/#/uploads")
    page.wait_for_selector("#dropzone")
    # drag and drop the good file onto the zone
    dt = page.evaluate_handle("""([name, text]) => { const d = new DataTransfer();
        d.items.add(new File([text], name, {type: 'text/csv'})); return d; }""", [good.name, good.read_text()])
    page.dispatch_event("#dropzone", "drop", {"dataTransfer": dt})
    page.wait_for_selector(".upload-line.ok")
    card = page.wait_for_selector("article.upload.fresh .plot.plotted")
    meta = page.inner_text("article.upload.fresh .upload-meta")
    assert "fs 1000 Hz" in meta and "m/s²" in meta and "duration 2 s" in meta and "file: g" in meta
    p = plots(page, "article.upload.fresh")[0]
    assert p["points"] > 1000 and "Time [s]" in p["titles"]["xaxis"]
    # the file without a unit is refused, with the reason
    page.set_input_files("#upload-file", str(bad))
    refused = page.wait_for_selector(".upload-line.refused")
    assert "no-unit.csv refused" in refused.inner_text() and "unit" in refused.inner_text().split("refused:")[1]
    shot(page, "08-uploads")
    # overlay the measured record on a predicted accelerogram
    job = submit(service, scenario(service, "ldv-reference", kind="hammer"), wait=120)
    page.goto(f"{service.url}/#/job/{job['id']}")
    wait_succeeded(page)
    page.wait_for_function("() => document.querySelector('#overlay-measurement option') && document.querySelector('#overlay-measurement').value.includes('::')")
    page.click("#overlay-add")
    page.wait_for_function("() => document.querySelector('#plot-accelerogram').data.some(t => t.meta && t.meta.measured)")
    acc = next(p for p in plots(page, "#result") if p["id"] == "plot-accelerogram")
    assert acc["measured"] == ["measured: a1"]
    page.locator("#plot-accelerogram").scroll_into_view_if_needed()
    shot(page, "09-overlay")


def test_cancel_a_running_job(page, service):
    sc = scenario(service, "ldv-reference", kind="sweep", parameter="track.ballast.stiffness",
                  values=[2e7 + 1e6 * i for i in range(60)], base_kind="receptance")
    job = submit(service, sc)
    page.goto(f"{service.url}/#/job/{job['id']}")
    page.wait_for_function("() => document.querySelector('#job-state') && document.querySelector('#job-state').textContent.includes('running')", timeout=60_000)
    page.wait_for_function("() => parseFloat(document.querySelector('#job-percent').textContent) > 0", timeout=60_000)
    shot(page, "10-running", full_page=False)
    page.click("#cancel-job")
    page.wait_for_function("() => document.querySelector('#job-state').textContent.includes('cancelled')", timeout=30_000)
    assert page.is_hidden("#cancel-job")
    assert service.api("GET", f"/jobs/{job['id']}").json()["state"] == "cancelled"
    shot(page, "11-cancelled", full_page=False)


def test_jobs_list_and_compare_runs_with_synchronised_axes(page, service):
    ids = []
    for k in (3.5e7, 7e7, 1e8):  # ballast stiffness, as paper 001 compares
        sc = scenario(service, "ldv-reference", kind="hammer")
        sc["name"] = f"ballast {k:.2g}"
        sc["track"]["ballast"]["stiffness"] = k
        ids.append(submit(service, sc, wait=120)["id"])
    page.goto(service.url + "/#/jobs")
    page.wait_for_selector("table.jobs")
    for i in ids:
        assert page.get_attribute(f"tr[data-id='{i}']", "data-state") == "succeeded"
        page.check(f"#sel-{i}")
    shot(page, "12-jobs", full_page=False)
    page.click("#compare-selected")
    page.wait_for_selector("#compare-out[data-done='true'] #compare-transfer.js-plotly-plot")
    # overlaid by default (tests/e2e/test_compare_ui.py); side by side, the panels' axes are synchronised
    page.check("#compare-mode-side")
    page.wait_for_selector("#compare-out[data-done='true'][data-mode='side'] #compare-transfer.js-plotly-plot")
    assert "track.ballast.stiffness" in page.inner_text("#compare-out")
    figs = {p["id"]: p for p in plots(page, "#compare-out")}
    tf = figs["compare-transfer"]
    assert page.locator("#compare-out .error").count() == 0, page.inner_text("#compare-out")
    assert tf["matches"]["xaxis2"] == "x" and tf["matches"]["xaxis3"] == "x" and tf["matches"]["yaxis3"] == "y"
    # zoom one panel: the others follow
    ranges = page.evaluate("""async () => { const g = document.querySelector('#compare-transfer');
        await Plotly.relayout(g, {'xaxis3.range': [2, 2.5]});
        return [g._fullLayout.xaxis.range, g._fullLayout.xaxis2.range, g._fullLayout.xaxis3.range]; }""")
    assert ranges[0] == ranges[1] == ranges[2] == [2, 2.5]
    shot(page, "13-compare")


def test_verification_table_page(page, service):
    page.goto(service.url + "/#/validation?cases=" + ",".join(VERIFICATION_CASES))
    page.wait_for_selector("#validation-table table.validation", timeout=240_000)
    rows = service.api("GET", "/validation", params={"cases": ",".join(VERIFICATION_CASES)}).json()["rows"]
    assert sorted(r["id"] for r in rows) == sorted(VERIFICATION_CASES)
    assert page.locator("#validation-selection a[href='#/validation']").count() == 1  # the way to every case
    assert page.locator("table.validation tbody tr").count() == len(rows) > 0
    passed = sum(r["status"] == "pass" for r in rows)
    assert f"{passed} of {len(rows)} cases pass" in page.inner_text("#validation-table")
    known = [r for r in rows if r["status"] == "known-discrepancy"]
    assert passed and known, rows  # both kinds of row are drawn
    assert page.locator("tr.known").count() == len(known)
    for r in known:  # the reason is shown, not just a red mark
        assert r["known_discrepancy"][:60] in page.inner_text(f"tr[data-id='{r['id']}']")
    shot(page, "14-verification")


def test_keyboard_and_labels(page, service):
    page.goto(service.url + "/")
    page.wait_for_selector("[data-path='speed'] input")
    page.keyboard.press("Tab")
    assert page.evaluate("document.activeElement.className") == "skip"
    unlabelled = page.evaluate("""() => [...document.querySelectorAll('main input, main select, main textarea')]
        .filter(e => e.type !== 'hidden' && !(e.labels && e.labels.length) && !e.getAttribute('aria-label') && !e.getAttribute('aria-labelledby'))
        .map(e => e.id || e.name)""")
    assert unlabelled == []
    for _ in range(40):  # the one-click button is reachable from the keyboard
        page.keyboard.press("Tab")
        if page.evaluate("document.activeElement.id") == "run-default":
            break
    assert page.evaluate("document.activeElement.id") == "run-default"


def test_rail_profile_upload_goes_into_the_scenario(page, service, tmp_path):
    prof = tmp_path / "survey.csv"
    prof.write_text("x [m],z [mm]\n" + "\n".join(f"{0.1 * k:.1f},{0.2 * math.sin(k / 5):.6f}" for k in range(120)) + "\n")
    page.goto(service.url + "/#/uploads")
    page.wait_for_selector("#dropzone")
    page.select_option("#upload-kind", "profile")
    page.set_input_files("#upload-file", str(prof))
    page.wait_for_selector("article.upload.fresh .plot.plotted")
    p = plots(page, "article.upload.fresh")[0]
    assert "Position [m]" in p["titles"]["xaxis"] and "Elevation [m]" in p["titles"]["yaxis"]
    page.goto(service.url + "/")
    page.wait_for_selector("[data-path='speed'] input")
    page.wait_for_function("() => document.querySelector('#profile-upload').options.length > 1")
    page.select_option("#profile-upload", index=1)
    page.click("#use-profile")
    # the form re-renders with the upload (the preset may carry a profile of its own before)
    page.wait_for_function("""() => document.querySelector('#preset-desc').textContent.startsWith('rail_profile set from')""")
    assert page.inner_text("[data-path='rail_profile.position'] .field-help") == "120 values, from 0 to 11.9"
    elev = page.input_value("[data-path='rail_profile.elevation'] textarea")
    written_mm = float(f"{0.2 * math.sin(5 / 5):.6f}")  # sample 5 as written in the file [mm]
    assert math.isclose(float(elev.split(", ")[5]), written_mm * 1e-3, rel_tol=1e-12)  # in the scenario [m]


def test_form_and_plot_helpers_in_the_browser(page, service):
    """The pure helpers, run by the browser's own module loader: number parsing, the
    pydantic-worded constraint messages, the unit split of a description, log-bin decimation."""
    page.goto(service.url + "/")
    page.wait_for_selector("#run-default")
    out = page.evaluate("""async () => {
        const f = await import('/js/forms.js');
        const u = await import('/js/util.js');
        const r = await import('/js/views/resultdata.js');
        const x = Array.from({length: 100000}, (_, k) => (k + 1) * 0.01);
        const y = x.map((v, k) => (k === 123 ? 50 : Math.sin(v)));
        const d = r.logDecimate(x, y, 500);
        return {
          nums: ['2.1e11', '0,3', '1 500', '', 'abc', '1e'].map(t => String(f.parseNumber(t))),
          gt: f.checkScalar({exclusiveMinimum: 0}, 0, {unit: 'm/s'}),
          ge: f.checkScalar({minimum: 10, maximum: 20000}, 9, {integer: true}),
          le: f.checkScalar({minimum: 10, maximum: 20000}, 20001, {integer: true}),
          lt: f.checkScalar({minimum: 0, exclusiveMaximum: 0.5}, 0.5),
          int: f.checkScalar({}, 2.5, {integer: true}),
          ok: f.checkScalar({exclusiveMinimum: 0}, 1e-12),
          desc: u.parseDescription("Cross-section area of one rail [m²] (UIC 45: 57.3 cm²)"),
          dimensionless: u.prettyUnit('-'), sq: u.prettyUnit('m/s^2'),
          dec: {n: d.x.length, peak: Math.max(...d.y), first: d.x[0], sorted: d.x.every((v, i) => !i || v >= d.x[i - 1])},
        };
    }""")
    assert out["nums"] == ["210000000000", "0.3", "1500", "null", "NaN", "NaN"]
    assert out["gt"] == "Input should be greater than 0 m/s"
    assert out["ge"] == "Input should be greater than or equal to 10"
    assert out["le"] == "Input should be less than or equal to 20000"
    assert out["lt"] == "Input should be less than 0.5"
    assert out["int"] == "Input should be a valid integer"
    assert out["ok"] is None
    assert out["desc"] == {"label": "Cross-section area of one rail", "unit": "m²", "remark": "(UIC 45: 57.3 cm²)"}
    assert out["dimensionless"] == "" and out["sq"] == "m/s²"
    # at most two points (min, max) per log bin, the isolated peak kept, order kept
    assert out["dec"]["n"] <= 1000 and out["dec"]["peak"] == 50 and out["dec"]["first"] == 0.01 and out["dec"]["sorted"]
