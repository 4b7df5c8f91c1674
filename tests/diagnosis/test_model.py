"""Unit tests of the diagnosis surrogate (solvers/diagnosis/model.py) and its helpers.

References: docs/references.md (Winkler beam u0 = Pβ/2k, wheel-flat depth ℓ²/16R), the
Butterworth magnitude |H(fc)| = 1/√2, and the resonant factor 1 + g ω²/(ω_r² − ω² + 2iζω_rω)
evaluated at ω_r.
"""
from __future__ import annotations

import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import truth_world as tw  # noqa: E402

from solvers.diagnosis import model as M  # noqa: E402


@pytest.fixture(scope="module")
def p():
    """World 1's nominal site with the Timoshenko rail (the tests that need an Euler rail make
    one with kGA = inf, ρI = 0, which is what params_from's default 'euler' builds)."""
    return M.params_from(tw.nominal_scenario(), "timoshenko")


def test_params_from_builds_the_chosen_rail():
    """'euler' (default): no shear; 'timoshenko': κGA and ρI of the scenario's rail; anything
    else: a clear error naming the choices."""
    scn = tw.nominal_scenario()
    pe, pt = M.params_from(scn), M.params_from(scn, "timoshenko")
    r = scn.track.rail
    assert math.isinf(pe.kGA) and pe.rhoI == 0.0
    assert pt.kGA == pytest.approx(r.shear_coefficient * r.G * r.area) and pt.rhoI == pytest.approx(r.density * r.second_moment)
    with pytest.raises(ValueError, match="euler"):
        M.params_from(scn, "rayleigh")


def _passage(n=3000, fs=4096.0, speed=20.0):
    return M.Passage(fs=fs, n=n, t0=0.0, speed=speed, t_first=0.3)


def test_static_receptance_is_winkler(p):
    """ω → 0, Euler rail (no shear): α_R = β/(2k) with k the series pad–ballast stiffness per
    metre (docs/references.md [Hetényi 1946])."""
    pe = replace(p, kGA=math.inf, rhoI=0.0)
    alpha, lam, rho = M.track_terms(pe, np.array([0.0]), M.Extension())
    k = p.k_p * p.k_b / (p.k_p + p.k_b) / p.s
    beta = (k / (4 * p.EI)) ** 0.25
    assert abs(alpha[0].real / (beta / (2 * k)) - 1) < 1e-12
    assert abs(rho[0].real - p.k_p / (p.k_p + p.k_b)) < 1e-12


def _timoshenko_by_wavenumber(p, f, x):
    """w(x)/F of the Timoshenko rail on the smeared support by the inverse Fourier transform in
    the wavenumber k — an independent route to :func:`M.timoshenko_waves`: with w, θ ∝ e^{ikx},
    the rotation equation gives Θ = ikG_s W/(EIk² + G_s − ρIω²), and the force balance
    W(k) = F / [G_s k² (EIk² − ρIω²)/(EIk² + G_s − ρIω²) + κ̃(ω)], w(x) = (1/π)∫₀^∞ W cos kx dk."""
    from scipy.integrate import quad
    w = 2 * np.pi * f
    kap = complex(M._support(p, np.array([w]), M.Extension())[0][0])
    G, EI, rI = p.kGA, p.EI, p.rhoI * w * w

    def W(k):
        k2 = np.asarray(k, float) ** 2
        return 1.0 / (G * k2 * (EI * k2 - rI) / (EI * k2 + G - rI) + kap)

    kw = dict(limit=400, epsabs=0.0, epsrel=1e-10)
    if x == 0:
        re = quad(lambda k: W(k).real, 0, np.inf, **kw)[0]
        im = quad(lambda k: W(k).imag, 0, np.inf, **kw)[0]
    else:
        # trapezoid (quad's cosine weight lost the integral here): 2e-4 /m steps to 400 /m, where
        # the waves are, then 1e-2 /m to 2e4 /m; W falls as 1/(G_s k²) (shear), so what is left
        # beyond, ~1/(G_s k² x), is ~1e-17 m/N
        re = im = 0.0
        for k in (np.linspace(0.0, 400.0, 2_000_001), np.linspace(400.0, 2.0e4, 1_960_001)):
            v = W(k) * np.cos(k * x)
            re, im = re + np.trapezoid(v.real, k), im + np.trapezoid(v.imag, k)
    return complex(re, im) / np.pi


@pytest.mark.parametrize("f", [0.0, 48.0, 300.0, 1000.0])
def test_timoshenko_rail_matches_the_wavenumber_integral(p, f):
    """Point receptance and the transfer to 0.6 and 1.3 m of the Timoshenko rail (shear κGA and
    rotary inertia ρI of the scenario's rail) on the smeared support against the inverse Fourier
    transform of its wavenumber-domain dynamic stiffness (_timoshenko_by_wavenumber). Tolerances:
    1e-6 at x = 0 (adaptive quadrature to ∞, relative 1e-10), 1e-5 of the point value for the
    transfers (trapezoid to 2e4 /m: step and tail errors ~1e-7)."""
    assert math.isfinite(p.kGA) and p.rhoI > 0
    w = np.array([2 * np.pi * f])
    alpha, _, _ = M.track_terms(p, w, M.Extension())
    ref0 = _timoshenko_by_wavenumber(p, f, 0.0)
    assert abs(alpha[0] / ref0 - 1) < 1e-6
    for x in (0.6, 1.3):
        got = alpha[0] * M.rail_shape(p, w, M.Extension(), x)[0]
        assert abs(got - _timoshenko_by_wavenumber(p, f, x)) < 1e-5 * abs(ref0)


def test_timoshenko_rail_has_the_euler_limit(p):
    """κGA → ∞, ρI → 0: the Timoshenko terms reduce to the Euler beam's α = 1/(8EIλ³) and
    N = e^{−λx}(cos λx + sin λx) (round-off of the quadratic's roots: 1e-7)."""
    w = 2 * np.pi * np.array([0.0, 50.0, 400.0, 1500.0])
    pe, pb = replace(p, kGA=math.inf, rhoI=0.0), replace(p, kGA=1e17, rhoI=0.0)
    ae, lam, _ = M.track_terms(pe, w, M.Extension())
    ab, _, _ = M.track_terms(pb, w, M.Extension())
    assert np.max(np.abs(ab / ae - 1)) < 1e-7
    for x in (0.0, 0.6, 2.0):
        assert np.max(np.abs(M.rail_shape(pb, w, M.Extension(), x) - M.shape(lam, x))) < 1e-7


def test_shear_softens_the_rail_as_the_fe_track_does(p):
    """The shear of the rail (κ = 0.4, scenario default) makes the static receptance larger than
    the Euler beam's by the closed-form factor (γ₁γ₂ + k/κGA)(β(1+i) + β(1−i)) / (2β²(γ₁ + γ₂))
    — for UIC 60 on these pads ~4 %: a ballast factor fitted with an Euler surrogate to a real
    (Timoshenko) rail comes out ~10 % low (docs/diagnosis.md)."""
    pe = replace(p, kGA=math.inf, rhoI=0.0)
    at = M.track_terms(p, np.array([0.0]), M.Extension())[0][0].real
    ae = M.track_terms(pe, np.array([0.0]), M.Extension())[0][0].real
    assert 1.01 < at / ae < 1.10


def test_shape_is_one_at_the_load_and_decays(p):
    _, lam, _ = M.track_terms(p, np.array([2 * np.pi * 100.0]), M.Extension())
    N = M.shape(lam[0], np.array([0.0, 1.0, 5.0]))
    assert abs(N[0] - 1) < 1e-12
    assert abs(N[2]) < abs(N[1]) < 1
    Nt = M.rail_shape(p, np.array([2 * np.pi * 100.0]), M.Extension(), np.array([0.0, 1.0, 5.0]))
    assert abs(Nt[0] - 1) < 1e-12
    assert abs(Nt[2]) < abs(Nt[1]) < 1


def test_flat_depth_and_extent(p):
    L = 0.05
    s = np.linspace(-0.01, 0.06, 7001)
    z = M.flat_profile(s, L, p.R)
    assert abs(-z.min() - L ** 2 / (16 * p.R)) < 1e-9
    assert np.all(z[(s < 0) | (s >= L)] == 0)


def test_nominal_extension_is_the_baseline_and_defects_add_linearly(p):
    fw = M.Forward(p, _passage())
    a0 = fw.run(M.Extension())
    j = ((0.5, 1e-3, 0.4),)
    c = ((0.06, 2e-5, 0.3),)
    aj = fw.run(M.Extension(joints=j)) - a0
    ac = fw.run(M.Extension(corrugation=c)) - a0
    ajc = fw.run(M.Extension(joints=j, corrugation=c)) - a0
    # 1e-5: the band signals are single precision (rounding ~1e-7 of the peak, measured 1.5e-7);
    # a superposition error (a defect not linear in the model) is O(1)
    assert np.max(np.abs(ajc - aj - ac)) < 1e-5 * np.max(np.abs(ajc))
    assert np.max(np.abs(aj)) > 0.1          # a 1 mm dip is felt [m/s²]


def test_joint_series_is_the_sum_of_its_dips(p):
    """A series (position, depth, half-length, spacing) is the same dip at position + jL over
    the reach of the record (the track the wheels cover on the extended record, no more), and
    its response is the sum of the single dips' (the model is linear in the irregularity);
    without a spacing it is the single dip. A 2.5 m spacing, so that neighbours are felt."""
    pa = _passage(n=4096, speed=20.0)
    fw = M.Forward(p, pa)
    a0 = fw.run(M.Extension())
    X = pa.sensor_x + fw._geometry(M.Extension())["x0e"]
    ser = (0.7, 1e-3, 0.4, 2.5)
    xj = M.joint_positions(ser, X)
    assert np.allclose(np.diff(xj), 2.5) and np.any(np.isclose(xj, 0.7))
    assert xj[0] - 0.4 <= X.min() + 2.5 and xj[0] + 0.4 >= X.min()        # first dip touches the reach
    assert xj[-1] + 0.4 >= X.max() - 2.5 and xj[-1] - 0.4 <= X.max()
    r_ser = M.irregularity(p, pa, M.Extension(joints=(ser,)), X, 0)
    r_sum = sum(M.irregularity(p, pa, M.Extension(joints=((x, 1e-3, 0.4),)), X, 0) for x in xj)
    assert np.allclose(r_ser, r_sum, rtol=0, atol=1e-15)
    a_ser = fw.run(M.Extension(joints=(ser,))) - a0
    a_sum = sum(fw.run(M.Extension(joints=((x, 1e-3, 0.4),))) - a0 for x in xj)
    assert np.max(np.abs(a_ser - a_sum)) < 1e-5 * np.max(np.abs(a_ser))
    one = fw.run(M.Extension(joints=((0.7, 1e-3, 0.4),))) - a0
    assert np.max(np.abs(a_ser - one)) > 0.1 * np.max(np.abs(a_ser))      # the neighbours are felt
    assert np.array_equal(fw.run(M.Extension(joints=((0.7, 1e-3, 0.4, 0.0),))) - a0, one)


def test_sensor_chain_corner_is_minus_3db(p):
    fs, n = 4096.0, 8192
    t = np.arange(n) / fs
    fc = 128.0                                # exactly on an FFT bin
    x = np.sin(2 * np.pi * fc * t)
    y = M._chain(x, fs, M.Extension(sensor_fc=fc, sensor_order=3))
    assert abs(np.std(y) / np.std(x) - 1 / math.sqrt(2)) < 1e-6


def test_resonance_factor_at_its_frequency(p):
    fs, n = 4096.0, 8192
    t = np.arange(n) / fs
    fr, ze, g = 256.0, 0.05, 0.4
    x = np.sin(2 * np.pi * fr * t)
    y = M._chain(x, fs, M.Extension(resonance=(fr, ze, g)))
    assert abs(np.std(y) / np.std(x) - abs(1 + g / (2j * ze))) < 1e-6


def test_speed_stretches_axle_timing(p):
    """Quasi-static peaks follow t_k = t_first + d_k / v: a faster train brings the last axle sooner."""
    pa = replace(_passage(n=8000), location="rail")
    fw = M.Forward(p, pa)
    g1 = fw._geometry(M.Extension())
    g2 = fw._geometry(M.Extension(speed=22.0))
    t = fw.t
    last = len(p.axles) - 1
    t1 = t[np.argmin(np.abs(g1["x"][last]))]
    t2 = t[np.argmin(np.abs(g2["x"][last]))]
    assert abs(t1 - (0.3 + p.axles[-1] / 20.0)) < 1 / pa.fs
    assert abs(t2 - (0.3 + p.axles[-1] / 22.0)) < 1 / pa.fs


@pytest.mark.parametrize("rail, tol", [("euler", 0.01), ("timoshenko", 0.015)])
def test_voided_seat_receptance_matches_the_fe_influence_lines(p, rail, tol):
    """α_v = α_R/(1 − D α_R) (the seat's support removed from the smeared rail) against the
    static FE: the voided seat deflects w_void(0)/w_nom(0) times more (1.63 here, Euler rail).
    Removing a point spring from a smeared beam is an approximation: measured 0.2 % off with the
    Euler rail (tolerance 1 %) and 1.03 % with the Timoshenko rail, whose shear adds local
    flexibility at the load (1.70 against the FE's 1.68; tolerance 1.5 %)."""
    if rail == "euler":
        p = replace(p, kGA=math.inf, rhoI=0.0)
    x, wv, wn = M.void_influence(p)
    i0 = np.argmin(np.abs(x))
    Kq, a_v, Kp, rho = M._hanging_terms(p, np.array([0.0]), M.Extension())
    alpha, _, _ = M.track_terms(p, np.array([0.0]), M.Extension())
    assert abs((a_v[0].real / alpha[0].real) / (wv[i0] / wn[i0]) - 1) < tol


def test_contact_loop_reproduces_the_linear_limit(p):
    """Always in contact (sleeper preloaded past the gap), the sample-by-sample contact solves
    the linear supported sleeper U_s = U_h/(1 + K_b H) of the frequency domain."""
    fs, n = 4096.0, 16384
    rng = np.random.default_rng(0)
    ramp = np.ones(n) * 1e-4
    ramp[:1000] = 0.5 * (1 - np.cos(np.pi * np.arange(1000) / 1000)) * 1e-4
    ramp[-1500:] = 0.5 * (1 + np.cos(np.pi * np.arange(1500) / 1500)) * 1e-4
    u = ramp + 0.3e-6 * np.convolve(rng.standard_normal(n), np.hanning(20), "same")
    u[:200] = 0.0
    u[-200:] = 0.0
    w = 2 * np.pi * np.fft.rfftfreq(n, 1 / fs)
    Kq, _, _, _ = M._hanging_terms(p, w, M.Extension())
    H = 1 / (Kq - w ** 2 * p.m_s)
    U = np.fft.rfft(u)
    F = M._contact_loop(u, np.fft.irfft(1j * w * U, n), np.fft.irfft(H, n)[:1024],
                        np.fft.irfft(1j * w * H, n)[:1024], -1e-9, p.k_b, p.c_b)
    assert np.all(F[300:-300] > 0)
    a_loop = np.fft.irfft(w ** 2 * (U - H * np.fft.rfft(F)), n)
    a_lin = np.fft.irfft(w ** 2 * U / (1 + (p.k_b + 1j * w * p.c_b) * H), n)
    s = slice(2000, 12000)
    assert np.std(a_loop[s] - a_lin[s]) < 0.01 * np.std(a_lin[s])


def test_hanging_sleeper_free_limit_follows_the_voided_seat(p):
    """A gap no wheel closes: the sleeper hangs on its pad and follows the voided seat, whose
    static deflection is the FE influence line Q·Σ w_void(x_k(t)) (1.63× the nominal rail
    seat's, 2.3× the nominal sleeper's). Slow train, quasi-static band (< 6 Hz): the model's
    acceleration is −d²/dt² of that line."""
    from scipy import signal
    pa = _passage(n=16000, speed=8.0)
    fw = M.Forward(p, pa)
    a_free = fw.run(M.Extension(hanging=(0, 5e-3, 1.0)))
    g = fw._geometry(M.Extension())
    x, wv, wn = M.void_influence(p)
    u = sum(p.Q * np.interp(xk, x, wv, left=0.0, right=0.0) for xk in g["x"])[:pa.n]
    a_ref = -np.gradient(np.gradient(u, 1 / pa.fs), 1 / pa.fs)
    sos = signal.butter(4, 6.0, fs=pa.fs, output="sos")
    lo_m, lo_r = signal.sosfiltfilt(sos, a_free), signal.sosfiltfilt(sos, a_ref)
    s = slice(1000, pa.n - 1000)
    assert np.std(lo_m[s] - lo_r[s]) < 0.05 * np.std(lo_r[s])
    # and the supported sleeper moves 2.3× less quasi-statically
    lo_n = signal.sosfiltfilt(sos, fw.run(M.Extension()))
    assert 2.0 < np.std(lo_r[s]) / np.std(lo_n[s]) < 2.6
    # a rail sensor over the voided seat: statically the rail and the hanging sleeper move together
    fr = M.Forward(p, replace(pa, location="rail"))
    lo_rail = signal.sosfiltfilt(sos, fr.run(M.Extension(hanging=(0, 5e-3, 1.0))))
    assert np.std(lo_rail[s] - lo_r[s]) < 0.05 * np.std(lo_r[s])


def test_white_roughness_has_the_stated_psd(p):
    """The white roughness behind random_run has one-sided PSD S_WHITE up to the wavenumber of
    the record's Nyquist frequency, κ_N = fs/2v, and nothing above. Welch estimate over 16
    realisations (~600 averaged segments): scatter ~0.2 dB; tolerance 0.5 dB. A factor-2 error
    (one- vs two-sided PSD) is 3 dB; an unfiltered white sequence folds 4× the PSD into the band.

    (This replaces a check against a sinusoid's response energy: with several wheels on the
    same rail the band power of a passage carries the axle comb's cross terms, which scatter
    by ±1.5 dB between realisations; the scale is checked here on the roughness and the
    linear response below.)"""
    from scipy import signal
    fs, v = 4096.0, 18.0
    fw = M.Forward(p, M.Passage(fs=fs, n=int(3 * fs), t0=0.0, speed=v, t_first=0.5))
    S = []
    for k in range(16):
        X, r = fw.white_roughness(M.Extension(), 100 + k)
        dx = X[1] - X[0]
        kap, Pk = signal.welch(r, fs=1 / dx, nperseg=512)
        S.append(Pk)
    S = np.mean(S, axis=0)
    k_n = fs / (2 * v)
    inside = (kap > 0.1 * k_n) & (kap < 0.8 * k_n)
    assert abs(10 * np.log10(np.mean(S[inside]) / M.S_WHITE)) < 0.5
    assert np.all(S[kap > 1.2 * k_n] < 0.01 * M.S_WHITE)


def test_rail_fixed_response_is_the_per_wheel_sum(p):
    """The axle comb (one wheel's response, delayed by d_k/v for every axle) equals the sum of
    the wheels' responses computed one by one on the same rail (the model's definition,
    a(t) = Σ_k Σ_b Re{N(x_k(t), ω_b) z_bk(t)}). Tolerance 3e-3 of the RMS (measured 1.4e-3):
    the comb's fractional delays are band-limited (FFT) interpolations of N·z, whose kink at
    x = 0 (N depends on |x|) is not band-limited, while the per-wheel path interpolates N
    linearly at the exact positions; a missing or wrong axle delay is an O(1) error. The per-wheel sum
    tapers every wheel's irregularity at the record's start, the comb only at the extended
    record's start: compared away from the record's first and last 0.1 s (the 0.05 s taper
    and the track's memory), where the two differ by design.""" 
    fs, v = 4096.0, 18.0
    pa = M.Passage(fs=fs, n=int(3 * fs), t0=0.0, speed=v, t_first=0.5, sensor_x=1.3)
    fw = M.Forward(p, pa)
    e = M.Extension()
    g = fw._geometry(e)
    rng = np.random.default_rng(7)
    xx = np.linspace(-200, 200, 200001)
    zz = np.convolve(rng.standard_normal(xx.size), np.hanning(41) / 20, mode="same") * 1e-5
    comb = fw._comb_response(g, fw._rail_spectrum(g, np.interp(pa.sensor_x + g["x0e"], xx, zz)))
    each = np.zeros(fw.pad)
    H = fw._filter(fw.f, e)
    for k in range(len(p.axles)):
        r = np.interp(pa.sensor_x + g["x"][k], xx, zz)
        r = (r - r[:pa.n].mean()) * fw.taper
        each += fw._spatial(np.fft.rfft(r) * H, fw._wheel_W(g, k), fw.B, fw.pad)
    w = slice(int(0.1 * fs), pa.n - int(0.1 * fs))
    assert np.std(comb[w] - each[w]) < 3e-3 * np.std(each[w])


def test_shaped_roughness_scales_the_response(p):
    """random_run with shape √(S/S_w) = 10 everywhere is 10× the white response (linearity)."""
    pa = _passage()
    fw = M.Forward(p, pa)
    a1 = fw.random_run(M.Extension(), 3)
    a10 = fw.random_run(M.Extension(), 3, np.full(fw.f.size, 10.0))
    # single-precision band signals: rounding ~1e-7 (a wrong scaling would be O(1))
    assert np.allclose(a10, 10 * a1, rtol=1e-5, atol=1e-6 * np.max(np.abs(a10)))


#: Banded against full-rate band signals, relative RMS. Measured (5.12 kHz, 8 axles, 5–60 m/s):
#: comb path 0.96–2.1e-3, set by the spatial-factor table's cut at x_cut (N of the 1.6 kHz band
#: still 12 % there: a jump the window's margin cannot carry; without the cut it is 0.7–9e-4);
#: per-wheel path 0.3–3.6e-4. Tolerances about twice that. For scale: band-passed as a
#: diagnosis compares them, old and new differ by ≤ 5e-3 of a random-roughness run's RMS
#: (0.04 dB in a band level; the spectral misfit's Huber scale is 3 dB) and ≤ 1.5e-3 of a
#: joint's or a flat's response; the half-octave bands themselves cost RMSD 0.23 vs the truth.
BANDED_TOL = 5e-3
BANDED_TOL_WHEEL = 1e-3


@pytest.mark.parametrize("rail", ["euler", "timoshenko"])
@pytest.mark.parametrize("speed", [5.0, 20.0, 40.0, 60.0])
def test_banded_spatial_factor_matches_the_full_rate_one(p, speed, rail):
    """The band signals at their own rates (model._spatial_banded, what the forward model
    runs) against every band at the full rate (Forward._spatial, the model's definition):
    the same Σ_b Re{N(x_k(t), ω_b) z_b(t)} up to the product's spectrum beyond the window's
    margin (BAND_MARGIN_C spatial bandwidths v|λ_b|/2π), which folds back. Both paths, on the
    record sampled as a diagnosis samples it (5.12 kHz, eight axles): the rail-fixed comb with
    a white roughness and a dip (all bands, an impulse), the per-wheel path with a flat.
    Tolerances BANDED_TOL, BANDED_TOL_WHEEL of the RMS: see their comment."""
    fs = 5120.0
    tol, tol_w = BANDED_TOL, BANDED_TOL_WHEEL
    if rail == "euler":
        p = replace(p, kGA=math.inf, rhoI=0.0)
    p8 = replace(p, axles=(0.0, 2.5, 14.0, 16.5, 20.0, 22.5, 34.0, 36.5))
    pa = M.Passage(fs=fs, n=int((36.5 / speed + 1.5) * fs), t0=0.0, speed=speed, t_first=0.75, sensor_x=0.4)
    fw = M.Forward(p8, pa)
    e = M.Extension()
    g = fw._geometry(e)
    # rail-fixed path: white roughness + a 1 mm dip at the sensor
    G = fw.white_spectrum(e, 11) + fw._rail_spectrum(g, M.irregularity(p8, pa, M.Extension(joints=((0.4, 1e-3, 0.3),)), pa.sensor_x + g["x0e"], 0))
    banded = fw._comb_response(g, G)
    y0 = fw._spatial(G, fw._table(g["T"], g["dx"], g["x0e"]), g["B_e"], g["pad_e"])
    full = np.fft.irfft(np.fft.rfft(y0) * g["comb"], g["pad_e"])[g["m0"]:g["m0"] + fw.pad]
    err = np.std(banded[:pa.n] - full[:pa.n]) / np.std(full[:pa.n])
    assert err < tol, err
    # per-wheel path: a 50 mm flat on wheel 2
    bare = replace(pa, profile_x=None)
    r = M.irregularity(p8, bare, M.Extension(flats=((2, 0.05, 0.7),)), pa.sensor_x + g["x"][2], 2)
    r = (r - np.mean(r[:pa.n])) * fw.taper
    Gk = np.fft.rfft(r) * fw._record_H(g)
    full_k = fw._spatial(Gk, fw._wheel_W(g, 2), fw.B, fw.pad)
    banded_k = np.fft.irfft(M._spatial_banded(Gk, fw._wheel_W_banded(g, 2), fw._wheel_plan(g), fw.pad), fw.pad)
    err_k = np.std(banded_k[:pa.n] - full_k[:pa.n]) / np.std(full_k[:pa.n])
    assert err_k < tol_w, err_k


def test_compiled_contact_loop_is_the_python_loop(p):
    """The voided sleeper's contact loop runs compiled (numba); the compiled kernel gives the
    plain-Python loop's numbers bit for bit (no fast-math: the same operations, same order)."""
    rng = np.random.default_rng(5)
    n, L = 3000, 200
    u = 1e-4 * np.sin(np.arange(n) / 150.0) + 1e-6 * rng.standard_normal(n)
    v = np.gradient(u) * 4096
    kern = 1e-9 * np.exp(-np.arange(L) / 40.0)
    kernv = np.gradient(kern) * 4096
    start = int(np.flatnonzero(u > 0.5e-4)[0])
    args = (u, v, kern, kernv, 0.5e-4, p.k_b, p.c_b, start)
    F_py = M._contact_kernel(*args)
    assert np.count_nonzero(F_py) > 100            # the contact closes and opens
    assert np.array_equal(M._compiled_contact_kernel()(*args), F_py)


# --------------------------------------------------------------------------- cost (caches)
def test_direct_pocketfft_calls_equal_scipy_fft():
    """The band signals' transforms call scipy's pocketfft directly (model._ifft_inplace,
    _fft_inplace: scipy.fft's dispatch cost as much as the small transforms): the same numbers
    as scipy.fft.ifft / fft, bit for bit, in single and double precision, at the window
    lengths next_fast_len gives and at a prime."""
    from scipy import fft as sp_fft
    rng = np.random.default_rng(3)
    for n in (7, 396, 432, 6600, 25200):
        for dt in (np.complex64, np.complex128):
            z = (rng.standard_normal(n) + 1j * rng.standard_normal(n)).astype(dt)
            a, b = sp_fft.ifft(z.copy()), M._ifft_inplace(z.copy())
            c, d = sp_fft.fft(z.copy()), M._fft_inplace(z.copy())
            assert a.dtype == b.dtype == c.dtype == d.dtype == dt
            assert np.array_equal(a, b) and np.array_equal(c, d)


def test_cached_geometry_parts_give_the_numbers_of_a_fresh_model(p, monkeypatch):
    """The geometry is cached in parts (kinematics; track factors; contact filter) with
    least-recently-used bounds, and the base irregularity's, the white roughness's and the
    static shapes' spectra are reused across factors: after scans that fill and overflow those
    caches (an unsprung-mass scan, a damping scan, a ballast scan, speeds), every run — base,
    defect, flat, voided sleeper, white and shaped roughness — equals, bit for bit, the same
    run on a Forward that never computed anything else (the bounds made small here, so that
    the scans overflow them)."""
    monkeypatch.setattr(M, "GEOMETRY_CACHE", 4)
    monkeypatch.setattr(M, "BASE_CACHE", 6)
    p8 = replace(p, axles=(0.0, 2.5, 14.0, 16.5))
    px = np.arange(-60.0, 60.0, 0.25)
    pa = M.Passage(fs=4096.0, n=5000, t0=0.0, speed=20.0, t_first=0.5, sensor_x=0.3,
                   profile_x=px, profile_z=1e-4 * np.sin(1.3 * px))
    warm = M.Forward(p8, pa)
    for k in range(M.GEOMETRY_CACHE + 3):
        for e in (M.Extension(unsprung_factor=0.8 + 0.01 * k), M.Extension(damping_factor=0.5 + 0.05 * k),
                  M.Extension(ballast_factor=0.7 + 0.02 * k, unsprung_factor=1.1)):
            warm.run(e)
            warm.random_run(e, 7001)
        warm.run(M.Extension(flats=((1, 0.05, 0.3),), unsprung_factor=0.8 + 0.01 * k))
    shape = np.linspace(0.5, 2.0, warm.f.size)
    checks = [M.Extension(unsprung_factor=0.85), M.Extension(damping_factor=0.9, unsprung_factor=1.2),
              M.Extension(ballast_factor=0.72, unsprung_factor=1.1, corrugation=((0.05, 1e-5, 0.2),)),
              M.Extension(flats=((1, 0.05, 0.3),), unsprung_factor=0.9),
              M.Extension(hanging=(0, 2e-4, 0.0), damping_factor=1.5), M.Extension(speed=21.0)]
    for e in checks:
        fresh = M.Forward(p8, pa)
        assert np.array_equal(warm.run(e), fresh.run(e)), e
        assert np.array_equal(warm.random_run(e, 7001), fresh.random_run(e, 7001)), e
        assert np.array_equal(warm.random_run(e, 7002, shape), fresh.random_run(e, 7002, shape)), e
    assert max(len(warm._geo), len(warm._geo_track), len(warm._geo_kin)) <= M.GEOMETRY_CACHE
    assert len(warm._base) <= M.BASE_CACHE


def test_lru_cache_keeps_the_recently_used():
    c: dict = {}
    for k in range(5):
        M._lru_put(c, k, str(k), 3)
    assert list(c) == [2, 3, 4]
    assert M._lru_get(c, 2) == "2" and M._lru_get(c, 9) is None
    M._lru_put(c, 5, "5", 3)
    assert list(c) == [4, 2, 5]
