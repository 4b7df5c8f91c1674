"""`trackvib validate`: every verification case passes (or is a documented known discrepancy).

Each case names its reference, metric and the reason for its tolerance (solvers/validation);
one test per case runs them all, so a physics regression anywhere fails the suite.
"""
import json
import re
from pathlib import Path

import pytest

from backend.cli import main
from solvers.validation import all_cases
from solvers.validation.registry import Case, CaseOutcome, run_case

ISSUE_CASES = {  # the ids the issues name
    "hertz-circular", "quarter-car-frf", "halfspace-consistency", "moving-line-load-halfspace",
    "winkler-beam", "static-layer-stack", "calibration-recovery", "solares-published",
    "sleeper-resonance-105hz", "stiff-pads-shift", "pinned-pinned", "moving-vs-impact",
    "winkler-moving-load", "dt-convergence", "wheel-flat-impact",
    # issue 11: Newmark-β, Baumgarte, the TRADYS rig (paper 004)
    "baumgarte-drift-sdof", "rig-sdof-force", "newmark-energy", "newmark-second-order",
    "rig-amplification-receptance", "rig-force-peak-50-60hz", "load-sensor-shortfall", "rig-quasi-static",
    # issue 12: turnouts (paper 001)
    "turnout-impact-ivp", "turnout-impact-ballistic", "turnout-impact-rest", "turnout-impact-zero-gap",
    "modes-winkler-beam", "modes-sleeper-bounce", "strike-hertz-rigid", "turnout-passage-vs-impact",
    "modes-trend-paper001-delijn", "modes-trend-paper001-ratp", "levels-paper001-ratp", "levels-paper001-delijn",
    # issue 13: the weakly coupled vehicle (paper 003)
    "klingel-free-wheelset", "wickens-wheelset-critical-speed", "polach-kalker-limit", "curving-offset-wheelset",
    "curving-offset-rigid-bogie", "curving-time-vs-quasi-static", "seville-hunting-1.7hz",
    "seville-hunting-time-domain", "kinematic-rigid-bogie",
    # issue 14: independent references
    "rolland-receptance", "layered-damped-propagator", "simply-supported-moving-load",
}


CASES = all_cases()


#: case modules whose cases share a cached computation (functools.lru_cache: the Solares passage,
#: the rig run): their cases stay on one xdist worker so it is computed once
_SHARED_CACHE = {"solvers.validation.cases_passage", "solvers.validation.cases_rig"}


#: cases too long for the edit-test loop (``make test-fast``; ``make test`` runs them): CPU seconds of
#: the case in a warm test-fast run (docs/testing.md, "Suite cost"): calibration-recovery 8.1 (up to 40
#: passages in its fit), the largest of the fast tier's tests; the next case, rolland-receptance, 4.7
SLOW_CASES = {"calibration-recovery"}


def _param(c: Case):
    mod = c.func.__module__
    group = mod if mod in _SHARED_CACHE else f"case:{c.id}"   # any other case: on any worker
    marks = [pytest.mark.xdist_group(group)] + ([pytest.mark.slow] if c.id in SLOW_CASES else [])
    return pytest.param(c.id, id=c.id, marks=marks)


def test_every_issue_case_is_registered():
    assert ISSUE_CASES <= set(CASES)
    assert SLOW_CASES <= set(CASES)   # a renamed case would silently return to the fast tier
    assert set(DETAILS) <= set(CASES) and set(RESULTS) <= set(CASES)


REFERENCES = (Path(__file__).resolve().parents[2] / "docs" / "references.md").read_text(encoding="utf-8").splitlines()
_YEAR = re.compile(r"\b(18[5-9]\d|19\d\d|20[0-2]\d)\b")
_NAME = re.compile(r"\b([A-Z][a-zà-ÿ'’\-]{2,})")


def uncatalogued(source: str) -> list[str]:
    """The works a case source cites that docs/references.md does not list.

    A cited work is a year preceded (within 90 characters, same clause) by a capitalised name,
    e.g. 'Johnson, Contact Mechanics (1985)' or 'Jenkins et al. 1974': listed when a line of
    references.md holds the year and one of those names. 'paper 00N' must have its section."""
    out = []
    for m in _YEAR.finditer(source):
        names = _NAME.findall(source[max(0, m.start() - 90):m.start()].split(";")[-1])
        lines = [line for line in REFERENCES if m.group(1) in line]
        if names and not any(n in line for n in names for line in lines):
            out.append(f"{' '.join(names[-2:])} {m.group(1)}")
    out += [f"paper {p}" for p in re.findall(r"paper (00\d)", source)
            if not any(line.startswith(f"### paper {p}") for line in REFERENCES)]
    return out


def test_the_slow_cases_are_out_of_the_fast_tier():
    marks = {c: {m.name for m in _param(CASES[c]).marks} for c in ("calibration-recovery", "rolland-receptance")}
    assert marks == {"calibration-recovery": {"xdist_group", "slow"}, "rolland-receptance": {"xdist_group"}}, marks


def test_every_case_cites_a_listed_reference_and_quantifies_its_tolerance():
    """A clone stands alone: every work a case cites is in docs/references.md; and a tolerance
    reason says how large (a number) or why exact, not just that it is fine."""
    bad = []
    for c in CASES.values():
        if not (c.source and c.metric):
            bad.append(f"{c.id}: no source or metric")
        if missing := uncatalogued(c.source):
            bad.append(f"{c.id}: cites {missing}, not in docs/references.md")
        if not re.search(r"\d|exact", c.tolerance_reason):
            bad.append(f"{c.id}: the tolerance reason states no magnitude: {c.tolerance_reason!r}")
        if c.known_discrepancy is not None and not re.search(r"\d", c.known_discrepancy):
            bad.append(f"{c.id}: the known discrepancy does not say how large it is")
    assert not bad, "\n".join(bad)


def test_the_reference_check_catches_an_uncatalogued_work():
    assert uncatalogued("Johnson, Contact Mechanics (1985) eq 4.22; paper 000 eq 10") == []
    assert uncatalogued("Smith & Jones (1999), J. Foo 3") == ["Smith Jones 1999"]
    assert uncatalogued("paper 007 table 1") == ["paper 007"]


#: what some cases' details must show beyond their metric (checked on the same run, not a second one)
DETAILS = {
    # the passage flies as far as eqs 3-6 say, not only as fast (tests/solvers/test_turnout.py ran the case again for this)
    "turnout-passage-vs-impact": lambda d: d["landing x passage [m]"] == pytest.approx(d["landing x impact model [m]"], rel=0.03),
}

#: what some cases' results must show beyond passing (same run)
RESULTS = {
    # the control of the mutation tests of tests/solvers/test_ground.py (each mutation must fail
    # this case by > 1e-2): unmutated it passes by far. Was a second run of the case there
    # (test_the_independent_layered_case_passes_unmutated, 3.7 CPU-s of the fast tier, issue 17)
    "layered-damped-propagator": lambda r: r["status"] == "pass" and r["error"] < 1e-8,
}


@pytest.mark.parametrize("case_id", [_param(c) for c in CASES.values()])
def test_case_passes(case_id):
    """Each registered case on its own (one test per case: a failure names it, and the cases run
    in parallel under xdist); a known discrepancy must carry its explanation."""
    r = run_case(CASES[case_id])
    assert r["ok"], (r["id"], r["status"], r.get("exception"), r["error"], r["tolerance"])
    if case_id in DETAILS:
        assert DETAILS[case_id](r["details"]), (case_id, r["details"])
    if case_id in RESULTS:
        assert RESULTS[case_id](r), r
    if r["status"] == "known-discrepancy":   # it failed its tolerance: the explanation must say by how much
        assert r["known_discrepancy"] and re.search(r"\d", r["known_discrepancy"]), r["id"]


def test_validate_cli_json(capsys):
    assert main(["validate", "--json", "hertz-circular", "winkler-beam"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [r["id"] for r in data] == ["hertz-circular", "winkler-beam"]
    assert all(r["status"] == "pass" for r in data)


def test_validate_unknown_case(capsys):
    assert main(["validate", "no-such-case"]) == 2
    assert "unknown verification case" in capsys.readouterr().err


def test_a_wrong_value_fails_and_an_unexpected_pass_is_flagged():
    wrong = Case("t", "t", "s", "m", "reason", lambda: CaseOutcome(1.1, 1.0, 0.1, 0.01))
    assert run_case(wrong)["status"] == "FAIL" and not run_case(wrong)["ok"]
    healed = Case("t", "t", "s", "m", "reason", lambda: CaseOutcome(1.0, 1.0, 0.0, 0.01), "was off")
    assert run_case(healed)["status"] == "unexpected-pass" and not run_case(healed)["ok"]
    crash = Case("t", "t", "s", "m", "reason", lambda: 1 / 0)
    r = run_case(crash)
    assert r["status"] == "FAIL" and "ZeroDivisionError" in r["exception"]
