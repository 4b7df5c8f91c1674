"""The cause registry (issue 10 item 5): one module per cause behind one interface.

Fast structural checks, no diagnosis run: every catalogue cause is registered, in the
catalogue's order, under its own name and primary metric; each writes a finding into a valid
scenario through its own ``scenario_changes`` (the extended scenario the user downloads); the
orchestrator reaches causes only through the registry.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from solvers.config import Scenario
from solvers.diagnosis import core
from solvers.diagnosis.causes import REGISTRY, get
from solvers.diagnosis.causes.base import Cause
from solvers.diagnosis_schema import CAUSES, PRIMARY_METRIC

ROOT = Path(__file__).resolve().parents[2]

#: one plausible finding per cause, in the parameter names the findings carry
FINDING = {
    "wheel_flat": {"axle": 1, "length_m": 0.04, "depth_m": 0.04 ** 2 / (16 * 0.46), "phase_m": 0.3},
    "rail_joint": {"position_m": 0.6, "depth_m": 1e-3, "half_length_m": 0.3},
    "corrugation": {"wavelength_m": 0.05, "amplitude_m": 2e-5, "frequency_at_speed_hz": 400.0},
    "unmodelled_resonance": {"frequency_hz": 300.0, "damping_ratio": 0.03, "gain": 1.0, "peak_amplification": 16.7},
    "sensor_bandwidth": {"corner_frequency_hz": 250.0, "order": 2},
    "foundation_stiffness": {"ballast_stiffness_factor": 1.7},
    "layer_damping": {"damping_factor": 3.0},
    "hanging_sleeper": {"sleeper": 0, "gap_m": 5e-4},
    "speed_error": {"speed_factor": 1.1, "true_speed_m_s": 22.0},
}


def test_every_catalogue_cause_is_registered_in_order():
    assert list(REGISTRY) == list(CAUSES)
    for name, c in REGISTRY.items():
        assert isinstance(c, Cause) and c.name == name and c.metric == PRIMARY_METRIC[name]
        assert c.uses, f"{name}: say which evidence the cause rests on"
    with pytest.raises(ValueError, match="unknown cause 'rattle'"):
        get("rattle")


@pytest.mark.parametrize("cause", CAUSES)
def test_a_finding_is_written_into_a_valid_scenario(cause):
    nominal = Scenario.model_validate_json((ROOT / "examples" / "diagnosis" / "nominal.json").read_text())
    ext = core.extended_scenario(nominal, [{"cause": cause, "parameters": FINDING[cause]}])
    assert isinstance(ext, Scenario)
    assert f"diagnosis.{cause}" in ext.sources
    changes, notes = get(cause).scenario_changes(nominal, FINDING[cause])
    assert changes or notes, f"{cause}: a finding must change the scenario or its description"


def test_the_orchestrator_names_no_cause():
    """core.py reaches causes through the registry: no branch on a cause's name there."""
    tree = ast.parse((ROOT / "solvers" / "diagnosis" / "core.py").read_text())
    named = {c.value for n in ast.walk(tree) if isinstance(n, ast.Compare)
             for c in [n.left, *n.comparators] if isinstance(c, ast.Constant) and c.value in CAUSES}
    assert not named, f"core.py branches on cause names {sorted(named)}; put it in the cause's module"



def test_the_provenance_hash_covers_the_measurements():
    """Issue 10 item 5: two diagnoses of the same site with other measurements must not share
    a provenance; the same inputs give the same hash."""
    import numpy as np

    from solvers.diagnosis.api import _input, inputs_hash
    from solvers.timeseries import TimeSeries
    nominal = Scenario.model_validate_json((ROOT / "examples" / "diagnosis" / "nominal.json").read_text())
    ch = nominal.sensors[0].name
    x = np.sin(np.arange(4000) / 7.0)

    def inp(data, speed=20.0, t_first=None):
        rec = TimeSeries(channel=ch, quantity="acceleration", unit="m/s^2", fs=5000.0, t0=0.0, data=data)
        return _input(nominal, [{"records": [rec], "reported_speed": speed, "first_axle_time": t_first}])

    h0 = inputs_hash(inp(x))
    assert h0 == inputs_hash(inp(x.copy()))
    y = x.copy()
    y[1234] += 1e-9
    assert inputs_hash(inp(y)) != h0
    assert inputs_hash(inp(x, speed=20.5)) != h0
    assert inputs_hash(inp(x, t_first=0.3)) != h0


def test_a_clipped_channel_is_named_and_makes_the_verdict_unexplained():
    """A recording chain at full scale holds one value each time the signal exceeds it; the
    verdict must say so (issue 10: effects outside the catalogue give 'unexplained'). A natural
    peak, a coarse record whose small peak repeats by quantisation, and float data do not clip."""
    import numpy as np

    from solvers.diagnosis.api import _input
    from solvers.diagnosis.verdict import clipping, clipping_reasons
    from solvers.timeseries import TimeSeries
    rng = np.random.default_rng(3)
    lsb = 2 * 100.0 / 2 ** 16                         # 16-bit chain, ±100 (g)
    t = np.arange(20000) / 5000.0
    x = 120.0 * np.sin(2 * np.pi * 37 * t) * np.exp(-((t - 2) / 0.3) ** 2) + rng.normal(0, 2.0, t.size)
    q = np.round(np.clip(x, -100.0, 100.0) / lsb) * lsb       # saturates at full scale
    c = clipping(q)
    assert c and c["samples"] >= 3 and abs(c["full_scale"] - 100.0) < lsb
    assert clipping(np.round(0.5 * x / lsb) * lsb) is None     # below full scale: a natural peak
    small = np.round(np.clip(x, -100, 100) * 1e-3 / lsb) * lsb  # peak of ~50 LSB, repeated by quantisation
    assert clipping(small) is None
    assert clipping(rng.normal(size=5000)) is None
    # few digits: a slow peak holds its top value over many samples, and equal periodic peaks
    # round to one value; neither piles up against the values just below it
    slow = np.round(3.0 * np.exp(-((t - 2) / 0.2) ** 2) + 0.01 * np.sin(2 * np.pi * 7 * t), 3)
    assert clipping(slow) is None
    assert clipping(np.round(5 * np.abs(np.sin(2 * np.pi * 2 * t)), 3)) is None
    nominal = Scenario.model_validate_json((ROOT / "examples" / "diagnosis" / "nominal.json").read_text())
    ch = nominal.sensors[0].name
    rec = TimeSeries(channel=ch, quantity="acceleration", unit="m/s^2", fs=5000.0, t0=0.0, data=q * 9.80665)
    (why,) = clipping_reasons(_input(nominal, [{"records": [rec], "reported_speed": 20.0}]).passages)
    assert f"passages[0] channel {ch!r}" in why and "clips" in why and "980.7 m/s^2" in why
    # and the verdict: unexplained with the clipping first among the reasons; a claimed cause stays
    from solvers.diagnosis.api import verdict_of
    fine = {"reasons": [], "unexplained": False}
    assert verdict_of(fine, [], []) == (fine, "none", ["none"])
    u, v, ranked = verdict_of(fine, [], [why])
    assert v == "unexplained" and ranked == ["unexplained"] and u["reasons"][0] == why
    assert verdict_of(fine, [{"cause": "wheel_flat"}], [why])[1:] == ("unexplained", ["wheel_flat"])


def test_baseline_wander_makes_the_verdict_unexplained():
    """A drifting zero of the recording chain puts below f_min/4 a signal that no track makes (a
    track's quasi-static response there measured 0.1–9 % of its in-band content); the verdict
    must say so (issue 10: effects outside the catalogue give 'unexplained'). A DC offset
    (gravity on a DC-coupled sensor), a straight-line zero shift and the README example's own
    records do not wander."""
    import numpy as np
    from scipy import signal

    from solvers.diagnosis.api import _input
    from solvers.diagnosis.verdict import WANDER_RATIO, baseline_wander, wander_reasons
    fs = 4000.0
    rng = np.random.default_rng(11)
    t = np.arange(int(6 * fs)) / fs
    band = signal.sosfiltfilt(signal.butter(4, [40, 400], "bandpass", fs=fs, output="sos"), rng.normal(size=t.size))
    band *= np.exp(-((t - 3) / 1.2) ** 2) / band.std()
    brown = np.cumsum(rng.normal(size=t.size))
    brown = signal.sosfiltfilt(signal.butter(4, 3.0, "lowpass", fs=fs, output="sos"), brown)
    brown = signal.detrend(brown)
    brown *= band.std() / brown.std()              # a wandering zero as large as the vibration
    w = baseline_wander(band + brown, fs, 20.0, 1000.0)
    assert w is not None and w["ratio"] > 2 * WANDER_RATIO and w["fc_hz"] == 5.0
    assert baseline_wander(band, fs, 20.0, 1000.0) is None
    assert baseline_wander(band - 9.80665 + 0.5 * t, fs, 20.0, 1000.0) is None   # gravity + linear zero shift
    assert baseline_wander(band[:int(0.3 * fs)] + brown[:int(0.3 * fs)], fs, 20.0, 1000.0) is None  # too short to tell
    ex = ROOT / "examples" / "diagnosis"
    for name in ("passage1.csv", "passage2.csv"):     # header time_s,sleeper_accel_m_s2
        a = np.loadtxt(ex / name, delimiter=",", skiprows=1)
        assert baseline_wander(a[:, 1], 1 / np.median(np.diff(a[:, 0])), 20.0, 1000.0) is None, name
    nominal = Scenario.model_validate_json((ex / "nominal.json").read_text())
    ch = nominal.sensors[0].name
    from solvers.timeseries import TimeSeries
    rec = TimeSeries(channel=ch, quantity="acceleration", unit="m/s^2", fs=fs, t0=0.0, data=band + brown)
    (why,) = wander_reasons(_input(nominal, [{"records": [rec], "reported_speed": 20.0}]).passages, 20.0, 1000.0)
    assert f"passages[0] channel {ch!r}" in why and "wanders" in why and "below 5 Hz" in why


def test_the_cached_filtfilt_is_scipys():
    """context.sosfiltfilt (sosfilt_zi computed once per filter) gives scipy's sosfiltfilt
    bit for bit: the same operations in the same order; any departure (padding length,
    initial conditions) would show at the record's ends at O(1e-3) of the signal."""
    import numpy as np
    from scipy import signal

    from solvers.diagnosis.context import sosfiltfilt
    rng = np.random.default_rng(3)
    for sos in (signal.butter(4, [20, 1000], "bandpass", fs=4096, output="sos"),
                signal.butter(4, 150 / 2048, "highpass", output="sos"),
                signal.butter(2, 300, fs=5120, output="sos")):
        for n in (40, 5000):
            x = rng.standard_normal(n).cumsum()
            assert np.array_equal(sosfiltfilt(sos, x), signal.sosfiltfilt(sos, x))
            assert np.array_equal(sosfiltfilt(sos, x), signal.sosfiltfilt(sos, x))   # cached zi
