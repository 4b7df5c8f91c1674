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


# --------------------------------------------------------------------------- two passages
def _fit(X, L=None):
    P = {"position_m": X, "depth_m": 1e-3, "half_length_m": 0.4}
    if L:
        P["spacing_m"] = L
    return Fit("rail_joint", Extension(joints=((X, 1e-3, 0.4) if not L else (X, 1e-3, 0.4, L),)), P)


def test_two_passages_that_place_different_joints_of_one_series_agree():
    """Each fit places the joint of its series nearest the sensor; which one that is depends on
    what each passage's impulses showed. Two fits one rail length apart (the old test compared
    the raw positions: 16.8 m apart, no agreement) are the same series; half a rail length
    apart they are not."""
    ok, why = CAUSE.agree(_fit(X0, L), _fit(X0 + L + 0.05, L + 0.04))
    assert ok and "rail lengths" in why, why
    assert not CAUSE.agree(_fit(X0, L), _fit(X0 + 0.5 * L, L))[0]
    assert not CAUSE.agree(_fit(X0, L), _fit(X0 + L, L + 0.5))[0]          # other spacing
    assert not CAUSE.agree(_fit(X0), _fit(X0 + 0.3))[0]                   # two single dips


FS = 4000.0


def _passage(v, t_first, hits_db, n=None, seed=0):
    """A passage's context and its impulse detector's output (times, excess, envelope,
    threshold): 0 dB of excess ±1.5 dB of scatter everywhere, ``hits_db`` = [(time, dB)]."""
    from solvers.diagnosis.context import IMPULSE_DB
    n = n or int((t_first + (AXLES[-1] + 40.0) / v + 1.0) * FS)
    rng = np.random.default_rng(seed)
    db = rng.uniform(-1.5, 1.5, n)
    for t, a in hits_db:
        i = int(round(t * FS))
        db[max(i - 8, 0):i + 8] = a
    thr = np.ones(n)
    env = 10 ** ((db - IMPULSE_DB) / 20)
    ti = np.array([t for t, a in hits_db if a >= IMPULSE_DB])
    rec = SimpleNamespace(fw=SimpleNamespace(pa=SimpleNamespace(sensor_x=X_SENSOR, t0=0.0, n=n),
                                             p=SimpleNamespace(axles=AXLES)), fs=FS, cache={})
    ctx = SimpleNamespace(recs=[rec], speed=v, t_first=t_first)
    return ctx, (ti, np.full(ti.size, 10.0), env, thr)


def _impacts(x, v, t_first, axles=ALL):
    return [t_first + (AXLES[k] + x - X_SENSOR) / v for k in axles]


@pytest.fixture
def two_passages(monkeypatch):
    """Install two synthetic passages as what ``impulses`` returns for their contexts."""
    import solvers.diagnosis.causes.rail_joint as rj
    out = {}

    def fake(ctx, ext):
        return out[id(ctx)]

    monkeypatch.setattr(rj, "impulses", fake, raising=False)   # the old module had none

    def make(a, b):
        (ca, ia), (cb, ib) = a, b
        out[id(ca)], out[id(cb)] = ia, ib
        return ca, cb
    return make


def test_the_second_passage_confirms_the_joint_on_its_own_axle_times(two_passages):
    """A joint 4.1 m from the sensor: the first passage (22 m/s) has 8 dB impulses from every
    axle there; the second (27 m/s, another first-axle time) only 5–6 dB of excess at the times
    its axles reach 4.1 m (+ 0.15 m of lag): below the 8 dB impulse search, above the timing
    test's COMB_DB. The claim needs no waveform gain (the old rail joint had no such basis:
    ``evidence_claim`` was None)."""
    Xj = 4.1
    a = _passage(V, T_FIRST, [(t, 12.0) for t in _impacts(Xj, V, T_FIRST)])
    b = _passage(27.0, 0.8, [(t, 5.0 + 0.2 * i) for i, t in enumerate(_impacts(Xj + 0.15, 27.0, 0.8))], seed=1)
    cal, val = two_passages(a, b)
    ec = CAUSE.evidence_claim(_fit(Xj), cal, val, Extension(), Extension())
    assert ec is not None and ec["passed"], ec
    # the excess lasts 4 ms (±0.05 m at 27 m/s) and each axle's window is ±COMB_WIN_S
    from solvers.diagnosis.causes.rail_joint import COMB_WIN_S
    assert ec["best"]["axles"] == len(AXLES) and abs(ec["best"]["second_m"] - (Xj + 0.15)) <= 27.0 * COMB_WIN_S + 0.06, ec
    # a fit that went to another position (a wheelbase away) is not the joint the timing found
    ec = CAUSE.evidence_claim(_fit(Xj - 2.5), cal, val, Extension(), Extension())
    assert not ec["passed"] and "not the one the timing" in ec["test"], ec


def test_impacts_that_do_not_repeat_on_the_second_passage_are_not_a_joint(two_passages):
    """The same first passage; the second has its excess at a wheel flat's times (one axle,
    every revolution, 2πR = 2.83 m) and on two axles at the position: no claim. A first-passage
    position in the sensor zone (the axles' own passage over the sensor) is not tested."""
    Xj = 4.1
    a = _passage(V, T_FIRST, [(t, 12.0) for t in _impacts(Xj, V, T_FIRST)])
    flat = [0.8 + (AXLES[3] + Xj - 20 + 2.83 * m) / 27.0 for m in range(20)]
    two = _impacts(Xj, 27.0, 0.8, axles=(1, 6))
    b = _passage(27.0, 0.8, [(t, 9.0) for t in flat + two], seed=2)
    cal, val = two_passages(a, b)
    ec = CAUSE.evidence_claim(_fit(Xj), cal, val, Extension(), Extension())
    assert not ec["passed"] and ec["best"]["axles"] < ec["need"], ec
    a0 = _passage(V, T_FIRST, [(t, 12.0) for t in _impacts(1.2, V, T_FIRST)])
    b0 = _passage(27.0, 0.8, [(t, 9.0) for t in _impacts(1.2, 27.0, 0.8)], seed=3)
    cal, val = two_passages(a0, b0)
    ec = CAUSE.evidence_claim(_fit(1.2), cal, val, Extension(), Extension())
    assert not ec["passed"] and ec["tested_m"] == [] and "sensor zone" in ec["test"], ec


def test_a_joint_below_the_impulse_detection_is_found_by_its_axle_locked_excess(two_passages):
    """A joint 2.6 m from the sensor whose impacts stay below the 8 dB impulse search on both
    passages (5–6 dB at every axle's time; world 2's y-rail_joint-0 and w-rail_joint-0: 6–7 of
    8 axles at the joint on both passages, none of them an impulse): the first passage's
    axle-locked search finds the position, the effect test passes on it, the second passage
    confirms it on its own axle times. The old evidence saw no impulse: no effect, no claim."""
    Xj = 2.6
    a = _passage(V, T_FIRST, [(t, 5.5) for t in _impacts(Xj, V, T_FIRST)], seed=4)
    b = _passage(27.0, 0.8, [(t, 5.0) for t in _impacts(Xj + 0.1, 27.0, 0.8)], seed=5)
    cal, val = two_passages(a, b)
    rec = cal.recs[0]
    ev = CAUSE.evidence(SimpleNamespace(ti=np.array([]), pa=rec.fw.pa, p=rec.fw.p, v=cal.speed, cal=cal, ext=Extension()))
    assert ev["n_impulses"] == 0 and ev["comb_axles"][0] == len(AXLES), ev
    assert abs(ev["comb_positions_m"][0] - Xj) <= V * 0.004 + 0.06, ev
    ok, why = CAUSE.significant(_fit(Xj), None, {"rail_joint": ev})
    assert ok and "axle-locked" in why, why
    ec = CAUSE.evidence_claim(_fit(Xj), cal, val, Extension(), Extension())
    assert ec["passed"], ec


def _run(x_from, x_to, v, t_first, db, axles=ALL, step=0.05):
    """Excess ``db`` at the times the axles pass every position x_from … x_to (a run)."""
    return [(t, db) for x in np.arange(x_from, x_to + 1e-9, step) for t in _impacts(float(x), v, t_first, axles)]


def test_the_zones_shoulder_beyond_the_fixed_zone_is_not_a_joint(two_passages):
    """The axles' own passage over the sensor leaves an axle-locked excess on every passage that
    is one run from the sensor outwards; at 20–30 m/s its shoulder reached +1.9 m
    (z-foundation_stiffness-1) and −2.3 m (y-layer_damping-1), both passages, where the fixed
    ±1.8 m zone let the timing basis confirm a false joint at its edge (both cases end to end or
    at round 0). Here the run reaches +0.8 … +2.2 m on both passages (z-foundation_stiffness-1:
    +0.6 … +1.9 m): not a joint (the old test passed at +1.85 … +2.2 m). A joint whose excess is
    a run of its own beyond it (+3.6 m) is still confirmed."""
    a = _passage(V, T_FIRST, _run(0.8, 2.2, V, T_FIRST, 6.0), seed=6)
    b = _passage(27.0, 0.8, _run(0.8, 2.2, 27.0, 0.8, 6.0), seed=7)
    cal, val = two_passages(a, b)
    ec = CAUSE.evidence_claim(_fit(2.0), cal, val, Extension(), Extension())
    assert not ec["passed"], ec
    assert ec["zone_m"][1] >= 2.2 and "sensor zone" in ec["test"], ec
    # the same zone with a joint at +3.6 m (every axle, 6 dB, both passages)
    a = _passage(V, T_FIRST, _run(0.8, 2.2, V, T_FIRST, 6.0) + [(t, 6.0) for t in _impacts(3.6, V, T_FIRST)], seed=8)
    b = _passage(27.0, 0.8, _run(0.8, 2.2, 27.0, 0.8, 6.0) + [(t, 6.0) for t in _impacts(3.65, 27.0, 0.8)], seed=9)
    cal, val = two_passages(a, b)
    ec = CAUSE.evidence_claim(_fit(3.6), cal, val, Extension(), Extension())
    from solvers.diagnosis.causes.rail_joint import COMB_POS_TOL_M
    assert ec["passed"] and abs(ec["best"]["first_m"] - 3.6) <= COMB_POS_TOL_M, ec


def test_a_joint_must_be_confirmed_in_both_passage_orders(two_passages):
    """The first passage's joint at +4.1 m reaches 6 of 8 axles on the second passage, but
    the second passage's own axle-locked excess places its joints at −3, −4 and −5 m (every
    axle) where the first passage has nothing: the excess is not a joint's, which every axle of
    both passages strikes (x-unmodelled_resonance-0 and y-unmodelled_resonance-2 passed in one
    order only; the old basis claimed on one order)."""
    Xj = 4.1
    a = _passage(V, T_FIRST, [(t, 12.0) for t in _impacts(Xj, V, T_FIRST)], seed=10)
    other = [(t, 7.0) for x in (-3.0, -4.0, -5.0) for t in _impacts(x, 27.0, 0.8)]
    b = _passage(27.0, 0.8, [(t, 5.0) for t in _impacts(Xj, 27.0, 0.8, axles=range(6))] + other, seed=11)
    cal, val = two_passages(a, b)
    ec = CAUSE.evidence_claim(_fit(Xj), cal, val, Extension(), Extension())
    assert ec["best"]["axles"] == 6 and not ec["passed"] and "other order" in ec["test"], ec
    assert not ec["reverse"]["passed"], ec
