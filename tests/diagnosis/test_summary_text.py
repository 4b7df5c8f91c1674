"""The diagnosis summary says why its best unclaimed candidate was not claimed (helper i13f saw
z-none-0's summary read "validated gain 6.4 % < 5 %": the gain reached its threshold, another test
refused the claim, and the text said the opposite)."""
from solvers.diagnosis.api import _summary


def _rep(**row):
    base = {"cause": "speed_error", "gain_pct": 6.4, "min_gain_pct": 5.0, "effect_significant": True,
            "effect_test": "", "at_search_bound": [], "bound_test": ""}
    base.update(row)
    return {"rounds": [[base]]}


def test_a_gain_short_of_its_threshold_is_said_short():
    s = _summary([], _rep(gain_pct=3.2))
    assert "validated gain 3.2 % < 5 %" in s


def test_a_gain_at_its_threshold_refused_by_the_effect_test_says_so():
    s = _summary([], _rep(effect_significant=False, effect_test="no line at the fitted wavelength"))
    assert "< 5 %" not in s
    assert "reaches its 5 % threshold" in s and "effect test failed: no line at the fitted wavelength" in s


def test_a_gain_at_its_threshold_refused_at_a_search_bound_says_so():
    s = _summary([], _rep(at_search_bound=["speed_factor"], bound_test="speed_factor at its bound 1.2"))
    assert "speed_factor at its bound 1.2" in s and "< 5 %" not in s


def test_a_gain_refused_on_the_other_view_says_so():
    s = _summary([], _rep())
    assert "other view" in s and "< 5 %" not in s
