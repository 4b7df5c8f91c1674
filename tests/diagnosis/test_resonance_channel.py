"""A resonance on one channel (issue 10: world 2's sensor mount on the sleeper accelerometer).

The transfer evidence (solvers.diagnosis.evidence.transfer_peak on measured_transfer) on a
synthetic two-channel record whose truth is known: one white excitation (the roughness)
common to both channels through a track-like sleeper/rail transfer, a base-excited SDOF mount
(world 2's form, H = (2ζω_r s + ω_r²)/(s² + 2ζω_r s + ω_r²)) on one channel, independent
sensor noise on each. And the channel-specific extension: it changes only its channel.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import truth_world as tw  # noqa: E402

from solvers.diagnosis import model as M  # noqa: E402
from solvers.diagnosis.causes.unmodelled_resonance import TRANSFER_DIP_DB, TRANSFER_PEAK_DB  # noqa: E402
from solvers.diagnosis.evidence import measured_transfer, transfer_peak  # noqa: E402

FS = 5000.0          # world 2's sample rate [Hz]
N = 30000            # 6 s, a passage's length in world 2 [-]
F_LO, F_HI = 80.0, 762.0     # the resonance search band of 30–960 Hz bands [Hz]


def _track(f):
    """A sleeper/rail transfer with the broad shape of a ballasted track's (a pad–sleeper
    mode near 180 Hz, ζ = 0.3, then a fall): what the model knows."""
    s, w0 = 2j * np.pi * f, 2 * np.pi * 180.0
    return w0 ** 2 / (s * s + 2 * 0.3 * w0 * s + w0 ** 2)


def _mount(f, fr, zeta):
    """Base-excited SDOF transmissibility (absolute acceleration of the sensor over its base's)."""
    s, wr = 2j * np.pi * f, 2 * np.pi * fr
    return (2 * zeta * wr * s + wr ** 2) / (s * s + 2 * zeta * wr * s + wr ** 2)


def _records(seed, mount=None):
    """(sleeper, rail) accelerations of one passage; mount = (channel, f_r, ζ) or None."""
    rng = np.random.default_rng(seed)
    f = np.fft.rfftfreq(N, 1 / FS)
    X = np.fft.rfft(rng.standard_normal(N))
    rail, sleeper = X.copy(), X * _track(f)
    if mount is not None:
        ch, fr, ze = mount
        if ch == "sleeper":
            sleeper = sleeper * _mount(f, fr, ze)
        else:
            rail = rail * _mount(f, fr, ze)
    s, r = np.fft.irfft(sleeper, N), np.fft.irfft(rail, N)
    # independent sensor noise 30 dB below each channel's RMS
    s = s + 0.03 * np.std(s) * rng.standard_normal(N)
    r = r + 0.03 * np.std(r) * rng.standard_normal(N)
    return s, r


def _evidence(mount):
    d, c = [], []
    for seed in (1, 2):                      # two passages, independent excitation and noise
        s, r = _records(seed, mount)
        f, h_db, coh = measured_transfer(s, r, FS)
        d.append(h_db - 20 * np.log10(np.abs(_track(f))))
        c.append(coh)
    return f, transfer_peak(f, d, c, F_LO, F_HI, ("sleeper", "rail"), (30.0, 960.0))


@pytest.mark.parametrize("channel, fr, zeta", [("sleeper", 420.0, 0.04), ("sleeper", 180.0, 0.02),
                                               ("rail", 330.0, 0.05), ("sleeper", 650.0, 0.06)])
def test_the_transfer_names_the_mounted_channel_and_its_frequency(channel, fr, zeta):
    """Reference: the maximum of |T(f)| of the mount (on a 0.01 Hz grid). Metric: the peak
    frequency within one Welch bin (fs/nperseg = 4.9 Hz: the resolution of the estimate), the
    channel named, the excess over the claim's threshold, the dip above where it is inside
    the band (1.5 f_r ≤ 960 Hz)."""
    f, tr = _evidence((channel, fr, zeta))
    ff = np.arange(0.5 * fr, 1.5 * fr, 0.01)
    f_true = ff[np.argmax(np.abs(_mount(ff, fr, zeta)))]
    assert tr["channel"] == channel
    assert abs(tr["frequency_hz"] - f_true) <= f[1] - f[0], (tr, f_true)
    assert tr["excess_db"] >= TRANSFER_PEAK_DB
    if 2.0 * fr <= 960.0:
        assert all(d <= TRANSFER_DIP_DB for d in tr["dip_above_db"]), tr


def test_no_mount_no_transfer_peak():
    """Without a mount the residual transfer is the estimate's noise (≈ 60 Welch averages,
    coherence ≈ 1): its largest excess stays below half the claim's threshold (3 dB)."""
    _, tr = _evidence(None)
    assert tr["excess_db"] < 0.5 * TRANSFER_PEAK_DB, tr


def test_a_broad_change_of_the_transfer_is_no_peak():
    """A track whose sleeper/rail mode is 30 % higher than the model's (a stiffer support: the
    transfer changes broadly, not as a narrow peak): the excess stays below the threshold."""
    d, c = [], []
    for seed in (1, 2):
        s, r = _records(seed)
        f, h_db, coh = measured_transfer(s, r, FS)
        s0 = 2j * np.pi * f
        w0 = 2 * np.pi * 180.0 / 1.3
        model = w0 ** 2 / (s0 * s0 + 2 * 0.3 * w0 * s0 + w0 ** 2)
        d.append(h_db - 20 * np.log10(np.abs(model)))
        c.append(coh)
    tr = transfer_peak(f, d, c, F_LO, F_HI, ("sleeper", "rail"), (30.0, 960.0))
    assert tr["excess_db"] < TRANSFER_PEAK_DB, tr


@pytest.fixture(scope="module")
def p():
    return M.params_from(tw.nominal_scenario())


def test_a_channel_resonance_changes_only_its_channel(p):
    """Extension.resonance with a location acts on that channel's chain only; without one
    (a track-side resonance) on every channel. Reference: the factor's closed form at f_r,
    |1 + g/(2iζ)|; the other channel's record unchanged to the last bit."""
    fr, ze, g = 256.0, 0.05, 1.0
    on_sleeper = M.Extension(resonance=(fr, ze, g, "sleeper"))
    both = M.Extension(resonance=(fr, ze, g))
    runs = {}
    for loc in ("sleeper", "rail"):
        fw = M.Forward(p, M.Passage(fs=4096.0, n=4000, t0=0.0, speed=20.0, t_first=0.3, location=loc))
        runs[loc] = {k: fw.run(e) for k, e in (("nominal", M.Extension()), ("one", on_sleeper), ("both", both))}
    assert np.array_equal(runs["rail"]["one"], runs["rail"]["nominal"])
    for loc in ("sleeper", "rail"):
        assert not np.allclose(runs[loc]["both"], runs[loc]["nominal"])
    assert np.allclose(runs["sleeper"]["one"], runs["sleeper"]["both"])
    # the factor itself, on a sine at f_r (an FFT bin): the sleeper's chain amplifies it, the rail's not
    fs, n = 4096.0, 8192
    x = np.sin(2 * np.pi * fr * np.arange(n) / fs)
    assert abs(np.std(M._chain(x, fs, on_sleeper, "sleeper")) / np.std(x) - abs(1 + g / (2j * ze))) < 1e-6
    assert np.array_equal(M._chain(x, fs, on_sleeper, "rail"), x)


def test_a_resonance_location_must_be_a_channel_location():
    with pytest.raises(ValueError, match="Extension.resonance"):
        M.Extension(resonance=(300.0, 0.03, 1.0, "ballast"))


def test_the_channel_survives_the_json_round_trip():
    from solvers.diagnosis.core import _ext_from_json, _ext_to_json
    import json
    e = M.Extension(resonance=(300.0, 0.03, 1.0, "sleeper"), ballast_factor=1.2)
    assert _ext_from_json(json.loads(json.dumps(_ext_to_json(e)))) == e


def test_the_channel_is_named_in_the_extended_scenario_and_the_report():
    """The finding's channel_location reaches the extended scenario's description and the
    strict report model (solvers.diagnosis_report.Finding)."""
    from solvers.config import Scenario
    from solvers.diagnosis import core
    from solvers.diagnosis_report import Finding
    root = Path(__file__).resolve().parents[2]
    nominal = Scenario.model_validate_json((root / "examples" / "diagnosis" / "nominal.json").read_text())
    P = {"frequency_hz": 386.6, "damping_ratio": 0.027, "gain": 1.0, "peak_amplification": 18.5}
    ext = core.extended_scenario(nominal, [{"cause": "unmodelled_resonance", "parameters": P, "channel_location": "sleeper"}])
    assert "on the sleeper channel" in ext.description
    f = Finding.model_validate({"cause": "unmodelled_resonance", "metric": "spectrum", "parameters": P,
                                "channel_location": "sleeper", "claimed": True, "effect_significant": True,
                                "gain_pct": 30.0, "min_gain_pct": 10.0})
    assert f.channel_location == "sleeper"
    with pytest.raises(ValueError):
        Finding.model_validate({"cause": "unmodelled_resonance", "metric": "spectrum", "parameters": P,
                                "channel_location": "ballast", "claimed": True, "effect_significant": True,
                                "gain_pct": 30.0, "min_gain_pct": 10.0})
