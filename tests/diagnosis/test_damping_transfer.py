"""Layer damping from the sleeper/rail transfer (solvers.diagnosis.causes.layer_damping).

World 2's tuning cases (tests/diagnosis/world2: an FE track, not the diagnosis's surrogate;
generated and cached on first use, ~15 s each), round 0 of the diagnosis (the nominal model),
no diagnosis run: the damping factor fitted on the calibration passage's transfer with the
ballast stiffness a nuisance, and the claim basis on the validation passage.

Measured (docs/diagnosis_world2.md "Layer damping on the sleeper/rail transfer"):
t-layer_damping-0 (true factor 0.329) fits 0.398 (+21 %) with a validated transfer gain of
83.7 %; t-foundation_stiffness-1 (ballast 1.90×, damping nominal) fits the stiffness 1.86 and
the damping 1.07, gain 8.4 %. The tolerance on the factor is twice the error measured (42 %).
"""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

from claim_repeat import round0  # noqa: E402
from solvers.diagnosis.causes.base import Fit  # noqa: E402
from solvers.diagnosis.causes.layer_damping import CAUSE, DAMPING_TRANSFER_GAIN_PCT, transfer_fit  # noqa: E402
from solvers.diagnosis.model import Extension  # noqa: E402
from tests.diagnosis.world2 import generate, seeds  # noqa: E402

pytestmark = pytest.mark.slow


def _round0(case_id):
    d = generate.generate_case(seeds.BY_ID[case_id])
    _, cal, val, _, _ = round0(d)
    tf = transfer_fit(cal, Extension())
    fit = Fit("layer_damping", CAUSE._ext(Extension(), tf["damping_factor"]), {"damping_factor": tf["damping_factor"]})
    return tf, CAUSE.evidence_claim(fit, cal, val, Extension(), Extension())


def test_a_low_damping_is_fitted_on_the_transfer_and_confirmed_on_the_other_passage():
    truth = seeds.draw(seeds.BY_ID["t-layer_damping-0"])["effects"]["damping_factor"]
    tf, ec = _round0("t-layer_damping-0")
    assert tf["damping_factor"] == pytest.approx(truth, rel=0.42)
    assert tf["damping_factor"] < 1 / CAUSE.effect
    assert ec["passed"] and ec["gain_pct"] >= DAMPING_TRANSFER_GAIN_PCT, ec["test"]


def test_a_stiffer_ballast_goes_to_the_stiffness_nuisance_not_to_the_damping():
    truth = seeds.draw(seeds.BY_ID["t-foundation_stiffness-1"])["effects"]["ballast_factor"]
    tf, ec = _round0("t-foundation_stiffness-1")
    assert tf["stiffness_only"] == pytest.approx(truth, rel=0.2), tf
    assert 1 / CAUSE.effect < tf["damping_factor"] < CAUSE.effect, tf
    assert not ec["passed"], ec["test"]
