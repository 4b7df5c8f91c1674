"""The ``rig`` analysis (TRADYS fixed-point exciter, paper 004): outputs, inputs, refusals."""
import math

import numpy as np
import pytest
from pydantic import ValidationError

from solvers.config import Scenario, with_changes
from solvers.presets.tradys import tradys
from solvers.rig.model import simulate_rig, vehicle_chain
from solvers.run import run
from solvers.timeseries import RailProfile, TimeSeries


def _short(**changes):
    s = tradys()
    return with_changes(s, {"analysis.duration": 1.5, **changes})


@pytest.fixture(scope="module")
def result():
    return run(_short())


def test_outputs_and_metrics(result):
    groups = {m.group for m in result.series}
    assert {"displacement", "force", "accelerogram", "spectrum", "transfer"} <= groups
    m = result.metrics
    # static wheel load: the weight of the chain wheel + bogie share + body share, per rail
    assert m["static_wheel_load [N]"] == pytest.approx((1800 / 2 + 3200 / 4 + 32000 / 8) * 9.80665)
    assert m["constraint_drift_relative [-]"] < 1e-3
    assert m["max_actuator_force [N]"] > m["static_wheel_load [N]"] > m["min_actuator_force [N]"]
    for k, v in m.items():
        assert math.isfinite(v), k
    a = result.arrays
    assert np.allclose(a["rig.achieved"], a["rig.imposed"], atol=1e-3 * np.abs(a["rig.imposed"]).max())
    assert result.provenance.steps[2].name == "newmark_beta_baumgarte"


def test_vehicle_chain_quarter_car_without_bogie():
    from solvers.config import Car
    ch = vehicle_chain(Car(length=25, bogie_distance=17.5, wheelbase=2.5, front_overhang=2.5, unsprung_mass=1800,
                           sprung_mass=9000, primary_stiffness=2e6, primary_damping=1e4))
    assert ch.names == ["wheel", "sprung"] and not ch.full_car
    assert ch.static_load == pytest.approx((900 + 4500) * 9.80665)


def test_profile_and_record_inputs_give_the_same_force():
    """r(t) read from a profile at the scenario speed, or given as the same record, drive the same rig."""
    v = 75.0
    x = np.arange(0.0, 130.0, 0.05)
    z = 1e-3 * np.sin(2 * np.pi * x / 5.0) + 5e-4 * np.sin(2 * np.pi * x / 1.4)
    a = _short().analysis.model_copy(update=dict(input="profile", profile=RailProfile(position=x, elevation=z)))
    sp_ = _short().model_copy(update=dict(analysis=a))
    s1 = simulate_rig(sp_, a)
    fs = 2000.0
    t = np.arange(0, 1.6, 1 / fs)
    rec = TimeSeries(data=-np.interp(v * t, x, z), fs=fs, quantity="displacement", unit="m", channel="r")
    b = a.model_copy(update=dict(input="record", profile=None, record=rec))
    s2 = simulate_rig(sp_.model_copy(update=dict(analysis=b)), b)
    d = s1.force - s2.force
    assert np.sqrt(np.mean(d ** 2)) < 0.01 * np.std(s1.force)


def test_input_needs_its_data():
    s = tradys().model_dump(mode="json")
    s["analysis"]["input"] = "profile"
    with pytest.raises(ValidationError, match="input 'profile' needs 'profile'"):
        Scenario.model_validate(s)
    s["analysis"]["input"] = "record"
    with pytest.raises(ValidationError, match="input 'record' needs 'record'"):
        Scenario.model_validate(s)


def test_record_must_be_a_displacement():
    rec = TimeSeries(data=np.zeros(100), fs=100.0, quantity="acceleration", unit="m/s^2", channel="a")
    with pytest.raises(ValidationError, match="must be a displacement record"):
        _short().analysis.model_validate({**_short().analysis.model_dump(), "input": "record", "record": rec.to_dict()})


def test_explicit_integrator_is_refused():
    with pytest.raises(ValidationError, match="analysis.options.integrator"):
        _short(**{"analysis.options.integrator": "explicit"})


def test_half_length_shorter_than_the_absorber_is_refused():
    with pytest.raises(ValueError, match="analysis.half_length"):
        run(_short(**{"analysis.half_length": 12.5}))


def test_profile_too_short_is_refused():
    x = np.arange(0.0, 20.0, 0.05)
    s = _short()
    a = s.analysis.model_copy(update=dict(input="profile", profile=RailProfile(position=x, elevation=1e-3 * np.sin(x))))
    with pytest.raises(ValueError, match=r"analysis.profile covers 20.0 m; 1.5 s at 75.0 m/s need 112.5 m"):
        run(s.model_copy(update=dict(analysis=a)))


def test_baumgarte_constants_change_the_drift_decay_not_the_force(result):
    """With β = 0 the constraint is imposed at velocity level only; the force is the same to 0.1 %."""
    r0 = run(_short(**{"analysis.beta": 0.0}))
    d = r0.arrays["rig.actuator_force"] - result.arrays["rig.actuator_force"]
    assert np.sqrt(np.mean(d ** 2)) < 1e-3 * np.std(result.arrays["rig.actuator_force"])
