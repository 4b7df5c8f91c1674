"""The scenario form's layered ground: "Add layer" inserts above the half-space, and the
service's refusal of one layer shows at that layer's field only, counted as the form counts."""
from __future__ import annotations

import pytest

from tests.e2e.conftest import SHOT_WIDTHS, SHOTS

pytestmark = pytest.mark.e2e

ITEMS = "[data-path='track.layers'] fieldset.list-item"



def _scroll_to(page, selector):
    """Scroll an element into view for a screenshot, in one step in the page: the form
    re-renders after a preset loads, and a located element can be detached between
    Playwright's lookup and its scroll (CI: "Element is not attached to the DOM")."""
    page.wait_for_selector(selector)
    page.evaluate("(s) => document.querySelector(s).scrollIntoView({block: 'center'})", selector)

def test_add_layer_above_half_space_and_layer_error_at_its_field(page, service):
    page.goto(service.url + "/?preset=solares-feve#/")
    page.wait_for_selector("[data-path='speed'] input")
    page.select_option("#preset-select", "solares-feve")
    page.click("#load-preset")
    page.wait_for_selector(ITEMS)
    legends = page.locator(f"{ITEMS} > legend").all_inner_texts()
    n = len(service.api("GET", "/presets/solares-feve").json()["track"]["layers"])
    assert len(legends) == n and legends[-1].endswith("(half-space)"), legends
    btn = page.locator("button[data-add='track.layers']")
    assert btn.inner_text() == "Add continuum layer above the half-space"
    btn.click()
    after = page.locator(f"{ITEMS} > legend").all_inner_texts()
    assert len(after) == n + 1
    assert after[-2].startswith(f"continuum layer {n} — new continuum layer"), after
    assert after[-1] == legends[-1].replace(f"layer {n} ", f"layer {n + 1} "), after
    # remove it again, then make layer 2 (index 1) a second half-space: the service refuses
    page.locator(f"{ITEMS}").nth(n - 1).locator("> button", has_text="Remove").click()
    assert page.locator(ITEMS).count() == n
    page.fill("[data-path='track.layers.1.element_stiffness'] input", "")
    page.fill("[data-path='track.layers.1.thickness'] input", "")
    page.click("#submit")
    page.wait_for_function("() => document.querySelector('#submit-message').textContent.includes('refused')")
    err = page.inner_text("[data-path='track.layers.1.thickness'] .field-error")
    assert "track.layers[1]" in err and "(layer 2 in the form)" in err and "give thickness" in err, err
    # one field marked, not every input of the list
    red = page.evaluate("""() => [...document.querySelectorAll('input, select, textarea')].filter(e =>
        getComputedStyle(e).borderTopColor === 'rgb(213, 94, 0)').map(e => e.name || e.id)""")
    assert red == ["track.layers.1.thickness"], red
    for w in SHOT_WIDTHS:
        page.set_viewport_size({"width": w, "height": 900})
        _scroll_to(page, "[data-path='track.layers.1.thickness']")
        page.screenshot(path=str(SHOTS / f"25-layer-error-{w}.png"))


def test_numbers_rounded_with_engineering_readouts(page, service):
    """Raw floats ("2882424.2424242417 Pa", "6.944444444444445 m/s") read as 2.88242e6 Pa
    = 2.882 MPa and 6.94444 m/s = 25 km/h; an untouched field keeps its exact value."""
    page.goto(service.url + "/#/")
    page.wait_for_selector("[data-path='speed'] input")
    page.select_option("#preset-select", "solares-feve")
    page.click("#load-preset")
    page.wait_for_selector(ITEMS)
    sc = service.api("GET", "/presets/solares-feve").json()
    E = sc["track"]["layers"][0]["E"]
    shown = page.input_value("[data-path='track.layers.0.E'] input")
    assert len(shown.replace(".", "").split("e")[0]) <= 6 and float(shown) == pytest.approx(E, rel=1e-5), shown
    assert page.inner_text("[data-path='track.layers.0.E'] .readout") == f"= {float(f'{E / 1e6:.4g}'):g} MPa"
    speed = page.locator("[data-path='speed'] input")
    speed.fill("25")
    assert page.inner_text("[data-path='speed'] .readout") == "= 90 km/h"
    assert float(page.get_attribute("[data-path='track.layers.0.E'] input", "title").split(": ")[1]) == E
    for w in SHOT_WIDTHS:
        page.set_viewport_size({"width": w, "height": 900})
        _scroll_to(page, "[data-path='track.layers.0.E']")
        page.screenshot(path=str(SHOTS / f"26-form-readouts-{w}.png"))


def test_fields_the_analysis_ignores_are_folded_and_marked(page, service):
    """The schema's x-unused-by (checked in tests/solvers/test_unused_fields.py): a passage
    never reads the discrete ballast and pads, a receptance never reads the continuum layers."""
    page.goto(service.url + "/#/")
    page.wait_for_selector("[data-path='speed'] input")
    page.select_option("#preset-select", "solares-feve")
    page.click("#load-preset")
    page.wait_for_selector(ITEMS)
    state = """(p) => { const d = document.querySelector(`[data-path='${p}'] > details`);
        return {unused: d.classList.contains('unused'), open: d.open, tag: d.querySelector(':scope > summary .unused-tag').textContent}; }"""
    assert page.input_value("#f-analysis") == "passage"
    for p in ("track.ballast", "track.pad"):
        assert page.evaluate(state, p) == {"unused": True, "open": False, "tag": "not used by the passage analysis"}
    assert page.evaluate(state, "track.layers")["unused"] is False
    _scroll_to(page, "[data-path='track.ballast'] > details > summary")
    page.screenshot(path=str(SHOTS / "28-unused-passage-1280.png"))
    page.select_option("#f-analysis", "receptance")
    assert page.evaluate(state, "track.layers") == {"unused": True, "open": False, "tag": "not used by the receptance analysis"}
    assert page.evaluate(state, "track.ballast")["unused"] is False
    for w in SHOT_WIDTHS:
        page.set_viewport_size({"width": w, "height": 900})
        _scroll_to(page, "[data-path='track.layers'] > details > summary")
        page.screenshot(path=str(SHOTS / f"28-unused-receptance-{w}.png"))


def test_fields_entered_in_engineering_units_are_sent_in_si(page, service):
    """A field of Pa, N/m, m/s offers MPa/GPa, kN/m/MN/m, km/h: switching shows the same value
    in the new unit (from the exact SI value), what is typed is converted to SI for the
    service (posted scenario intercepted), bounds are checked in SI, and the choice holds for
    every field of that unit after a re-render."""
    page.goto(service.url + "/#/")
    page.wait_for_selector("[data-path='speed'] input")
    page.select_option("#preset-select", "solares-feve")
    page.click("#load-preset")
    page.wait_for_selector(ITEMS)
    sc = service.api("GET", "/presets/solares-feve").json()
    E = sc["track"]["layers"][0]["E"]
    assert page.input_value("#f-speed-unit") == "m/s"
    page.select_option("#f-speed-unit", "km/h")
    page.fill("#f-speed", "90")
    assert page.inner_text("[data-path='speed'] .readout") == "= 25 m/s"
    page.select_option("#f-track-layers-0-E-unit", "MPa")
    shown = page.input_value("#f-track-layers-0-E")
    assert float(shown) == pytest.approx(E / 1e6, rel=1e-5), shown
    page.fill("#f-track-layers-0-E", "2.5")
    assert page.inner_text("[data-path='track.layers.0.E'] .readout") == "= 2.5e6 Pa"
    page.fill("#f-track-layers-0-E", "-1")  # a bound checked in SI, the message at the field
    assert "greater than" in page.inner_text("[data-path='track.layers.0.E'] .field-error")
    page.fill("#f-track-layers-0-E", "2.5")
    # the choice holds for every Pa field, also after a re-render (another analysis)
    assert page.input_value("#f-track-layers-1-E-unit") == "MPa"
    page.select_option("#f-analysis", "time_domain")
    page.wait_for_selector("#f-track-layers-0-E-unit", state="attached")
    assert page.input_value("#f-track-layers-0-E-unit") == "MPa" and page.input_value("#f-speed-unit") == "km/h"
    assert page.input_value("#f-track-layers-0-E") == "2.5" and page.input_value("#f-speed") == "90"
    posted = []

    def grab(route):
        posted.append(route.request.post_data_json)
        route.abort()
    page.route("**/api/v1/jobs", lambda route: grab(route) if route.request.method == "POST" else route.continue_())
    page.click("#submit")
    page.wait_for_function("() => document.querySelector('#submit-message').textContent.length > 0")
    assert posted, "no job was posted"
    got = posted[0]["scenario"]
    assert got["speed"] == 25.0 and got["track"]["layers"][0]["E"] == 2500000.0, (got["speed"], got["track"]["layers"][0]["E"])
    assert got["track"]["layers"][1]["E"] == sc["track"]["layers"][1]["E"]  # untouched: exact, not rounded
    page.select_option("#f-analysis", "passage")  # the layers unfolded again for the screenshots
    for w in SHOT_WIDTHS:
        page.set_viewport_size({"width": w, "height": 900})
        _scroll_to(page, "[data-path='track.layers.0.E']")
        page.screenshot(path=str(SHOTS / f"36-form-units-{w}.png"))
