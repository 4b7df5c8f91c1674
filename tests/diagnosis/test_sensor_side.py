"""Sensor-side events (issue 10, "never mislabel"): what one sensor records and the track did not make.

Synthetic records, no diagnosis run (fast). Two sensors at one sleeper see every event of the
track through the track's transfer between them; a rattling cable makes bursts on its own channel
only, and a mount that lets go of the rail caps its downward peaks and lands upward. The checks
are built from that physics, not from world 2's generator: the bursts here are damped sines of
other frequencies and decays than world 2 draws, the loose mount a hard cap with landing pulses.
"""
from __future__ import annotations

import numpy as np
from scipy import signal

from solvers.diagnosis.verdict import (
    BURST_CHANNEL_DB,
    BURST_EXCESS_DB,
    BURST_QUIET_M,
    MAX_SENSOR_BURSTS,
    MAX_UPDOWN_RATIO,
    bursts_of,
    up_down_ratio,
)

FS = 5000.0
V, T_FIRST, N = 20.0, 1.0, int(4.0 * FS)
AXLES = np.array([0.0, 2.5, 15.0, 17.5, 21.0, 23.5, 36.0, 38.5])
T = np.arange(N) / FS
DIST = np.min(np.abs(V * (T[:, None] - T_FIRST) - AXLES[None, :]), axis=1)


def _hp(x):
    return signal.sosfiltfilt(signal.butter(4, 150.0, "highpass", fs=FS, output="sos"), x)


def _power(x):
    n = int(0.004 * FS)
    return np.convolve(_hp(x) ** 2, np.ones(n) / n, mode="same")


def _track(seed):
    """A passing train's rail vibration: white, loud under the wheels, decaying ~10 dB per 2 m,
    never absent (far wheels); the sleeper channel is the rail's through a fixed linear filter
    (the seat) and 12 dB weaker; both carry independent sensor noise."""
    rng = np.random.default_rng(seed)
    env = 0.05 + 1.0 * 10 ** (-DIST / 4.0)
    rail = env * rng.standard_normal(N)
    sos = signal.butter(2, 600.0, "lowpass", fs=FS, output="sos")
    sleeper = 0.25 * signal.sosfiltfilt(sos, rail)
    return rail + 0.01 * rng.standard_normal(N), sleeper + 0.0025 * rng.standard_normal(N), env


def _expected(x_env_scale, env, lp=False):
    """The model's expected power of a channel: what the envelope gives (the track's part)."""
    rng = np.random.default_rng(99)
    acc = 0.0
    for _ in range(8):
        a = env * rng.standard_normal(N)
        if lp:
            a = 0.25 * signal.sosfiltfilt(signal.butter(2, 600.0, "lowpass", fs=FS, output="sos"), a)
        acc = acc + _power(a) / 8
    return x_env_scale * np.convolve(acc, np.ones(100) / 100, mode="same") + 1e-6


def _bursts_at(times, f0, tau, amp):
    out = np.zeros(N)
    for tc, f in zip(times, f0):
        i = int(tc * FS)
        s = np.arange(N - i) / FS
        out[i:] += amp * np.exp(-s / tau) * np.sin(2 * np.pi * f * s)
    return out


#: quiet times: no axle within 4 m of the sensor (between the bogies and before the train)
QUIET = [0.35, 0.55, 1.45, 1.55, 2.62, 3.75, 3.85]


def _powers(rail, sleeper, env):
    return {"sleeper": (_power(sleeper), _expected(1.0, env, lp=True)), "rail": (_power(rail), _expected(1.0, env))}


def test_a_linear_track_makes_no_one_channel_bursts():
    """Plain passing-train vibration on both channels: no burst, or too few to count."""
    rail, sleeper, env = _track(1)
    b = [x for x in bursts_of(_powers(rail, sleeper, env), T, DIST, FS) if x["nearest_axle_m"] > BURST_QUIET_M]
    assert len(b) <= MAX_SENSOR_BURSTS, b


def test_bursts_on_one_channel_away_from_the_axles_are_counted():
    """A rattle (damped sines on the rail channel only, where no axle is near) stands above the
    model and above the other channel's usual share; each burst is found, on its channel."""
    rail, sleeper, env = _track(2)
    # peak 4 × the channel's RMS over the record (a loud rattle; world 2 draws 3–8)
    rail = rail + _bursts_at(QUIET, [700, 900, 1100, 800, 1000, 650, 1200], 2e-3, 4.0 * float(np.std(rail)))
    b = [x for x in bursts_of(_powers(rail, sleeper, env), T, DIST, FS) if x["nearest_axle_m"] > BURST_QUIET_M]
    assert len(b) > MAX_SENSOR_BURSTS
    assert {x["channel_location"] for x in b} == {"rail"}
    assert all(x["excess_db"] > BURST_EXCESS_DB and x["over_other_channel_db"] > BURST_CHANNEL_DB for x in b)
    # each one at a burst (within its 4 ms window)
    assert all(min(abs(x["t_s"] - q) for q in QUIET) < 0.006 for x in b), b


def test_bursts_both_sensors_see_are_the_tracks():
    """The same bursts reaching both sensors through the track (an impact far from the sensor,
    a flat, a joint) are energy the model lacks but no sensor-side event: not counted."""
    rail, sleeper, env = _track(3)
    hit = _bursts_at(QUIET, [700, 900, 1100, 800, 1000, 650, 1200], 2e-3, 4.0 * float(np.std(rail)))
    rail = rail + hit
    sleeper = sleeper + 0.25 * signal.sosfiltfilt(signal.butter(2, 600.0, "lowpass", fs=FS, output="sos"), hit)
    b = [x for x in bursts_of(_powers(rail, sleeper, env), T, DIST, FS) if x["nearest_axle_m"] > BURST_QUIET_M]
    assert len(b) <= MAX_SENSOR_BURSTS, b


def test_a_mount_resonance_is_no_burst():
    """A sleeper sensor on a resonant mount (catalogue cause unmodelled_resonance): a fixed linear
    filter on one channel changes the channels' ratio at all times by the same factor: no burst."""
    rail, sleeper, env = _track(4)
    f0, zeta = 450.0, 0.03
    w0 = 2 * np.pi * f0
    b, a = signal.bilinear([2 * zeta * w0, w0 ** 2], [1, 2 * zeta * w0, w0 ** 2], FS)
    sleeper = signal.lfilter(b, a, sleeper)
    P = _powers(rail, sleeper, env)
    # the model without the resonance: the sleeper's expectation is the plain one
    out = [x for x in bursts_of(P, T, DIST, FS) if x["nearest_axle_m"] > BURST_QUIET_M]
    assert len(out) <= MAX_SENSOR_BURSTS, out


def test_up_down_ratio_of_a_linear_response_and_of_a_mount_that_lets_go():
    """A linear response (random vibration under passing wheels) has upward and downward peaks
    alike; a downward impact train (a flat or joint pushes the rail down) is below 1; a sensor
    that cannot follow a downward acceleration beyond its hold (capped) and lands upward on its
    seat has upward peaks well above its downward ones."""
    rail, _, _ = _track(5)
    assert abs(up_down_ratio(rail, FS) - 1.0) < 0.25
    hits = np.zeros(N)
    for tc in T_FIRST + AXLES / V:
        i = int(tc * FS)
        s = np.arange(N - i) / FS
        hits[i:] += -4.0 * np.exp(-s / 1.5e-3) * np.cos(2 * np.pi * 900 * s)   # downward first, strongest
    assert up_down_ratio(rail + hits, FS) < 1.0
    hold = 0.5 * float(np.max(np.abs(rail)))
    capped = np.maximum(rail, -hold)
    landing = np.zeros(N)
    lifted = np.flatnonzero((rail[1:] >= -hold) & (rail[:-1] < -hold))   # the rail comes back: the sensor lands
    for i in lifted:
        s = np.arange(min(N - i, int(0.01 * FS))) / FS
        landing[i:i + s.size] += 2.0 * hold * np.exp(-s / 1e-3) * np.sin(2 * np.pi * 1500 * s + np.pi / 2) ** 2
    assert lifted.size >= 5
    assert up_down_ratio(capped + landing, FS) > MAX_UPDOWN_RATIO


def test_a_sensor_side_event_ranks_no_catalogue_cause():
    """With a sensor-side reason the verdict is 'unexplained', the top answer too, whatever was
    fitted; a chain fault alone (clipping) keeps the claimed cause first as before."""
    from solvers.diagnosis.api import _headline, verdict_of
    why = "the rail channel holds 9 short bursts …"
    un = {"reasons": ["passage 0: 3 events the model has no energy for", why], "unexplained": True, "sensor_artefacts": [why]}
    u, v, ranked = verdict_of(un, [{"cause": "wheel_flat"}], [])
    assert (v, ranked) == ("unexplained", ["unexplained"])
    assert u["reasons"][0] == why and len(u["reasons"]) == 2     # the sensor-side reason first
    u2 = verdict_of(un, [{"cause": "wheel_flat"}], ["clips"])[0]
    assert u2["reasons"][:2] == ["clips", why]                    # after the chain faults
    h = _headline(v, [{"cause": "wheel_flat"}], u["reasons"], [], True)
    assert h.startswith("Unexplained") and "wheel_flat fitted, not claimed" in h and why in h
    fine = {"reasons": [], "unexplained": False}
    assert verdict_of(fine, [{"cause": "wheel_flat"}], ["clips"])[1:] == ("unexplained", ["wheel_flat"])


def test_the_loose_mount_rule_on_the_measured_figures():
    """The rule on the figures measured on world 2 (docs/diagnosis_world2.md "Sensor-side events"):
    a joint behind a low-pass (y-combined-0: 1.30 / 1.45, no landings) is no loose mount; a mount
    loose in both passages (h-loose_sensor-0: 1.59 / 1.72) is, by the mean; one loose in one
    passage is, by that passage's landings (y-loose_sensor-0: 1.63 with 4, 0.79 with 0)."""
    from solvers.diagnosis.verdict import loose_mount
    assert loose_mount([("passage 0", 1.30), ("passage 1", 1.45)], {"passage 0": 0, "passage 1": 0}) == ""
    assert "1.65 times" in loose_mount([("passage 0", 1.59), ("passage 1", 1.72)], {})
    why = loose_mount([("passage 0", 1.63), ("passage 1", 0.79)], {"passage 0": 4, "passage 1": 0})
    assert "in passage 0, with 4 rail-only bursts" in why and "loose mount" in why
    assert loose_mount([("passage 0", 1.63), ("passage 1", 0.79)], {"passage 0": 2, "passage 1": 0}) == ""
    assert loose_mount([], {}) == ""


def test_one_channel_bursts_away_from_the_axles_make_a_sensor_side_reason(monkeypatch):
    """The rattle's bursts (the synthetic rail-channel rattle above) give ``sensor_side`` a reason,
    so the verdict is unexplained; the track alone gives none. 7ac6513 had lost this reason (the
    bursts were counted but no reason was made): z-rattle-0 (14 sleeper-channel bursts far from
    every axle at round 0) was reported hanging_sleeper."""
    from types import SimpleNamespace

    from solvers.diagnosis import verdict
    rail0, sleeper, env = _track(2)
    rail = rail0 + _bursts_at(QUIET, [700, 900, 1100, 800, 1000, 650, 1200], 2e-3, 4.0 * float(np.std(rail0)))
    found = {"rattle": bursts_of(_powers(rail, sleeper, env), T, DIST, FS),
             "track": bursts_of(_powers(rail0, sleeper, env), T, DIST, FS)}
    for name, bursts in found.items():
        monkeypatch.setattr(verdict, "one_channel_bursts", lambda ctx, ext, b=bursts: b)
        monkeypatch.setattr(verdict, "up_down_ratio", lambda x, fs: 1.0)
        rec = SimpleNamespace(fw=SimpleNamespace(pa=SimpleNamespace(location="rail")), meas_bp=rail, fs=FS)
        ctx = SimpleNamespace(recs=[rec], label="passage 0")
        _, reasons = verdict.sensor_side([ctx], [None])
        if name == "rattle":
            assert reasons and "short bursts" in reasons[0] and "rail channel" in reasons[0], reasons
        else:
            assert reasons == [], reasons
