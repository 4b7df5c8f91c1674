"""Diagnosis tests: hide a cause in the truth world, give the diagnosis only what a user has.

Reference: issue 6 ("Tests hide an effect in the data and require finding it"). The truth world
(truth_world.py) is a richer simulation than the diagnosis surrogate: modal rail on discrete
rail seats, nonlinear Hertz contact with loss of contact, random roughness, sensor noise.
The hidden parameters are drawn at random from plausible ranges with a fixed seed (PARAM_SEED).

Each case requires: the right cause ranked first among the claimed causes; its parameters
within the tolerance stated in TOL (why: the surrogate is linear and smears the support, so a
parameter that absorbs model-form error is biased; the tolerances are what that bias allows,
see docs/diagnosis.md); a validated gain of at least the cause's claim threshold
(MIN_GAIN_PCT); `none` for the control; the top two of two hidden causes; and, for a cause
outside the catalogue, an unexplained residual located in time rather than a wrong name; a
positive finite 1-σ for every continuous parameter of a finding, and the truth within
4σ + the surrogate's measured bias floor (COVER); no false second cause in two rounds on the
voided sleeper.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import truth_world as tw  # noqa: E402

from solvers.diagnosis import CAUSES, MIN_GAIN_PCT, NONE, DiagnosisInput, diagnose  # noqa: E402
from solvers.diagnosis.inputs import MeasuredPassage  # noqa: E402

PARAM_SEED = 2026

#: each test diagnoses a truth world of its own (30-90 s): one xdist group per test (tests/conftest.py),
#: except the two reading the shared two-round void run (xdist_group "diagnosis-void") and the
#: two reading the shared control run (xdist_group "diagnosis-control", with test_agreement.py)
XDIST_PER_TEST = True
_VOID_GROUP = pytest.mark.xdist_group("diagnosis-void")
CONTROL_GROUP = pytest.mark.xdist_group("diagnosis-control")


def draw(cause: str, rng: np.random.Generator) -> tw.Hidden:
    """Hidden parameters from plausible ranges (a site, a defect of a realistic size)."""
    if cause == "foundation_stiffness":
        f = rng.choice([rng.uniform(0.35, 0.55), rng.uniform(1.8, 2.6)])
        return tw.Hidden(ballast_factor=float(f))
    if cause == "layer_damping":
        f = rng.choice([rng.uniform(0.2, 0.3), rng.uniform(3.0, 4.0)])
        return tw.Hidden(damping_factor=float(f))
    if cause == "sensor_bandwidth":
        return tw.Hidden(sensor_fc=float(rng.uniform(120, 220)), sensor_order=int(rng.integers(2, 5)))
    if cause == "unmodelled_resonance":
        return tw.Hidden(fastening_hz=float(rng.uniform(120, 380)))
    if cause == "corrugation":
        return tw.Hidden(corrugation=(float(rng.uniform(0.05, 0.08)), float(rng.uniform(15e-6, 30e-6))))
    if cause == "speed_error":
        return tw.Hidden(speed_factor=float(1 + rng.choice([-1, 1]) * rng.uniform(0.04, 0.08)))
    if cause == "wheel_flat":
        return tw.Hidden(flat=(int(rng.integers(0, 4)), float(rng.uniform(0.04, 0.07)), float(rng.uniform(0, 2.8))))
    if cause == "rail_joint":
        return tw.Hidden(joint=(float(rng.uniform(-2.0, 2.0)), float(rng.uniform(0.8e-3, 1.5e-3)), float(rng.uniform(0.3, 0.5))))
    if cause == "hanging_sleeper":
        # a void the loaded rail closes (35 kN wheels deflect the voided seat ~0.55 mm)
        return tw.Hidden(hanging_gap=float(rng.uniform(0.15e-3, 0.45e-3)))
    return tw.Hidden()


def _truth_params(cause, h: tw.Hidden):
    return {
        "foundation_stiffness": {"ballast_stiffness_factor": h.ballast_factor},
        "layer_damping": {"damping_factor": h.damping_factor},
        "sensor_bandwidth": {"corner_frequency_hz": h.sensor_fc},
        "unmodelled_resonance": {"frequency_hz": h.fastening_hz},
        "corrugation": {"wavelength_m": h.corrugation[0] if h.corrugation else None,
                        "amplitude_m": h.corrugation[1] if h.corrugation else None},
        "speed_error": {"speed_factor": h.speed_factor},
        "wheel_flat": {"axle": h.flat[0] if h.flat else None, "length_m": h.flat[1] if h.flat else None},
        "rail_joint": {"position_m": h.joint[0] if h.joint else None, "depth_m": h.joint[1] if h.joint else None},
        "hanging_sleeper": {"gap_m": h.hanging_gap},
    }.get(cause, {})


#: Parameter tolerances: ('rel', x) relative error, ('abs', x) absolute, ('factor', x) ratio.
TOL = {
    "foundation_stiffness": {"ballast_stiffness_factor": ("rel", 0.30)},
    "layer_damping": {"damping_factor": ("factor", 2.0)},
    "sensor_bandwidth": {"corner_frequency_hz": ("rel", 0.30)},
    "unmodelled_resonance": {"frequency_hz": ("rel", 0.10)},
    "corrugation": {"wavelength_m": ("rel", 0.08), "amplitude_m": ("factor", 2.5)},
    "speed_error": {"speed_factor": ("abs", 0.015)},
    "wheel_flat": {"axle": ("abs", 0), "length_m": ("factor", 2.0)},
    "rail_joint": {"position_m": ("abs", 0.25), "depth_m": ("factor", 3.0)},
    "hanging_sleeper": {"gap_m": ("factor", 2.5)},
}


#: Integer parameters: no uncertainty.
DISCRETE = {"axle", "order", "sleeper"}

#: Coverage of the reported 1-σ (row["uncertainty"]): |estimate − truth| ≤ Z_COVER·σ + floor.
#: Z_COVER = 4: the σ is a Gauss–Newton estimate whose own scatter is ~25 % (τ from one record,
#: tests/diagnosis/test_uncertainty.py), so 4 estimated σ still cover > 3 true σ. The floor is
#: the surrogate's model-form bias measured in the truth world (benchmark seeds 0–4,
#: docs/diagnosis.md) where the time record pins a location far below it: the joint position to
#: 0.1–0.5 mm (errors up to 8 mm), the corrugation wavelength to 0.01 % (errors up to 0.1 %).
#: The spectral parameters, the speed and the joint depth are covered by 4σ alone.
Z_COVER = 4.0
COVER = {
    "foundation_stiffness": {"ballast_stiffness_factor": 0.0},
    "layer_damping": {"damping_factor": 0.0},
    "sensor_bandwidth": {"corner_frequency_hz": 0.0},
    "unmodelled_resonance": {"frequency_hz": 0.0},
    "speed_error": {"speed_factor": 0.0},
    "rail_joint": {"position_m": 8e-3, "depth_m": 0.0},
    "corrugation": {"wavelength_m": ("rel", 1e-3)},
}


def _covered(est, true, sigma, floor):
    fl = floor[1] * abs(true) if isinstance(floor, tuple) else floor
    return abs(est - true) <= Z_COVER * sigma + fl


def _within(est, true, tol):
    kind, x = tol
    if kind == "rel":
        return abs(est / true - 1) <= x
    if kind == "abs":
        return abs(est - true) <= x
    return max(est / true, true / est) <= x


def run_case(cause, hidden, seed=0, max_causes=1, speeds=(18.0, 24.0)):
    scn, passages = tw.make_passages(hidden, speeds=speeds, seed=seed)
    res = diagnose(scn, passages, options={"max_causes": max_causes})
    return res




_RUNS: dict = {}


def _void_two_rounds():
    """The hanging-sleeper case with the default two rounds (shared by two tests: one run)."""
    cause = "hanging_sleeper"
    hidden = draw(cause, np.random.default_rng([PARAM_SEED, CAUSES.index(cause)]))
    if cause not in _RUNS:
        _RUNS[cause] = run_case(cause, hidden, max_causes=2)
    return hidden, _RUNS[cause]


def control_run():
    """The control: the nominal track (no hidden cause), seed 1, both speeds, one round. Shared
    by test_control_reports_none and test_agreement.py's
    test_the_nominal_track_claims_nothing_on_agreement, which diagnose the same input with the
    same options (one diagnosis, not two: both carry CONTROL_GROUP, so they share a worker)."""
    if "none" not in _RUNS:
        _RUNS["none"] = run_case("none", tw.Hidden(), seed=1)
    return _RUNS["none"]


#: Causes the random-roughness comparison of issue 10 does not yet find in world 1 (with its
#: 10 mm survey), as measured on this code: strict, so a fix turns them red until removed.
#: foundation_stiffness: found, but the factor runs to the 0.2 bound (true 0.36); the
#: hanging sleeper: world 1 records the sleeper channel only, and the void is claimed only on
#: the load contrast of the sleeper/rail transfer (causes/hanging_sleeper.py), which needs the
#: rail channel too (before that: 21.8 % validated spectral gain against a 25 % threshold).
KNOWN_GAPS = {
    "foundation_stiffness": "issue 10: stiffness factor runs to the 0.2 bound (true 0.36) with the roughness fitted",
    "hanging_sleeper": "issue 10: world 1 has no rail channel, and the void's claim needs the sleeper/rail load contrast",
}


@pytest.mark.slow
@pytest.mark.parametrize("cause", [pytest.param(c, marks=[pytest.mark.xfail(strict=True, reason=KNOWN_GAPS[c])]
                                                 + ([_VOID_GROUP] if c == "hanging_sleeper" else []))
                                   if c in KNOWN_GAPS else c for c in CAUSES])
def test_hidden_cause_is_found(cause):
    rng = np.random.default_rng([PARAM_SEED, CAUSES.index(cause)])
    hidden = draw(cause, rng)
    # the void with the default two rounds (its round 1 is the one-round case; round 2 is
    # checked in test_void_with_two_rounds_claims_no_false_joint)
    res = _void_two_rounds()[1] if cause == "hanging_sleeper" else run_case(cause, hidden)
    info = res.info
    assert info["top_cause"] == cause, (cause, info["summary"], [(f["cause"], round(f["gain_pct"], 1)) for f in info["findings"]])
    row = info["accepted"][0]
    assert row["gain_pct"] >= MIN_GAIN_PCT[cause], row
    truth = _truth_params(cause, hidden)
    for k, tol in TOL[cause].items():
        assert _within(row["parameters"][k], truth[k], tol), (k, row["parameters"][k], truth[k], tol)
    # 1-σ uncertainties: every continuous parameter has a positive, finite statistical one;
    # the reported ones (the dashboard's "±") cover the truth (COVER)
    stat = row["uncertainty_statistical"]
    for k, v in row["parameters"].items():
        if k not in DISCRETE:
            assert k in stat and math.isfinite(stat[k]) and stat[k] > 0, (k, stat)
    assert set(row["uncertainty"]) <= set(stat) and not set(row["uncertainty"]) & DISCRETE
    # every cause reports at least one σ, except where the truth world shows the σ does not
    # cover the error (the flat's length, the void's gap: core.BIAS_DOMINATED)
    assert row["uncertainty"] or cause in ("wheel_flat", "hanging_sleeper"), row
    for k, floor in COVER.get(cause, {}).items():
        s_k = row["uncertainty"][k]
        assert _covered(row["parameters"][k], truth[k], s_k, floor), (k, row["parameters"][k], truth[k], s_k, floor)
    # the extended scenario is a valid scenario that carries the finding
    assert info["extended_scenario"]["name"] == res.scenario["name"]


@pytest.mark.slow
@CONTROL_GROUP
def test_control_reports_none():
    res = control_run()
    assert res.info["causes"] == [NONE], res.info["summary"]
    assert res.info["top_cause"] == NONE
    assert not res.info["accepted"]
    assert not res.info["unexplained_residual"]["unexplained"], res.info["unexplained_residual"]


@pytest.mark.slow
def test_two_causes_at_once():
    """A wheel flat on a track with a stiffer foundation: both found, flat first or second."""
    hidden = tw.Hidden(flat=(2, 0.06, 1.1), ballast_factor=2.2)
    res = run_case("two", hidden, seed=2, max_causes=2)
    assert set(res.info["causes"]) == {"wheel_flat", "foundation_stiffness"}, res.info["summary"]


@pytest.mark.slow
@_VOID_GROUP
@pytest.mark.xfail(strict=True, reason=KNOWN_GAPS["hanging_sleeper"])
def test_void_with_two_rounds_claims_no_false_joint():
    """The hanging-sleeper case with the default two rounds: the void only, no second name.

    Before the joint's impulse test (core.JOINT_AXLE_SHARE) round 2 claimed a long shallow
    rail_joint (−0.59 m, 0.76 mm, half-length 0.83 m) standing in for what the void model
    misses; the extended model's residual has impulses of only 2 of 4 axles at any one track
    position, which is not a joint's signature (every wheel hits a joint).
    """
    cause = "hanging_sleeper"
    _, res = _void_two_rounds()
    assert res.info["causes"] == [cause], res.info["summary"]
    joint2 = next(r for r in res.info["rounds"][1] if r["cause"] == "rail_joint")
    assert not joint2["claimed"] and not joint2["effect_significant"], joint2["effect_test"]


@pytest.mark.slow
def test_out_of_catalogue_reports_unexplained_residual():
    """A loose component rattling at random times: no catalogue name, the verdict
    "unexplained" (issue 10), the events located in time."""
    scn, passages = tw.make_passages(tw.Hidden(rattle=True), seed=4)
    res = diagnose(scn, passages, options={"max_causes": 1})
    assert res.info["causes"] == ["unexplained"], res.info["summary"]
    assert res.info["verdict"] == "unexplained" and res.info["verdict_reasons"], res.info
    assert res.info["headline"].startswith("Unexplained")
    un = res.info["unexplained_residual"]
    # the rattles are events the model has no energy for, with their times and sizes
    assert un["unexplained"] and un["n_events"] >= 1, un
    big = max(e["excess_db"] for d in un["per_data_set"] for e in d["events"])
    assert big > 10.0, un        # rattle bursts stand > 10 dB above the expected power


@pytest.mark.slow  # > 10 s: full suite only (make test)
def test_input_errors_name_the_field():
    scn, passages = tw.make_passages(tw.Hidden(), seed=5, speeds=(18.0,))
    p = passages[0]
    bad = dict(p, records=[p["records"][0].model_copy(update={"channel": "nope"})])
    with pytest.raises(ValueError, match="channel 'nope'"):
        DiagnosisInput(nominal=scn, passages=[MeasuredPassage.model_validate(bad)])
    with pytest.raises(ValueError, match="reported_speed"):
        MeasuredPassage.model_validate(dict(p, reported_speed=-1.0))


@pytest.mark.slow
def test_registry_split_merge_single_passage():
    """Kind 'diagnose' through solvers.run (split into candidate parts, merged); one passage,
    so the record is split in time. A wrong reported speed (+7 %) must be found."""
    from solvers.config import DiagnoseAnalysis
    from solvers.run import run, split

    scn, passages = tw.make_passages(tw.Hidden(speed_factor=1.07), seed=6, speeds=(20.0,))
    p = passages[0]
    pj = {"records": [r.model_dump(mode="json") for r in p["records"]],
          "reported_speed": p["reported_speed"], "first_axle_time": p["first_axle_time"],
          "rail_profile": p["rail_profile"].model_dump(mode="json"),
          "options": {"max_causes": 1}}
    s = scn.model_copy(update={"analysis": DiagnoseAnalysis(passages=[pj])})
    parts = split(s)
    assert len(parts) == len(CAUSES)
    res = run(s)
    assert res.kind == "diagnose"
    assert "single passage" in res.info["split"]
    assert res.info["top_cause"] == "speed_error", res.info["summary"]
    # the speed comes from the axles' passage pattern in the power envelope (issue 10: the
    # waveform is unknown without a survey), refined on the waveform where the model predicts
    # it; the envelope alone measured 1.0526 here (error 0.017) and 1.119 for 1.10 (0.019):
    # the tolerance is about twice that error
    assert abs(res.info["accepted"][0]["parameters"]["speed_factor"] - 1.07) < 0.035
    # the measured record, cut to the passage (detector time ± 0.75 s): a contiguous part of it
    meas = res.arrays["passage0.measured"]
    rec = np.asarray(p["records"][0].data, float)
    assert 0 < meas.size <= rec.size
    i = int(np.argmin(np.abs(rec - meas[0])))
    assert np.allclose(rec[i:i + meas.size], meas) or any(
        np.allclose(rec[j:j + meas.size], meas) for j in np.flatnonzero(rec == meas[0]) if j + meas.size <= rec.size)


@pytest.mark.slow
def test_a_candidate_whose_fit_fails_is_reported_and_the_rest_goes_on(monkeypatch):
    """Issue 10: a numerical failure of one candidate's fit is a finding ('failed', with the
    reason), not an exit; the other candidates are still fitted and ranked."""
    from solvers.diagnosis import core
    real = core.fit_cause

    def broken(cause, *a, **k):
        if cause == "corrugation":
            raise ValueError("`x0` is infeasible")
        return real(cause, *a, **k)

    monkeypatch.setattr(core, "fit_cause", broken)
    scn, passages = tw.make_passages(tw.Hidden(), seed=5, speeds=(18.0, 24.0))
    res = diagnose(scn, passages, options={"max_causes": 1, "causes": ["corrugation", "speed_error"]})
    rows = {r["cause"]: r for r in res.info["findings"]}
    assert rows["corrugation"]["failed"] and "infeasible" in rows["corrugation"]["failure"]
    assert rows["corrugation"]["claimed"] is False and rows["corrugation"]["gain_pct"] is None
    assert not rows["speed_error"].get("failed") and rows["speed_error"]["gain_pct"] is not None
    assert res.info["verdict"] in ("none", "explained", "unexplained")
    # the typed report (issue 10 item 5): the failed row is a Finding too, and the report
    # survives the manifest's JSON; info holds the same keys (deprecated copy, docs/ci.md)
    from solvers.diagnosis_report import DiagnosisReport
    from solvers.results import Result
    d = res.diagnosis
    assert isinstance(d, DiagnosisReport) and d.verdict == res.info["verdict"]
    typed = {f.cause: f for f in d.findings}
    assert typed["corrugation"].failed and typed["corrugation"].gain_pct is None and typed["corrugation"].parameters == {}
    se = typed["speed_error"]
    assert se.metric == "envelope" and se.gain_pct == rows["speed_error"]["gain_pct"]
    assert se.misfit("validation", "envelope", "before") == rows["speed_error"]["validation_envelope_before"]
    assert {p.name: p.unit for p in se.parameter_table} == {"speed_factor": "-", "true_speed_m_s": "m/s"}
    assert Result.model_validate_json(res.model_dump_json()).diagnosis == d
    assert set(res.info) >= set(DiagnosisReport.model_fields)


@pytest.mark.slow  # a world-1 diagnosis (8 s quiet)
def test_an_uncertainty_that_cannot_be_computed_leaves_the_claim_standing(monkeypatch):
    """Held-out h-speed_error-3 (world 2, no wheel detector): the speed error was fitted right
    (factor 0.8818 against 0.8828, gain 62 %) and claimed, then its uncertainty failed (the
    envelope misfit with a fitted lag changes length with the speed) and the whole candidate
    was reported as failed. The claim must stand, with the reason in its uncertainty note."""
    from solvers.diagnosis import core

    def no_jacobian(*a, **k):
        raise ValueError("the envelope misfit vector changes length with the parameters")

    monkeypatch.setattr(core, "parameter_uncertainty", no_jacobian)
    hidden = tw.Hidden(speed_factor=0.93)
    scn, passages = tw.make_passages(hidden, seed=5, speeds=(18.0, 24.0))
    res = diagnose(scn, passages, options={"max_causes": 1, "causes": ["speed_error"]})
    row = {r["cause"]: r for r in res.info["findings"]}["speed_error"]
    assert not row.get("failed") and row["claimed"], row
    assert row["uncertainty"] == {} and "changes length" in row["uncertainty_note"]
    assert res.info["causes"] == ["speed_error"]
