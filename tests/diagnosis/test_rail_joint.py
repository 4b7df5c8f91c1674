"""The rail-joint cause on jointed track (issue 10 item 1): a series of dips, one per rail length.

Fast, no diagnosis run: the evidence (``joint_series``) finds the spacing from impulse times
built the way a jointed track makes them (every axle strikes every joint, at
t = t_first + d_k/v + (x_j − x_sensor)/v) with a joint the sensor did not feel at all, one
impact missed and one spurious impulse; a single joint's ghosts (its impacts mapped through
another axle's offset, which for a car's bogie centres fall 12–30 m away) make no series; the
claim counts the axles seen at any joint of the series. The forward model's series is checked
against the sum of its single dips in tests/diagnosis/test_model.py.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from solvers.diagnosis.causes.base import Fit
from solvers.diagnosis.causes.rail_joint import CAUSE, JOINT_AXLE_SHARE, JOINT_TOL_M
from solvers.diagnosis.model import Extension

#: two four-axle cars: 2.5 m wheelbase, bogie centres 17.5 m apart, 24.5 m from car to car
AXLES = (0.0, 2.5, 17.5, 20.0, 24.5, 27.0, 42.0, 44.5)
V, T_FIRST, X_SENSOR = 22.0, 1.0, 0.0
X0, L = -3.1, 16.8                       # joints at -19.9, -3.1, 13.7 (30.5: beyond the reach)


def _obs(hits, spurious=(), scale=1.0):
    """Observations with impulses at every (axle, joint) of ``hits`` plus ``spurious`` times;
    the train that made them has axle offsets ``scale`` × the ones the diagnosis is told."""
    ti = [T_FIRST + scale * AXLES[k] / V + (x - X_SENSOR) / V for x, ks in hits for k in ks]
    ti = np.sort(np.array(ti + list(spurious)))
    return SimpleNamespace(ti=ti, pa=SimpleNamespace(sensor_x=X_SENSOR), p=SimpleNamespace(axles=AXLES),
                           v=V, cal=SimpleNamespace(t_first=T_FIRST))


ALL = range(len(AXLES))


@pytest.mark.parametrize("missed", [X0 - L, X0])
def test_the_spacing_is_found_with_a_joint_missed_and_a_spurious_impulse(missed):
    """Three joints within reach; the sensor feels two of them (an outer one or the middle one
    gives no impulse at all), one axle's impact at one joint is missed, one impulse is spurious."""
    joints = [X0 - L, X0, X0 + L]
    seen = [x for x in joints if x != missed]
    hits = [(seen[0], ALL), (seen[1], [k for k in ALL if k != 5])]
    ev = CAUSE.evidence(_obs(hits, spurious=[T_FIRST + 0.613]))
    assert ev["series"], ev
    assert abs(ev["spacing_m"] - L) < 0.03, ev["spacing_m"]
    assert 0 < ev["spacing_sigma_m"] < JOINT_TOL_M
    pos = ev["series_positions_m"]
    assert len(pos) == 2 and all(abs(a - b) < 0.03 for a, b in zip(pos, seen)), pos
    assert sorted(ev["axles_per_joint"]) == [7, 8]
    assert ev["series_share"] == 1.0
    if missed != X0:
        # consecutive joints: each axle's two impacts are L/v apart (the impulses' period)
        assert abs(ev["period_s"] - L / V) < 0.003 and abs(ev["spacing_from_period_m"] - L) < 0.05, ev


def test_a_single_joint_makes_no_series():
    """One joint, every axle: its impacts mapped through the other axles' offsets line up at
    the bogie-centre distances (15–20 m, inside 12–30 m), but they are the same impulses."""
    ev = CAUSE.evidence(_obs([(X0, ALL)], spurious=[T_FIRST + 0.613]))
    assert not ev["series"], ev
    assert ev["score"] == 1.0 and abs(ev["best_position_m"] - X0) < JOINT_TOL_M   # the first grid point of the plateau


def test_the_claim_counts_the_axles_seen_at_any_joint_of_the_series():
    """Five of eight axles at each of two joints (62 %, below the one-position share) but every
    axle at one of them: a series claim; the same evidence with a single-dip fit is none."""
    ev = CAUSE.evidence(_obs([(X0, range(0, 5)), (X0 + L, range(3, 8))]))
    assert ev["series"] and ev["score"] < JOINT_AXLE_SHARE <= ev["series_share"], ev
    series = Fit("rail_joint", Extension(joints=((X0, 1e-3, 0.4, ev["spacing_m"]),)),
                 {"position_m": X0, "depth_m": 1e-3, "half_length_m": 0.4, "spacing_m": ev["spacing_m"]})
    single = Fit("rail_joint", Extension(joints=((X0, 1e-3, 0.4),)),
                 {"position_m": X0, "depth_m": 1e-3, "half_length_m": 0.4})
    ok, why = CAUSE.significant(series, None, {"rail_joint": ev})
    assert ok and "series" in why, why
    assert not CAUSE.significant(single, None, {"rail_joint": ev})[0]


def test_the_extended_scenario_carries_the_series():
    from pathlib import Path

    from solvers.config import Scenario
    from solvers.diagnosis import core
    root = Path(__file__).resolve().parents[2]
    nominal = Scenario.model_validate_json((root / "examples" / "diagnosis" / "nominal.json").read_text())
    P = {"position_m": X0, "depth_m": 1e-3, "half_length_m": 0.4, "spacing_m": L}
    ext = core.extended_scenario(nominal, [{"cause": "rail_joint", "parameters": P}])
    x = np.array([j.position for j in ext.defects.rail_joints])
    assert x.size >= 3 and np.allclose(np.diff(x), L) and np.any(np.isclose(x, X0))
    assert "jointed track" in ext.description


def test_the_axle_offsets_of_the_real_train_may_differ():
    """A fleet's cars are 1–2 % longer than the nominal car (world 2): the last axle of the
    44.5 m train strikes 0.7 m from where its nominal offset puts it, far beyond the matching
    tolerance; the evidence finds the offsets' scale and every axle at both joints."""
    ev = CAUSE.evidence(_obs([(X0, ALL), (X0 + L, ALL)], scale=1.016))
    # resolution: the matched positions may spread over 2 tolerances along the train
    assert abs(ev["axle_scale"] - 1.016) <= 2 * JOINT_TOL_M / AXLES[-1], ev["axle_scale"]
    assert ev["score"] == 1.0 and ev["series"] and ev["axles_per_joint"] == [8, 8], ev
    assert abs(ev["spacing_m"] - L) < 0.03


@pytest.mark.parametrize("seed", range(6))
def test_chance_coincidences_of_many_impulses_make_no_series(seed):
    """One joint felt by six axles and twelve impulses at random times over the passage (what
    the axles passing the sensor make at 5-6 m/s on world 2, where the model underrates them):
    mapped through eight axle offsets, the left-over impulses line up by chance, two axles at a
    time, somewhere among the spacings and joints searched (before the chance count, these
    six seeds made a series each); the series needs as many axles per joint as chance does
    not reach (``series_min_axles``), so none is reported, while the joint is."""
    rng = np.random.default_rng(seed)
    t_end = T_FIRST + AXLES[-1] / V
    spurious = rng.uniform(T_FIRST - 0.2, t_end + 0.2, 12)
    ev = CAUSE.evidence(_obs([(X0, range(0, 6))], spurious=list(spurious)))
    assert not ev["series"], ev
    assert ev["axles_with_impulse_there"] >= 6 and abs(ev["best_position_m"] - X0) < JOINT_TOL_M, ev
