"""Residual impulses (solvers.diagnosis.context.impulses): the evidence of the impact causes.

The expected power the impulses are measured against is the model's, plus what a record holds
where the model expects nothing (the recording chain's noise, far wheels): without that floor
the expectation falls to ~0 before and after the train and the noise there made "impulses"
40-60 dB above it (world 2, t-rail_joint-2: every impulse of its calibration passage)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from solvers.config import Scenario
from solvers.diagnosis.api import _input
from solvers.diagnosis.context import impulses, make_contexts, split_data
from solvers.diagnosis.model import Extension
from solvers.timeseries import TimeSeries

ROOT = Path(__file__).resolve().parents[2]


def _impulses_of(x, fs, t_first):
    nominal = Scenario.model_validate_json((ROOT / "examples" / "diagnosis" / "nominal.json").read_text())
    rec = TimeSeries(channel=nominal.sensors[0].name, quantity="acceleration", unit="m/s^2", fs=fs, t0=0.0, data=x)
    inp = _input(nominal, [{"records": [rec], "reported_speed": 20.0, "first_axle_time": t_first}], {})
    _, per = make_contexts(inp)
    cal, _, _ = split_data(per)
    r = cal.recs[0]
    ti, hi, _, _ = impulses(cal, Extension())
    return ti + r.fw.pa.t0, hi, (r.fw.pa.t0, r.fw.pa.t0 + r.fw.pa.n / fs)


def test_noise_where_the_model_expects_nothing_is_no_impulse_but_an_impact_there_is():
    """White noise of 0.05 m/s² under a 4-axle train at 20 m/s (first axle at 3.0 s, last at
    3.49 s; the record cut to 2.25-4.24 s): no impulse anywhere (before the floor: 8, in the
    margins 2.37-2.45 s and 4.00-4.14 s, 8-14 dB); a 1 kHz burst of 3 ms at 20 × the noise's
    RMS placed in the margin before the train is found there."""
    fs = 4096.0
    t = np.arange(int(6 * fs)) / fs
    noise = np.random.default_rng(5).normal(0, 0.05, t.size)
    ti, _, (a, b) = _impulses_of(noise, fs, 3.0)
    assert a < 2.4 and b > 4.1           # the margins where the model expects ~nothing are in the window
    assert ti.size == 0, ti
    burst = np.where(np.abs(t - 2.45) < 0.0015, 1.0 * np.sin(2 * np.pi * 1000 * t), 0.0)
    ti, hi, _ = _impulses_of(noise + burst, fs, 3.0)
    assert ti.size == 1 and abs(ti[0] - 2.45) < 0.004 and 10 * np.log10(hi[0]) > 8.0, (ti, hi)
