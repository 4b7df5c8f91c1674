"""Impact size from the impact events (solvers.diagnosis.context.event_terms): a rail joint's
depth and a wheel flat's length where the model cannot predict the waveform of the impact band.

The records are the surrogate's own response to the defect plus a strong random-roughness
response of a phase the model does not know (a white roughness realisation the diagnosis
never sees: the model's deterministic part carries < 1e-4 of the impact band's expected
power, so the waveform is not predicted there) and a little noise; one sleeper channel, two passages (20 and
24 m/s, wheel detector), no survey. The waveform least squares is unbiased here (the model is
exact but for the roughness); what is checked is that the event statistic sizes the defect
without the roughness's phase and claims nothing on the roughness alone. World 2 (another
rail model) is in docs/diagnosis_world2.md.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from solvers.config import Scenario
from solvers.diagnosis.api import _input
from solvers.diagnosis.causes import rail_joint as rj
from solvers.diagnosis.causes import wheel_flat as wf
from solvers.diagnosis.context import (WAVEFORM_RESOLVED_SHARE, deterministic_share, event_terms, event_vector,
                                       make_contexts, split_data)
from solvers.diagnosis.inputs import MIN_GAIN_PCT
from solvers.diagnosis.model import Extension
from solvers.timeseries import TimeSeries

ROOT = Path(__file__).resolve().parents[2]
FS = 4096.0
SPEEDS = (20.0, 24.0)
T_FIRST = 1.0
#: Scale of the white roughness realisation on the model's frequency grid [-] (1: model.S_WHITE).
ROUGH = 1.0
JOINT = (0.4, 1.2e-3, 0.4)        # position [m], depth [m], half-length [m]
FLAT = (1, 0.05, 1.0)             # axle, length [m], phase [m]


def _records(defect: Extension, seed: int, rough: float = ROUGH):
    """(calibration, validation) contexts of the two passages with ``defect`` and a random
    roughness response of seed ``seed`` (unknown to the diagnosis)."""
    nominal = Scenario.model_validate_json((ROOT / "examples" / "diagnosis" / "nominal.json").read_text())

    def passages(datas):
        return [{"records": [TimeSeries(channel="sleeper_accel", quantity="acceleration", unit="m/s^2",
                                        fs=fs, t0=t0, data=x)],
                 "reported_speed": v, "first_axle_time": T_FIRST} for v, (x, fs, t0) in zip(SPEEDS, datas)]

    blank = [(np.zeros(int((T_FIRST + 2 + 40 / v) * FS)), FS, 0.0) for v in SPEEDS]
    _, per = make_contexts(_input(nominal, passages(blank), {}))
    datas = []
    for i, (recs, _, _) in enumerate(per):
        fw = recs[0].fw
        y = fw.run(defect) + rough * fw.random_run(Extension(), 100 + seed + i, np.ones(fw.f.size))
        y = y + np.random.default_rng(seed + i).normal(0, 1e-3 * np.std(y), y.size)
        datas.append((y, fw.pa.fs, fw.pa.t0))
    _, per = make_contexts(_input(nominal, passages(datas), {}))
    cal, val, _ = split_data(per)
    return cal, val


def _validated_event_gain(val, ext, events_of):
    """Gain [%] of the event misfit on the validation data: the defect ``ext`` against the
    model without it, on the same events (core._evaluate_fit)."""
    evs = events_of(val, ext)
    pm, _, pred = event_terms(val, Extension(), ext, evs)
    pm0, _, pred0 = event_terms(val, Extension(), ext, evs, noise_ext=Extension())
    return 100 * (1 - np.linalg.norm(event_vector(pm, pred())) / np.linalg.norm(event_vector(pm0, pred0(0.0))))


@pytest.mark.parametrize("seed", [3, 4])
def test_joint_under_strong_roughness_is_sized_on_its_events(seed):
    """Depth within 25 %: four events a passage (four axles over the dip), each the largest
    4 ms power in ±25 ms (0.5 m at 20 m/s) of a band whose expected largest roughness power
    there lies 8-10 dB below the impact's peak (half the roughness scale of the other tests);
    on seeds 3-6 the depth came out −10 … +5 %. The roughness's cross term with the impact
    (a random sign per event) is the error: at twice this roughness (expected largest power
    2-4 dB below the impact) −31 … +5 % on the same seeds, of four events each. The model's
    deterministic part carries next to nothing of the band (no survey), so the event fit is
    the one chosen, and the validated event gain passes the claim threshold."""
    X, d, h = JOINT
    cal, val = _records(Extension(joints=(JOINT,)), seed, rough=0.5 * ROUGH)
    assert deterministic_share(cal, Extension()) < WAVEFORM_RESOLVED_SHARE
    depth, _, n = rj.size_joint_on_events(cal, Extension(), X, h, None)
    assert n == 4
    assert abs(depth / d - 1) <= 0.25, depth
    assert _validated_event_gain(val, rj._ext(X, depth, h, None), rj.joint_events) >= MIN_GAIN_PCT["rail_joint"]


@pytest.mark.parametrize("seed", [3, 4])
def test_flat_under_strong_roughness_is_sized_on_its_events(seed):
    """Length within 10 %: a 50 mm flat's impacts stand far above the roughness's largest
    power (seeds 3-6: −2.5 … +1.2 %); two impacts within 2.5 m of the sensor a passage."""
    axle, L, ph = FLAT
    cal, _ = _records(Extension(flats=(FLAT,)), seed)
    length, _, n = wf.size_flat_on_events(cal, Extension(), axle, ph)
    assert n >= 2
    assert abs(length / L - 1) <= 0.10, length


@pytest.mark.parametrize("seed", [3, 4])
def test_no_joint_gain_on_roughness_alone(seed):
    """The roughness alone: a joint put where the test's joint was, sized on the calibration
    passage's events, gains nothing on the validation passage's (seeds 3-6: −538 … 0 %; seed
    6 sized it at 0.01 mm, the grid's floor): the maxima of the roughness response are what
    the model's realisations expect, and a dip adds impacts the record does not have."""
    X, _, h = JOINT
    cal, val = _records(Extension(), seed)
    depth, _, _ = rj.size_joint_on_events(cal, Extension(), X, h, None)
    assert _validated_event_gain(val, rj._ext(X, depth, h, None), rj.joint_events) < MIN_GAIN_PCT["rail_joint"]
