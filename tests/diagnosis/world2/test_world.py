"""World 2 is right before it judges anything: its statics, survey, recording chain, joints, flats.

References and tolerances:

* static deflection: the FE passage at 6 m/s on a smooth rail against an independent
  discrete-support reference (Euler–Bernoulli rail by central finite differences, 1 cm
  spacing, the series pad–ballast spring at every sleeper) — tolerance 1.5 % of the peak: the
  dynamic amplification at 6 m/s is (v/v_cr)² ≈ 1e-4 (v_cr ≈ 400 m/s for this track), the FD
  truncation error O(h²) is < 0.1 %, the rest is the vehicle's bounce on the sleeper-passing
  stiffness ripple (< 1 % measured on the FE model's own convergence test, docs/time_domain_model.md);
  and against the Winkler closed form w = Qβ/(2k)·η(βx) with the smeared support k = k_seat/s:
  within 2 %, the budget above plus the smeared support's own error at β·s = 0.89 (the FD
  reference lies 0.65 % below Winkler there). Measured: FE − FD = −0.04 %, FE − Winkler = −0.7 %;
  the world's own Timoshenko rail deflects 4.8 % more than this Euler one (shear), which the
  diagnosis' Euler–Bernoulli surrogate does not have;
* the sleeper moves with the rail seat force: u_s = w·k_p/(k_p + k_b) (series springs), 1 %;
* survey: a 1 mm sine of 5 m (above the trolley's 1 m cut-off) comes back with its amplitude
  within 2 % (the filter's |H|² = 0.99999 there; 0.05 mm noise over 480 samples adds < 0.5 %),
  one of 0.4 m (below) is suppressed to < 2 % (|H|² = 6.5e-4 there; noise floor as above);
  the datum and the sign convention are as stated;
* recording chain: gain 1 within 0.5 % at 80 Hz (the anti-alias filter's |H| there is 1 − 1e-19;
  noise 0.02 m/s² on a 1 m/s² sine over 1 s adds < 0.2 %); a hidden low-pass has |H| = 1/√2 at its
  corner (2 %); quantised to the 16-bit LSB and clipped at full scale;
* joints: the series spacing in the site equals the drawn rail length, each dip has the drawn depth;
* flat: the flat wheel's impacts repeat at the wheel circumference / speed (0.5 %: the impact time
  is resolved to Δt = 2e-5 s in a period of ~0.1 s, over several periods).
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from . import chain, seeds
from . import site as st
from . import world as w
from solvers.track import timedomain as td


def _fd_influence(track, span=80.0, h=0.01):
    """Rail deflection at x = 0 under a unit load at x (discrete supports), by central differences."""
    EI = track.rail.E * track.rail.second_moment
    s = track.sleeper.spacing
    kseat = track.pad.stiffness * track.ballast.stiffness / (track.pad.stiffness + track.ballast.stiffness)
    n = int(round(span / h)) + 1
    x = -span / 2 + h * np.arange(n)
    main = np.full(n, 6.0); off1 = np.full(n - 1, -4.0); off2 = np.ones(n - 2)
    K = sp.diags([off2, off1, main, off1, off2], [-2, -1, 0, 1, 2], format="lil") * (EI / h ** 3)
    seats = np.flatnonzero(np.abs(np.mod(x + s / 2, s) - s / 2) < h / 2)
    for j in seats:
        K[j, j] += kseat
    e = np.zeros(n)
    i0 = int(np.argmin(np.abs(x)))
    e[i0] = 1.0
    g = spsolve(K.tocsc(), e)        # Maxwell: deflection at 0 under a load at x = deflection at x under a load at 0
    return x, g


def test_static_deflection_of_a_smooth_passage():
    site = w.smooth_site()
    v, cons, fs = 6.0, "MT", 5000.0
    dt, _ = w.model_step(fs)
    run_in, _ = w.passage_timing(v, cons)
    T = (run_in + 6.0) / v                        # until the second axle has passed well
    scn, opts, _ = w.true_scenario(site, v, cons, fs, T, run_in, dt)
    # the references are Euler–Bernoulli beams; an Euler mesh's rotations are light (HRZ lumping),
    # so its explicit step is shorter (the model's own limit is 7.5e-6 s here)
    opts = opts.model_copy(update={"beam": "euler", "dt": 5e-6})
    sim = td.simulate(scn, opts, extra_rail_x=(0.0,))
    wr = sim.series("rail@0.0")
    us = sim.series("sleeper0")
    P = sim.static_load
    xw = sim.wheel_x                              # (n_t, n_wheels)
    x, g = _fd_influence(scn.track)
    ref = (np.interp(xw, x, g, left=0, right=0) * P[None, :]).sum(axis=1)
    i1 = int(round(run_in / v / sim.dt))          # first axle over the sensor
    sel = slice(int(0.3 / sim.dt), len(wr))
    peak = ref[i1]
    assert abs(wr[i1] - peak) / peak < 0.015, (wr[i1], peak)
    assert np.max(np.abs(wr[sel] - ref[sel])) / peak < 0.015
    tr = scn.track
    ratio = tr.pad.stiffness / (tr.pad.stiffness + tr.ballast.stiffness)
    assert abs(us[i1] / wr[i1] - ratio) / ratio < 0.01
    # Winkler closed form (smeared support), docs/references.md [Hetényi 1946]: w = Qβ/(2k)·e^(−βx)(cos βx + sin βx)
    EI = tr.rail.E * tr.rail.second_moment
    kseat = tr.pad.stiffness * tr.ballast.stiffness / (tr.pad.stiffness + tr.ballast.stiffness)
    k = kseat / tr.sleeper.spacing
    beta = (k / (4 * EI)) ** 0.25
    bx = beta * np.abs(xw[i1])
    wink = float(np.sum(P * beta / (2 * k) * np.exp(-bx) * (np.cos(bx) + np.sin(bx))))
    assert abs(wr[i1] - wink) / wink < 0.02, (wr[i1], wink)


def test_survey_recovers_long_waves_suppresses_short_ones():
    for lam, expect, tol in ((5.0, 1.0, 0.02), (0.4, 0.0, 0.02)):
        site = w.smooth_site()
        site.z_rail = 1e-3 * np.sin(2 * math.pi * site.x / lam + 0.3)
        c, mm, info = chain.survey(site, 12345.67, "down", seed=1, chainage_shift=0.4)
        xs = c - info["sensor_chainage_in_survey_m"]
        assert np.allclose(np.diff(c), chain.SURVEY_DX)
        assert np.allclose(np.mod(c / chain.SURVEY_DX, 1.0) * (1 - np.mod(c / chain.SURVEY_DX, 1.0)), 0, atol=1e-6)
        z = -mm * 1e-3                                   # 'down' positive in the file
        A = np.column_stack([np.sin(2 * math.pi * xs / lam + 0.3), np.cos(2 * math.pi * xs / lam + 0.3),
                             np.ones_like(xs), xs])
        coef = np.linalg.lstsq(A, z, rcond=None)[0]
        amp = math.hypot(coef[0], coef[1]) / 1e-3
        assert abs(amp - expect) < tol, (lam, amp)
        assert abs(coef[3] - info["gradient"]) < 2e-5
    assert chain.trolley_response(5.0) > 0.999 and chain.trolley_response(0.4) < 1e-3
    assert abs(chain.trolley_response(1.0) - 0.5) < 1e-6


def test_recording_chain_gain_bandwidth_and_adc():
    fs = 5000.0
    dt, m = w.model_step(fs)
    t = np.arange(int(1.5 / dt)) * dt
    acc = {"sleeper_accel": np.sin(2 * math.pi * 80.0 * t), "rail_accel": np.sin(2 * math.pi * 250.0 * t)}
    rec, _ = chain.record(acc, dt, m, fs, w.Effects(), seed=3, t_crop=0.2)
    tt = 0.2 + np.arange(rec["sleeper_accel"].size) / fs

    def amp(y, f):
        s = slice(int(0.2 * fs), None)               # past the filter's start-up
        return 2 * abs(np.mean(y[s] * np.exp(-2j * math.pi * f * tt[s])))

    assert abs(amp(rec["sleeper_accel"], 80.0) - 1) < 0.005
    assert abs(amp(rec["rail_accel"], 250.0) - 1) < 0.005
    eff = w.Effects(bandwidth={"corner_frequency_hz": 250.0, "order": 3})
    rec2, _ = chain.record(acc, dt, m, fs, eff, seed=3, t_crop=0.2)
    assert abs(amp(rec2["rail_accel"], 250.0) - 1 / math.sqrt(2)) < 0.02
    lsb = 2 * chain.RANGE["sleeper_accel"] / 2 ** chain.ADC_BITS
    q = rec["sleeper_accel"] / lsb
    assert np.allclose(q, np.round(q))
    big = chain.quantise(np.array([1e6, -1e6, 0.3]), 10.0)
    assert big[0] < 10.0 and big[1] == -10.0 and abs(big[2] - 0.3) < 2 * 10.0 / 2 ** 16


def test_record_files_read_back_in_si_and_upward(tmp_path):
    from backend.io import read_measurement
    from .generate import write_record
    fs = 4096.0
    a = {"sleeper_accel": np.linspace(-3, 3, 50), "rail_accel": np.linspace(10, -10, 50)}
    p = tmp_path / "p.csv"
    write_record(p, a, fs, "g", {"sleeper_accel": "up", "rail_accel": "down"})
    assert p.read_text().splitlines()[0] == "time_s,sleeper_accel_g,rail_accel_g"
    recs = {r.channel: r for r in read_measurement(p.read_bytes(), p.name)}
    assert set(recs) == {"sleeper_accel", "rail_accel"}
    assert recs["sleeper_accel"].fs == pytest.approx(fs, rel=1e-4)
    assert np.allclose(recs["sleeper_accel"].data, a["sleeper_accel"], rtol=1e-6, atol=1e-6)
    assert np.allclose(recs["rail_accel"].data, -a["rail_accel"], rtol=1e-6, atol=1e-6)   # stated 'down'


def test_joint_series_in_the_track():
    J = {"spacing_m": 17.3, "offset_m": 4.1, "depth_m": 2e-3, "half_length_m": 0.45}
    s0 = w.make_site(5, w.Effects(), level_offset_db=3.0)
    s1 = w.make_site(5, w.Effects(joints=J), level_offset_db=3.0)
    jp = s1.joint_positions
    assert len(jp) >= 15
    assert np.allclose(np.diff(jp), J["spacing_m"])
    assert np.min(np.abs(jp - J["offset_m"])) < 1e-9
    dz = s1.z_rail - s0.z_rail
    for p in jp:
        i = int(np.argmin(np.abs(s1.x - p)))
        assert dz[i] == pytest.approx(-J["depth_m"], rel=2e-3)
    far = np.min(np.abs(s1.x[:, None] - jp[None, :]), axis=1) > J["half_length_m"]
    assert np.all(dz[far] == 0)


def test_random_rail_follows_its_spectrum():
    s = w.make_site(9, w.Effects(), level_offset_db=4.0)
    lams = [0.0063, 0.02, 0.05, 0.1, 0.25, 1.0]
    got = st.third_octave_levels(s.x, s.z_rail, lams)
    want = [dict(st.ISO3095_LIMIT).get(l, None) for l in lams]
    want[-1] = 15.0 + 20 * math.log10(1.0 / 0.25)       # k^-3 continued: 6 dB per octave
    # 320 m of rail: the 1/3-octave band at 1 m holds ~74 periodogram bins (random level ± 0.5 dB),
    # at short waves thousands; the long-wave roll-off costs 0.04 dB at 1 m
    assert np.allclose(got, np.array(want) + 4.0, atol=1.0), got - np.array(want) - 4.0


def test_flat_impacts_repeat_once_per_wheel_revolution():
    v = 15.0
    eff = w.Effects(flat={"axle": 2, "length_m": 0.05, "phase_m": 0.3})
    site = w.smooth_site(eff)
    r = w.simulate_passage(site, v, "TM", 5000.0, seed=1)
    F = r["force"][:, 2] / r["static_load"][2]
    dt = r["dt"]
    hit = np.flatnonzero((F[1:-1] > 1.3) & (F[1:-1] >= F[:-2]) & (F[1:-1] > F[2:])) + 1
    # one impact per revolution: keep the first peak of each burst
    starts = hit[np.r_[True, np.diff(hit) * dt > 0.02]]
    assert len(starts) >= 4
    period = np.median(np.diff(starts)) * dt
    assert period == pytest.approx(2 * math.pi * r["info"]["wheel_radius"] / v, rel=0.005)
    others = np.delete(r["force"] / r["static_load"][None, :], 2, axis=1)
    # the other wheels run on a smooth rail: they feel the flat only through the rail and the
    # bogie (the neighbour in the bogie 2.45 m away: ~40 % of the flat wheel's overload)
    assert np.max(others) - 1 < 0.5 * (np.max(F) - 1)


def test_mount_resonance_and_loose_sensor():
    dt = 2e-5
    t = np.arange(int(0.5 / dt)) * dt
    f0, z = 400.0, 0.04
    def transmissibility(r):          # base-excited SDOF, |(1 + 2iζr)/(1 − r² + 2iζr)|
        return abs((1 + 2j * z * r) / (1 - r * r + 2j * z * r))

    for f, want in ((f0, transmissibility(1.0)), (f0 / 10, transmissibility(0.1)), (3 * f0, transmissibility(3.0))):
        y = w.mount_filter(np.sin(2 * math.pi * f * t), dt, f0, z)
        s = slice(int(0.3 / dt), None)                          # past the ring-up (τ = 1/(ζω) = 10 ms)
        amp = 2 * abs(np.mean(y[s] * np.exp(-2j * math.pi * f * t[s])))
        assert amp == pytest.approx(want, rel=0.01), (f, amp, want)
    # base-excited transmissibility of the 3 kHz seat at 100 Hz: 1 + (100/3000)² within 0.2 %
    quiet = 5.0 * np.sin(2 * math.pi * 100.0 * t)
    out, info = w.loose_sensor(quiet, dt, threshold_fraction=0.99)  # threshold = max(g, 0.99·5) = g: stays seated
    assert info["lift_fraction"] == 0.0 and info["threshold_m_s2"] == pytest.approx(w.G)
    assert np.max(np.abs(out[5000:])) == pytest.approx(5.0, rel=0.01)
    loud = 40.0 * np.sin(2 * math.pi * 100.0 * t)
    out, info = w.loose_sensor(loud, dt, threshold_fraction=0.5)    # lets go at 20 m/s² downward
    assert info["lift_fraction"] > 0.05      # driven steadily at twice its threshold it chatters most of the time
    assert np.max(np.abs(out)) > 2 * 40.0                          # re-seating impacts


def test_void_is_a_site_property_and_closes_under_load():
    eff = w.Effects(hanging={"gap_fraction": 0.5})
    site = w.smooth_site(eff)
    gaps = [w.true_scenario(site, 20.0, c, 5000.0, 2.0, 16.0, 2e-5)[2] for c in ("TT", "MT")]
    assert gaps[0] == pytest.approx(gaps[1], rel=1e-12)
    assert 0.2e-3 < gaps[0] < 1.0e-3
    # the FE statics (active set): a wheel over the voided sleeper closes the gap, one 10 m away does not
    from solvers.track.model import build_track, build_vehicles
    scn, opts, gap = w.true_scenario(site, 20.0, "MM", 5000.0, 2.0, 16.0, 2e-5)
    geo = td.geometry(scn, opts)
    tm = build_track(scn.track, geo.k_first, geo.k_last, n_e=opts.n_elements_per_span, beam=opts.beam,
                     defects=scn.defects)
    P = float(build_vehicles(scn.train).static_load.max())
    for x, closed in ((0.0, True), (10.0, False)):
        idx, N = tm.rail_shape(np.array([x]))
        rhs = np.zeros(tm.n_dof)
        np.add.at(rhs, idx.ravel(), (N * P).ravel())
        u = td._static_track(tm, rhs)[tm.sleeper_dof[tm.sleeper_index(0)]]
        assert (u > gap) == closed, (x, u, gap)


def test_cases_are_reproducible_and_complete():
    ids = [c.id for c in seeds.CASES]
    assert len(ids) == len(set(ids))
    held = [c for c in seeds.CASES if c.id.startswith("h-")]
    for cause in seeds.CATALOGUE:
        cs = [c for c in held if c.label == cause]
        assert len(cs) >= 3
        assert {c.band for c in cs} == set(seeds.BANDS) and {c.survey for c in cs} == {True, False}
    assert sum(c.label == "none" for c in held) >= 3
    assert sum(c.label == "unexplained" for c in held) >= 3
    assert sum(c.label.startswith("combined:") for c in held) >= 3
    sites = {seeds.draw(c)["site_seed"] for c in held}
    for prefix in [k + "-" for k in seeds.SETS if k not in "th"]:   # the second and later held-out sets
        fresh = [c for c in seeds.CASES if c.id.startswith(prefix)]
        for cause in seeds.CATALOGUE:
            cs = [c for c in fresh if c.label == cause]
            assert {c.band for c in cs} == set(seeds.BANDS) and {c.survey for c in cs} == {True, False}
        assert {c.label for c in fresh} >= {"none", "unexplained"}
        assert sum(c.label.startswith("combined:") for c in fresh) == 3
        own = {seeds.draw(c)["site_seed"] for c in fresh}
        assert not own & sites, f"{prefix} shares a site with an earlier held-out set"
        sites |= own
    for c in seeds.CASES[:20]:
        assert seeds.draw(c) == seeds.draw(seeds.BY_ID[c.id])
        v = seeds.draw(c)["true_speeds"]
        assert all(5.0 <= x <= 40.0 for x in v)


@pytest.mark.slow
def test_generated_case_is_a_campaign(tmp_path, monkeypatch):
    """One case end to end: files readable by the backend readers, cli_args builds the command."""
    import importlib
    import sys
    from pathlib import Path
    from backend.io import read_measurement, read_profile
    monkeypatch.setenv("TRACKVIB_WORLD2_CACHE", str(tmp_path))
    from . import generate
    case = seeds.BY_ID["t-corrugation-2"]
    d = generate.generate_case(case)
    cj = json.loads((d / "case.json").read_text())
    truth = json.loads((d / "truth.json").read_text())
    assert truth["label"] == "corrugation" and "corrugation" in truth["parameters"]
    for p in cj["passages"]:
        recs = read_measurement((d / p["file"]).read_bytes(), p["file"])
        assert {r.channel for r in recs} == {"sleeper_accel", "rail_accel"}
        assert 2.0 < recs[0].data.size / recs[0].fs < 6.0
        assert p["survey"] is not None
        prof = read_profile((d / p["survey"]["file"]).read_bytes(), p["survey"]["file"])
        assert np.allclose(np.diff(prof.position), 0.25)
        assert prof.position[0] < p["survey"]["datum_m"] < prof.position[-1]
    sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
    bench = importlib.import_module("bench_diagnosis_world2")
    args = bench.cli_args(d, tmp_path / "out", "current")
    assert args[:2] == ["trackvib", "diagnose"] and args.count("--speed") == 2
    assert "--profile" in args and (tmp_path / "out" / "profile_p1_relative.csv").is_file()
    args2 = bench.cli_args(d, tmp_path / "out2", "survey")
    assert args2.count("--survey") == 2 and args2.count("--survey-datum") == 2
