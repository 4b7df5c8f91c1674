"""A diagnosis driven end to end in the dashboard, as a user would do it.

Two measured passages are made in the truth world of the diagnosis tests (a 5 cm flat hidden
on the second axle, random roughness, sensor noise; tests/diagnosis/truth_world.py, read only),
written as CSV files (time column, one column per channel, units in the header) with the
surveyed rail profile, uploaded through the Uploads page's file input, and diagnosed from the
Run page (the nominal scenario opened from its JSON file, analysis ``diagnose``, the passages
picked in the form's "Measured passages" editor: upload, channel, speed, first-axle time, survey). The test then checks what a person sees on the result: the named cause
in words with its parameter, the validated gain, RMSD before/after on the calibration and the
validation passage, the overlay of measured, nominal and extended model, and the extended
scenario as a download. Bad inputs (a CSV without units; no passage; a speed of 0) must be refused on the page with
a message naming the problem or the field, and nothing submitted.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from tests.diagnosis import truth_world as tw
from backend.client import metric_values
from tests.e2e.conftest import shot
from tests.e2e.test_dashboard import wait_succeeded

pytestmark = pytest.mark.e2e

SHOTS = Path("/tmp/shots")
HIDDEN = tw.Hidden(flat=(1, 0.05, 1.0))  # axle index 1, flat length 5 cm, phase 1 m (as tests/diagnosis/test_diagnose_cli.py)
SEED = 3


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    d = tmp_path_factory.mktemp("diag-ui")
    scn, passages = tw.make_passages(HIDDEN, seed=SEED)
    (d / "nominal.json").write_text(scn.model_dump_json(indent=1))
    files, pf = tw.write_passage_files(d, passages, name="diag-passage{i}-{speed:g}ms.csv",
                                       profile_name="diag-survey-10mm.csv")
    bad = d / "diag-passage-no-units.csv"
    bad.write_text("time,sleeper0\n" + "\n".join(f"{k / 4096:.9g},{np.sin(k / 10):.6g}" for k in range(400)) + "\n")
    return {"dir": d, "files": files, "profile": pf, "bad": bad, "passages": passages, "nominal": d / "nominal.json"}


def _diagnosis_figures(page) -> list[dict]:
    """The figures of the diagnosis group, in page order: traces (name, finite points, colour),
    panel annotations and the bar chart's categories and colours."""
    return page.evaluate("""() => [...document.querySelectorAll('#plot-diagnosis .js-plotly-plot')].map(g => ({
        title: (g._fullLayout.title && g._fullLayout.title.text) || '',
        annotations: (g._fullLayout.annotations || []).map(a => a.text),
        traces: g.data.map(t => ({name: t.name, type: t.type, y: (t.y || []).map(String),
                                  points: (t.x || []).filter(v => v !== null && Number.isFinite(Number(v))).length,
                                  colours: t.marker && Array.isArray(t.marker.color) ? t.marker.color : null})),
    }))""")


def test_diagnosis_from_uploads_names_the_flat_and_shows_the_gain(page, service, site):
    t_start = time.monotonic()
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.goto(service.url + "/#/uploads")
    page.wait_for_selector("#dropzone")
    # ---- the two passages and the survey, through the file input
    page.set_input_files("#upload-file", [str(f) for f in site["files"]])
    page.wait_for_function("() => document.querySelectorAll('.upload-line.ok').length >= 2", timeout=30_000)
    page.select_option("#upload-kind", "profile")
    page.set_input_files("#upload-file", str(site["profile"]))
    page.wait_for_function("() => document.querySelectorAll('.upload-line.ok').length >= 3", timeout=30_000)
    # the cards of this page's uploads (other tests of the session upload files of their own)
    cards = page.evaluate("""() => Object.fromEntries([...document.querySelectorAll('article.upload.fresh')]
        .map(a => [a.querySelector('h2').firstChild.textContent.trim(), {id: a.dataset.id, meta: a.querySelector('.upload-meta').textContent}]))""")
    for f in site["files"]:
        assert "sleeper0" in cards[f.name]["meta"] and "fs 4096 Hz" in cards[f.name]["meta"] and "m/s²" in cards[f.name]["meta"], cards[f.name]
    assert set(cards) == {f.name for f in site["files"]} | {site["profile"].name}, cards
    n_survey = len(site["passages"][0]["rail_profile"].position)
    assert f"profile: {n_survey} points" in cards[site["profile"].name]["meta"], cards[site["profile"].name]
    ids = {name: c["id"] for name, c in cards.items()}
    # ---- a bad input: no units in the header -> refused on the page, naming the column and the unit
    page.select_option("#upload-kind", "measurement")
    page.set_input_files("#upload-file", str(site["bad"]))
    refused = page.wait_for_selector(".upload-line.refused")
    why = refused.inner_text()
    assert f"{site['bad'].name} refused" in why and "'time'" in why and "unit is missing" in why, why
    assert "Traceback" not in why
    assert site["bad"].name not in cards and page.locator(f"article.upload h2:has-text('{site['bad'].name}')").count() == 0
    shot(page, "diag-uploads")
    # ---- the diagnosis, from the Run page: the nominal scenario from its file, analysis `diagnose`
    page.goto(service.url + "/")
    page.wait_for_selector("[data-path='speed'] input")
    page.set_input_files("#scenario-file", str(site["nominal"]))
    page.wait_for_function("() => document.querySelector('#preset-desc').textContent.startsWith('Opened nominal.json')")
    page.select_option("#f-analysis", "diagnose")
    # ---- the passages editor: no JSON to type; it starts with one empty passage row
    page.wait_for_selector("#passages-editor")
    assert page.locator("[data-path='analysis.passages'] textarea").count() == 0  # the raw JSON field is replaced
    page.wait_for_function("(ids) => ids.every(id => document.querySelector(`#f-analysis-passages-0-upload option[value='${id}']`))",
                           arg=[ids[f.name] for f in site["files"]])
    assert page.locator("#f-analysis-passages-rail_profile_id option[value='%s']" % ids[site["profile"].name]).count() == 1
    assert page.locator(".passage-row").count() == 1
    n_jobs = len(service.api("GET", "/jobs").json()["jobs"])
    # bad input 1: no passage at all -> refused in the page, naming the field, nothing submitted
    page.click("#f-analysis-passages-0-remove")
    assert page.locator(".passage-row").count() == 0
    page.click("#submit")
    assert "At least one measured passage" in page.inner_text("#passages-err")
    assert "analysis.passages: At least one measured passage" in page.inner_text(".form-errors")
    assert "Not submitted" in page.inner_text("#submit-message")
    # the two passages, through the form: upload, channel (from that upload), speed, first-axle time
    for i, (f, p) in enumerate(zip(site["files"], site["passages"])):
        page.click("#add-passage")
        assert page.evaluate("document.activeElement.id") == f"f-analysis-passages-{i}-upload"  # focus goes to the new row
        page.select_option(f"#f-analysis-passages-{i}-upload", ids[f.name])
        assert page.eval_on_selector(f"#f-analysis-passages-{i}-channel", "s => [...s.options].map(o => o.value)") == ["sleeper0"]
        assert page.input_value(f"#f-analysis-passages-{i}-channel") == "sleeper0"
        page.fill(f"#f-analysis-passages-{i}-speed", f"{p['reported_speed']:g}")
        kmh = float(format(p["reported_speed"] * 3.6, ".4g"))
        assert page.inner_text(f"#f-analysis-passages-{i}-kmh") == f"= {kmh:g} km/h"  # the speed in km/h beside it
        page.fill(f"#f-analysis-passages-{i}-first_axle_time", f"{float(p['first_axle_time']):.6f}")
    assert page.inner_text(".passage-row[data-index='0'] legend").endswith("fit (calibration)")
    assert page.inner_text(".passage-row[data-index='1'] legend").endswith("validation (the gain)")
    assert "fitted on passage 0 and the gain is measured on passage 1" in page.inner_text("#passages-split")
    page.select_option("#f-analysis-passages-rail_profile_id", ids[site["profile"].name])
    # bad input 2: a speed of 0 -> the field's own message at once and on Submit, nothing submitted
    page.fill("#f-analysis-passages-1-speed", "0")
    assert page.inner_text("#f-analysis-passages-1-speed-err") == "Input should be greater than 0 m/s"
    assert page.get_attribute("#f-analysis-passages-1-speed", "aria-invalid") == "true"
    page.click("#add-passage")  # adding and removing a row rebuilds the rows: the typed 0 and its message stay
    page.click("#f-analysis-passages-2-remove")
    assert page.input_value("#f-analysis-passages-1-speed") == "0"
    assert page.inner_text("#f-analysis-passages-1-speed-err") == "Input should be greater than 0 m/s"
    page.click("#submit")
    assert "analysis.passages.1.reported_speed: Input should be greater than 0 m/s" in page.inner_text(".form-errors")
    assert "#/job/" not in page.url and len(service.api("GET", "/jobs").json()["jobs"]) == n_jobs
    page.fill("#f-analysis-passages-1-speed", f"{site['passages'][1]['reported_speed']:g}")
    assert page.inner_text("#f-analysis-passages-1-speed-err") == ""
    assert page.inner_text("#submit-message") == "" and page.locator(".form-errors").is_hidden()  # the refusal follows the fix
    # one greedy round (as tests/diagnosis do): every cause of the catalogue is still fitted and ranked
    page.fill("#f-analysis-options-max_causes", "1")
    assert "fs 4096 Hz" in page.inner_text("#f-analysis-passages-0-upload-help")  # what the chosen record holds
    unlabelled = page.evaluate("""() => [...document.querySelectorAll('#passages-editor :is(input, select, textarea), #diagnosis-options :is(input, select, textarea)')]
        .filter(e => !(e.labels && e.labels.length)).map(e => e.id || e.outerHTML.slice(0, 80))""")
    assert unlabelled == [], unlabelled
    # the screenshot of the form: a viewport tall enough that the sticky Submit bar sits below it
    page.set_viewport_size({"width": 1280, "height": 1400})
    page.evaluate("document.activeElement && document.activeElement.blur()")
    page.evaluate("document.querySelector(\"[data-path='analysis']\").scrollIntoView({block: 'start'})")
    page.locator("[data-path='analysis']").screenshot(path=str(SHOTS / "diagnosis-form.png"))  # docs/img/diagnosis-form.png
    page.set_viewport_size({"width": 1280, "height": 900})
    # what the form submits: the passages naming the uploads ("ID:channel"), which the service resolves
    t_submit = time.monotonic()
    with page.expect_request(lambda r: r.method == "POST" and r.url.endswith("/api/v1/jobs")) as req:
        page.click("#submit")
    sent = req.value.post_data_json["scenario"]["analysis"]
    passages = [{"measurement_id": f"{ids[f.name]}:sleeper0", "reported_speed": p["reported_speed"],
                 "first_axle_time": round(float(p["first_axle_time"]), 6), "rail_profile_id": ids[site["profile"].name]}
                for f, p in zip(site["files"], site["passages"])]
    assert sent == {"kind": "diagnose", "passages": passages, "options": {"max_causes": 1}}, sent
    page.wait_for_url("**/#/job/*")
    wait_succeeded(page, timeout=120_000)
    t_done = time.monotonic()
    job_id = page.url.rsplit("/", 1)[-1]
    res = service.api("GET", f"/jobs/{job_id}/result").json()
    assert res["kind"] == "diagnose"
    acc = res["diagnosis"]["accepted"]  # the typed report (solvers/diagnosis_report.py)
    assert [a["cause"] for a in acc] == ["wheel_flat"], res["diagnosis"]["summary"]
    assert [(a["cause"], a["gain_pct"]) for a in res["info"]["accepted"]] == [(a["cause"], a["gain_pct"]) for a in acc]  # deprecated copy
    flat = acc[0]

    # ---- what a person sees first: the cause in words, its parameters, the validated gain
    head = page.locator("#diagnosis-headline")
    assert head.count() == 1, "the result page shows no diagnosis headline"
    assert head.get_attribute("data-cause") == "wheel_flat"
    assert page.inner_text("#diag-cause").startswith("Wheel flat")
    params = page.inner_text("#diagnosis-headline .diag-params")
    length_mm = float(params.split("flat of ", 1)[1].split(" mm", 1)[0])
    assert length_mm == pytest.approx(flat["parameters"]["length_m"] * 1e3, rel=2e-3), params  # shows the fitted value
    true_axle, true_len = HIDDEN.flat[0], HIDDEN.flat[1]
    assert 0.5 <= length_mm / (true_len * 1e3) <= 2.0, params  # within the diagnosis tests' tolerance (factor 2)
    assert f"(axle index {true_axle})" in params and "2nd axle" in params, params
    gain_txt = page.inner_text("#diag-gain")
    shown_gain = float(page.get_attribute("#diag-gain", "data-gain"))
    assert shown_gain == pytest.approx(flat["gain_pct"], abs=0.05) and shown_gain >= flat["min_gain_pct"]
    assert f"{flat['gain_pct']:.1f} % better" in gain_txt, gain_txt
    m = flat["metric"]  # the flat is judged on its primary misfit (issue 10: the impact envelope)
    assert f"{flat[f'validation_{m}_before']:.3g} → {flat[f'validation_{m}_after']:.3g}" in gain_txt, gain_txt
    # RMSD before/after on the calibration and the validation passage, as the service computed them
    rows = page.evaluate("""() => [...document.querySelectorAll('#diag-rmsd tbody tr')].map(r => ({
        p: r.dataset.passage, cells: [...r.cells].map(c => c.textContent)}))""")
    assert [r["p"] for r in rows] == ["0", "1"]
    assert "calibration" in rows[0]["cells"][1] and "validation" in rows[1]["cells"][1]
    for r in rows:
        b, a = metric_values(res["metrics"])[f"passage{r['p']}.baseline.rmsd [-]"], metric_values(res["metrics"])[f"passage{r['p']}.extended.rmsd [-]"]
        assert float(r["cells"][2]) == pytest.approx(b, rel=2e-3) and float(r["cells"][3]) == pytest.approx(a, rel=2e-3)
        assert a < b and r["cells"][4].startswith("−"), r  # the extended model is closer on both passages
    assert "validated on passage 1" in page.inner_text("#diag-split")
    assert page.inner_text("#diag-unexplained").startswith("Unexplained events: none")
    assert head.get_attribute("data-verdict") == res["diagnosis"]["verdict"] == "explained"

    # ---- the evidence plots, drawn with data
    figs = _diagnosis_figures(page)
    ba = figs[0]
    names = [t["name"] for t in ba["traces"]]
    assert {"measured", "nominal model", "extended model"} <= set(names), names
    assert all(t["points"] > 1000 for t in ba["traces"]), [(t["name"], t["points"]) for t in ba["traces"]]
    assert "Validation passage 1" in ba["title"] and f"{flat['gain_pct']:.1f} %" in ba["title"]
    assert any(f"RMSD {metric_values(res['metrics'])['passage1.baseline.rmsd [-]']:.3g}" in a for a in ba["annotations"])
    assert any(f"RMSD {metric_values(res['metrics'])['passage1.extended.rmsd [-]']:.3g}" in a for a in ba["annotations"])
    assert any("Residual" in f["title"] and sum(t["points"] for t in f["traces"]) > 1000 for f in figs)
    bars = next(f for f in figs if f["title"].startswith("Validated gain per candidate cause"))
    cats = [y.split(" <span")[0] for y in bars["traces"][0]["y"]]
    assert set(cats) == {f["cause"] for f in res["diagnosis"]["findings"]} and len(cats) == 9
    claimed = {c for c, col in zip(cats, bars["traces"][0]["colours"]) if col == "#D55E00"}
    assert claimed == {"wheel_flat"}
    verdicts = dict(zip(cats, bars["annotations"]))  # one verdict per bar, in the same order
    assert verdicts["wheel_flat"] == f"<b>{flat['gain_pct']:.1f} % — claimed</b>", verdicts
    assert all("— claimed" not in v for c, v in verdicts.items() if c != "wheel_flat"), verdicts
    assert len(figs) >= 5 and all(f["traces"] and all(t["points"] > 0 for t in f["traces"]) for f in figs)

    # ---- the extended scenario: downloadable, valid, with the fitted flat written in
    with page.expect_download() as d:
        page.click("#download-extended")
    assert d.value.suggested_filename.endswith("-extended-" + job_id + ".json")
    ext = json.loads(Path(d.value.path()).read_text())
    from solvers.config import Scenario
    Scenario.model_validate(ext)  # ready to rerun
    wf = ext["defects"]["wheel_flats"]
    assert len(wf) == 1 and wf[0]["axle"] == flat["parameters"]["axle"] and wf[0]["length"] == pytest.approx(flat["parameters"]["length_m"])
    # ---- screenshots: the first screen, the whole page, the headline with the before/after figure
    page.evaluate("document.activeElement && document.activeElement.blur()")
    page.mouse.move(0, 0)
    page.evaluate("window.scrollTo(0, 0)")
    page.screenshot(path=str(SHOTS / "diagnosis-result-top.png"))
    page.screenshot(path=str(SHOTS / "diagnosis-result-full.png"), full_page=True)
    top = page.locator("#diagnosis-headline").bounding_box()
    fig0 = page.locator("#plot-diagnosis .plot.sub").first.bounding_box()
    sy = page.evaluate("window.scrollY")
    page.screenshot(path=str(SHOTS / "diagnosis-result.png"), full_page=True,
                    clip={"x": 0, "y": top["y"] + sy - 12, "width": 1280, "height": fig0["y"] + fig0["height"] - top["y"] + 24})

    # the shareable HTML report starts with the same headline (without its buttons)
    with page.expect_download(timeout=60_000) as d:
        page.click("#download-report")
    html = Path(d.value.path()).read_text(encoding="utf-8")
    card = html.split('id="diagnosis-headline"', 1)[1].split("<h2>Provenance</h2>", 1)[0]
    assert "Wheel flat" in card and f"{flat['gain_pct']:.1f} % better" in card and "<button" not in card

    # ---- a result as an older service serves it (the report only in info): shown the same
    def legacy(route):
        body = route.fetch().json()
        body.pop("diagnosis")
        route.fulfill(status=200, content_type="application/json", body=json.dumps(body))
    seen_now = (page.inner_text("#diag-cause"), page.inner_text("#diagnosis-headline .diag-params"), page.inner_text("#diag-gain"))
    page.route(f"**/api/v1/jobs/{job_id}/result", legacy)
    page.reload()
    page.wait_for_selector("#diagnosis-headline")
    assert (page.inner_text("#diag-cause"), page.inner_text("#diagnosis-headline .diag-params"), page.inner_text("#diag-gain")) == seen_now
    assert page.get_attribute("#diagnosis-headline", "data-verdict") == "explained"
    page.unroute(f"**/api/v1/jobs/{job_id}/result")
    job = service.api("GET", f"/jobs/{job_id}").json()
    print(f"diagnosis UI test: uploads and form {t_submit - t_start:.1f} s, job and result page {t_done - t_submit:.1f} s, "
          f"{time.monotonic() - t_start:.1f} s in all; job {job.get('created_at')} -> {job.get('started_at')} -> {job.get('finished_at')}")



@pytest.mark.parametrize("basis,expect", [
    ("evidence", "Claimed on its own evidence, not on this gain: validated sleeper/rail transfer gain 55.0 %"),
    ("agreement", "Claimed on the agreement of two independent fits, not on this gain alone: 0.72 and 0.70 mm agree"),
    ("gain", None)])
def test_headline_says_what_a_claim_rests_on(page, service, basis, expect):
    """A void claimed on its sleeper/rail transfer (validated spectral gain 0.7 %, below its 10 %)
    must not read as a claim on '0.7 % better' alone: the headline names the basis and its test.
    The module is rendered with a hand-made finding (a real evidence claim takes a world-2 run)."""
    row = dict(cause="hanging_sleeper", parameters={"gap_m": 7.24e-4, "sleeper": 0}, claimed=True, claim_basis=basis,
               evidence_claim={"passed": True, "test": "validated sleeper/rail transfer gain 55.0 % >= 10 %"},
               agreement_reason="0.72 and 0.70 mm agree", metric="spectrum",
               validation_spectrum_before=4.1, validation_spectrum_after=4.07, gain_pct=0.7, min_gain_pct=10)
    manifest = {"diagnosis": {"verdict": "explained", "top_cause": "hanging_sleeper", "accepted": [row]}, "metrics": [], "warnings": []}
    page.goto(service.url + "/")
    page.evaluate("""async (m) => { const d = await import('./js/views/diagnosis.js');
        document.body.replaceChildren(d.diagnosisHeadline(m)); }""", manifest)
    assert "band-level misfit" in page.inner_text("#diag-gain") and "4.1 → 4.07" in page.inner_text("#diag-gain")
    if expect is None:
        assert page.locator("#diag-basis").count() == 0
    else:
        assert expect in page.inner_text("#diag-basis")
