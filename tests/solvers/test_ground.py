"""Tests of the layered plane-strain ground model (solvers.ground; paper 000 eqs 1–23).

References are named in each test; the derivation is docs/ground_model.md.
"""
import numpy as np
import pytest

from solvers.ground import (Beam, Layer, attenuation, beam_dynamic_stiffness, beam_per_width,
                            equivalent_layer_thickness, halfspace_stiffness, layer_from_young,
                            moving_load_response, stiffness_matrix_response,
                            winkler_beam_response)
from solvers.ground.closed_forms import (cole_huth_factor, cole_huth_periodic_displacement,
                                         rayleigh_speed_ratio, winkler_static_deflection)


# ----------------------------------------------------------------- fixtures
def track_layers(damped=True):
    """A five-layer track of the paper-000 kind (pad, sleeper, ballast, ground 1, ground 2)."""
    ms = (4.5e5, 4.0e5, 5.25e5, 2e4, 2e4) if damped else (0,) * 5
    return [layer_from_young(0.01, 100e6, 0.3, 1000.0, 0.0, ms[0]),
            layer_from_young(0.15, 10e9, 0.3, 800.0, 0.0, ms[1]),
            layer_from_young(0.3, 150e6, 0.3, 1700.0, 0.0, ms[2]),
            layer_from_young(2.0, 60e6, 0.35, 1800.0, 0.0, ms[3]),
            layer_from_young(np.inf, 100e6, 0.35, 1900.0, 0.0, ms[4])]


BEAM = beam_per_width(210e9 * 1.606e-5, 0.4 * 81e9 * 5.7e-3, 45.0, 7850 * 1.606e-5, width=2.0)


def paper_global_solve(k, w, layers, z, beam=None, surface="free", component="z"):
    """Independent reference: the paper's own formulation (eqs 16, 21–23) as one dense system.

    φ_j = A1 e^{R_L z} + A2 e^{−R_L z}, ψ_j = A3 e^{R_T z} + A4 e^{−R_T z} in global z,
    continuity of u, v, σ_zz, σ_xz at every interface, no growing terms in the half-space
    (eq 16s), and at z = 0: σ_zz − K_b v = −1 (beam, unit load) and σ_xz = 0 ("free") or
    u = 0 ("bonded", eq 16a). Exponentials in global z overflow for large k·z, so this is
    only usable for moderate k·Σh: exactly the weakness the stable recursion removes.
    """
    n = len(layers)
    tops = np.concatenate([[0.0], np.cumsum([L.thickness for L in layers[:-1]])])

    def fields(j, zz):
        L = layers[j]
        lam = L.lam + 1j * w * L.lam_star
        mu = L.mu + 1j * w * L.mu_star
        RL = np.sqrt(k * k - L.rho * w * w / (lam + 2 * mu))
        RT = np.sqrt(k * k - L.rho * w * w / mu)
        ep, em = np.exp(RL * zz), np.exp(-RL * zz)
        tp, tm = np.exp(RT * zz), np.exp(-RT * zz)
        ik = 1j * k
        C1 = (lam + 2 * mu) * RL ** 2 - lam * k ** 2       # eq 23 with the square on k
        # rows: u, v, σ_zz, σ_xz; columns A1..A4 (∂x → −ik)
        return np.array([
            [-ik * ep, -ik * em, RT * tp, -RT * tm],
            [RL * ep, -RL * em, ik * tp, ik * tm],
            [C1 * ep, C1 * em, 2 * ik * mu * RT * tp, -2 * ik * mu * RT * tm],
            [-2 * ik * mu * RL * ep, 2 * ik * mu * RL * em, mu * (RT ** 2 + k ** 2) * tp,
             mu * (RT ** 2 + k ** 2) * tm]])

    cols = [slice(4 * j, 4 * j + 4) for j in range(n - 1)] + [slice(4 * (n - 1), 4 * n)]
    M = np.zeros((4 * n, 4 * n), complex)
    rhs = np.zeros(4 * n, complex)
    F0 = fields(0, 0.0)
    Kb = complex(beam_dynamic_stiffness(k, w, beam))
    M[0, cols[0]] = F0[2] - Kb * F0[1]
    rhs[0] = -1.0
    M[1, cols[0]] = F0[3] if surface == "free" else F0[0]
    r = 2
    for j in range(n - 1):
        zi = tops[j + 1]
        M[r:r + 4, cols[j]] = fields(j, zi)
        M[r:r + 4, cols[j + 1]] = -fields(j + 1, zi)
        r += 4
    # half-space: A1 = A3 = 0 (no growing terms)
    M[r, 4 * (n - 1)] = 1.0
    M[r + 1, 4 * (n - 1) + 2] = 1.0
    A = np.linalg.solve(M, rhs)
    j = int(np.searchsorted(tops, z, side="right") - 1)
    return (fields(j, z) @ A[cols[j]])[1 if component == "z" else 0]


# -------------------------------------------------- the layered solution itself
@pytest.mark.parametrize("surface", ["free", "bonded"])
@pytest.mark.parametrize("component", ["z", "x"])
def test_matches_paper_global_formulation(surface, component):
    """Stable recursion = paper 000 eqs 16/21–23 solved as one dense system (independent)."""
    layers = track_layers()
    pts = [(0.8, 2 * np.pi * 20), (2.0, 2 * np.pi * 60), (-1.3, 2 * np.pi * 5), (0.3, 2 * np.pi * 120),
           (3.0, 2 * np.pi * 200)]
    for z in (0.0, 0.01, 0.1, 0.3, 0.46, 1.7, 3.0):
        for k, w in pts:
            ref = paper_global_solve(k, w, layers, z, beam=BEAM, surface=surface, component=component)
            got = complex(stiffness_matrix_response(k, w, layers, z, beam=BEAM, surface=surface,
                                                    component=component))
            scale = abs(paper_global_solve(k, w, layers, 0.0, beam=BEAM, surface=surface))
            assert abs(got - ref) <= 1e-8 * scale, (z, k, w, got, ref)


def test_halfspace_consistency_identical_layers():
    """N identical layers over the same half-space give the homogeneous half-space (exact)."""
    mat = dict(E=80e6, nu=0.33, rho=1900.0, mu_star=1e5)
    hs = layer_from_young(np.inf, **mat)
    stack = [layer_from_young(h, **mat) for h in (0.02, 0.3, 1.0, 40.0)] + [hs]
    k = np.geomspace(1e-3, 3000, 200) * np.where(np.arange(200) % 2, 1, -1)
    w = 2 * np.pi * np.linspace(0, 150, 200)
    a = stiffness_matrix_response(k, w, [hs], [0.0, 0.5, 12.0], beam=BEAM)
    b = stiffness_matrix_response(k, w, stack, [0.0, 0.5, 12.0], beam=BEAM)
    assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(a))


def test_static_flamant_limit():
    """ω → 0: ũ_z(k, 0) = (1 − ν)/(μ|k|) for a half-space (Flamant; docs §4), exactly at ω = 0."""
    L = layer_from_young(np.inf, 50e6, 0.28, 1800.0)
    k = np.array([-2.0, 0.01, 1.0, 500.0])
    g = stiffness_matrix_response(k, 0.0, [L], 0.0)
    np.testing.assert_allclose(g.real * np.abs(k), (1 - L.nu) / L.mu, rtol=1e-14)
    assert np.all(g.imag == 0)


def test_static_limit_is_continuous_in_layers():
    """The layered response is smooth through ω = 0 (cancellation-free basis, docs §5.2).

    A plain P/S basis loses ~(k c/ω)² digits here; without damping the difference between
    ω = 0 and ω = 1e-6·k·(1 m/s) must be O((ω/kc)²) < 1e-16, not round-off garbage.
    (With Kelvin–Voigt damping the first correction is O(ωμ*/μ), physical.)
    """
    layers = track_layers(damped=False)
    k = np.array([0.05, 0.7, 3.0, 40.0])
    g0 = stiffness_matrix_response(k, 0.0, layers, [0.0, 0.3], beam=BEAM)
    g1 = stiffness_matrix_response(k, 1e-6 * k, layers, [0.0, 0.3], beam=BEAM)
    assert np.all(np.isfinite(g0))
    assert np.max(np.abs(g1 - g0) / np.abs(g0)) < 1e-13


def test_thick_layer_high_wavenumber_is_finite_and_correct():
    """h = 50 m, k = 1e3 rad/m: no overflow; the opaque layer's surface = its half-space."""
    top = layer_from_young(50.0, 80e6, 0.3, 1800.0, mu_star=1e5)
    base = layer_from_young(np.inf, 2e9, 0.25, 2200.0)
    hs = layer_from_young(np.inf, 80e6, 0.3, 1800.0, mu_star=1e5)
    for w in (0.0, 2 * np.pi * 50, 2 * np.pi * 2000):
        a = stiffness_matrix_response(1e3, w, [top, base], [0.0, 0.002, 49.0, 50.0, 80.0])
        b = stiffness_matrix_response(1e3, w, [hs], [0.0, 0.002, 49.0, 50.0, 80.0])
        assert np.all(np.isfinite(a))
        np.testing.assert_allclose(a[:2], b[:2], rtol=1e-13)
        assert np.all(np.abs(a[2:]) < 1e-300 + 1e-15 * abs(a[0]))


def test_symmetries():
    """Real fields: ũ(−k, −ω) = conj ũ(k, ω); mirror x → −x: ũ_z even, ũ_x odd in k."""
    layers = track_layers()
    k = np.array([0.4, 3.0, 25.0])
    w = 2 * np.pi * np.array([10.0, 80.0, 3.0])
    for comp, parity in (("z", 1), ("x", -1)):
        a = stiffness_matrix_response(k, w, layers, 0.2, beam=BEAM, component=comp)
        b = stiffness_matrix_response(-k, -w, layers, 0.2, beam=BEAM, component=comp)
        c = stiffness_matrix_response(-k, w, layers, 0.2, beam=BEAM, component=comp)
        np.testing.assert_allclose(b, np.conj(a), rtol=1e-13)
        np.testing.assert_allclose(c, parity * a, rtol=1e-12)


def test_rayleigh_pole_and_cole_huth_factor():
    """Half-space: det K = 0 at c_R (docs/references.md 0.9194 for ν = 0.25), and ũ_z(k, kV)·|k|
    equals the Cole–Huth factor of closed_forms (independent derivation, docs §8)."""
    from scipy.optimize import brentq
    L = layer_from_young(np.inf, 100e6, 0.25, 1800.0)

    def det(c):
        K = halfspace_stiffness(2.0, 2.0 * c, L)
        return (K[0, 0] * K[1, 1] - K[0, 1] * K[1, 0]).real

    c = brentq(det, 0.5 * L.c_s, 0.999999 * L.c_s, xtol=1e-12)
    assert abs(c / L.c_s - 0.9194) < 1e-4
    assert abs(c / L.c_s - rayleigh_speed_ratio(0.25)) < 1e-10
    for V in (10.0, 80.0, 0.95 * c):
        k = np.array([-4.0, 0.2, 30.0])
        g = stiffness_matrix_response(k, k * V, [L], 0.0)
        np.testing.assert_allclose(g * np.abs(k), cole_huth_factor(V, L.lam, L.mu, L.rho), rtol=1e-10)


def test_oedometric_limit_and_equivalence_rule():
    """A layer of thickness h = E_oed/k'' on a (near-)rigid base has static stiffness k''."""
    kpp = 2.2e10  # N/m³, a rail pad's stiffness per seat area
    h = equivalent_layer_thickness(kpp, 100e6, 0.3)
    assert h == pytest.approx(100e6 * 0.7 / (1.3 * 0.4) / kpp, rel=1e-14)
    pad = layer_from_young(h, 100e6, 0.3, 1000.0)
    base = layer_from_young(np.inf, 100e6 * 1e12, 0.3, 1000.0)
    # k = 1e-2: (k h)² ~ 1e-9 and the base's (1-ν)/(μ_b k) ~ 4e-7 of 1/k''
    g = complex(stiffness_matrix_response(1e-2, 0.0, [pad, base], 0.0))
    assert 1.0 / g.real == pytest.approx(kpp, rel=1e-5)


def test_beam_stiffness_limits():
    """Timoshenko K_b → Euler–Bernoulli EIk⁴ − ρIω²k² − ρAω² as κGA → ∞."""
    k = np.array([0.1, 1.0, 10.0])
    w = np.array([5.0, 50.0, 500.0])
    eb = Beam(EI=3e6, GA_kappa=np.inf, rhoA=60.0, rhoI=0.1)
    ti = Beam(EI=3e6, GA_kappa=1e15, rhoA=60.0, rhoI=0.1)
    ref = 3e6 * k ** 4 - 0.1 * w ** 2 * k ** 2 - 60.0 * w ** 2
    np.testing.assert_allclose(beam_dynamic_stiffness(k, w, eb), ref, rtol=1e-14)
    np.testing.assert_allclose(beam_dynamic_stiffness(k, w, ti), ref, rtol=1e-6)
    b = beam_per_width(3e6, 2e8, 60.0, 0.1, width=2.5, n_rails=2)
    assert b.EI == pytest.approx(3e6 * 2 / 2.5) and b.rhoA == pytest.approx(48.0)


# ---------------------------------------------------------------- moving loads
def test_cole_huth_time_series_periodic_closed_form():
    """FFT passage on an undamped half-space = L-periodic Cole–Huth image sum (docs §8)."""
    hs = layer_from_young(np.inf, 100e6, 0.25, 1800.0)
    V = 0.7 * rayleigh_speed_ratio(0.25) * hs.c_s
    fs, dur = 500.0, 2.0
    out = moving_load_response([hs], None, V, [0.0], fs, dur, [(1.0, 0.0, 0.0)], [0.0],
                               x_sensor=V * dur / 2, pad_length=0.0, rtol=0.0,
                               subtract_singularity=False)
    L = V * out["info"]["n_fft"] / fs
    xi = V * out["t"] - V * dur / 2
    ref = cole_huth_periodic_displacement(xi, L, 1.0, V, hs.lam, hs.mu, hs.rho)
    m = np.abs(xi) > 5.0
    err = (out["displacement"][0] - ref)[m]
    # the band-limited FFT aliases the 1/|k| tail and drops the Nyquist bin: per sample an
    # error ≈ (P C/2π)·4/N (alternating); bound it by twice that
    C = cole_huth_factor(V, hs.lam, hs.mu, hs.rho)
    assert np.max(np.abs(err - err.mean())) < 2 * C / (2 * np.pi) * 4 / out["info"]["n_fft"]
    assert np.max(np.abs(err - err.mean())) < 1e-3 * np.ptp(ref[m])


def test_singularity_subtraction_gives_nonperiodic_cole_huth():
    """With the c0/|k| part in closed form (docs §7.1) even a short window reproduces the
    non-periodic Cole–Huth field: differences u(ξ) − u(ξ_ref), ξ within ±15 m, L ≈ 120 m."""
    from solvers.ground.closed_forms import cole_huth_surface_displacement
    hs = layer_from_young(np.inf, 100e6, 0.25, 1800.0)
    V = 0.5 * rayleigh_speed_ratio(0.25) * hs.c_s
    fs, dur = 1000.0, 0.4
    out = moving_load_response([hs], None, V, [0.0], fs, dur, [(1.0, 0.0, 0.0)], [0.0],
                               x_sensor=V * dur / 2, pad_length=10.0, rtol=0.0)
    xi = V * out["t"] - V * dur / 2
    u = out["displacement"][0]
    iref = int(np.argmin(np.abs(xi - 12.0)))
    sel = (np.abs(xi) >= 1.0) & (np.abs(xi) <= 12.0)
    ref = cole_huth_surface_displacement(xi[sel], 1.0, V, hs.lam, hs.mu, hs.rho, xi[iref])
    err = np.max(np.abs(u[sel] - u[iref] - ref)) / np.max(np.abs(ref))
    # residual: band limit (k ≤ πfs/V) of the regular part (≈ 1/(πn)² at sample n) and its
    # images (≈ a²/L²), ~1e-4. (The surface velocity of a line load, ∝ 1/ξ, has a flat
    # spectrum and is not band-limited: no pointwise check of it here.)
    assert err < 1e-3


def test_winkler_static_and_harmonic_slow_load():
    """Winkler beam: u0 = Pβ/2k (docs/references.md); a slow harmonic load P cos(ω̄t + φ) gives the
    stationary harmonic amplitude Pβ_ω/(2(k − mω̄²)), β_ω = ((k − mω̄²)/4EI)^{1/4}, in phase."""
    EI, kf, m = 6.4e6, 5e7, 120.0
    beta = (kf / (4 * EI)) ** 0.25
    V = 0.5
    dur = 40 / beta / V
    out = winkler_beam_response(EI, kf, m, V, fs=20 * V * beta, duration=dur, x_sensor=V * dur / 2)
    assert out["displacement"][0].max() == pytest.approx(winkler_static_deflection(1.0, EI, kf), rel=1e-5)
    wb, ph = 2 * np.pi * 30.0, 0.7   # below the cut-on sqrt(k/m)/2π = 102 Hz
    fs = 4000.0
    out = winkler_beam_response(EI, kf, m, V, fs=fs, duration=dur, harmonics=[(1.0, wb / 2 / np.pi, ph)],
                                x_sensor=V * dur / 2)
    keff = kf - m * wb ** 2
    amp = (keff / (4 * EI)) ** 0.25 / (2 * keff)
    i = int(round(dur / 2 * fs))
    t = out["t"][i]
    # Doppler corrections are O(V β / ω̄) ≈ 3e-3 in the local wavenumber: tolerance 1e-2
    assert out["displacement"][0][i] == pytest.approx(amp * np.cos(wb * t + ph), rel=1e-2, abs=1e-2 * amp)


def test_axle_superposition_and_exact_derivatives():
    """Two axles = sum of one-axle responses delayed by d/V; v, a are the time derivatives."""
    layers = track_layers()
    V, fs, dur = 7.0, 2048.0, 4.0
    kw = dict(pad_length=20.0)
    harm = [(30e3, 0.0, 0.0), (2e3, 17.0, 0.4)]
    one = moving_load_response(layers, BEAM, V, [0.16, 0.5], fs, dur, harm, [0.0], x_sensor=10.0, **kw)
    d = 7.0  # = V * 1 s, an integer number of samples
    two = moving_load_response(layers, BEAM, V, [0.16, 0.5], fs, dur, harm, [0.0, d], x_sensor=10.0, **kw)
    shift = int(round(d / V * fs))
    for q in ("velocity", "acceleration"):
        x1, x2 = one[q], two[q]
        ref = x1[:, shift:] + x1[:, :-shift]  # inner part, away from the window edges
        np.testing.assert_allclose(x2[:, shift:], ref, atol=2e-3 * np.abs(x2).max())
    dt = 1 / fs
    # central differences (interior) err by (ωdt)²/6 ≈ 5e-4 at the 17 Hz harmonic
    v_fd = np.gradient(one["displacement"], dt, axis=1)[:, 1:-1]
    a_fd = np.gradient(one["velocity"], dt, axis=1)[:, 1:-1]
    assert np.max(np.abs(v_fd - one["velocity"][:, 1:-1])) < 2e-3 * np.abs(one["velocity"]).max()
    assert np.max(np.abs(a_fd - one["acceleration"][:, 1:-1])) < 2e-3 * np.abs(one["acceleration"]).max()


def test_truncation_and_progress():
    """Spectral truncation (rtol) changes the result by < 1e-7; progress is reported and can cancel."""
    layers = track_layers()
    args = (layers, BEAM, 6.94, [0.01, 0.2, 0.5], 8192.0, 1.5, [(30e3, 0, 0), (1e3, 20.0, 0.0)],
            [0.0, 2.0])
    calls = []
    a = moving_load_response(*args, x_sensor=10.0, rtol=0.0, progress=lambda f, m: calls.append(f))
    b = moving_load_response(*args, x_sensor=10.0)
    assert b["info"]["n_evaluated"] < a["info"]["n_evaluated"]
    for q in ("displacement", "velocity", "acceleration"):
        assert np.max(np.abs(a[q] - b[q])) < 1e-7 * np.max(np.abs(a[q]))
    assert calls[0] == 0.0 and calls[-1] == 1.0

    class Stop(Exception):
        pass

    def cancel(f, m):
        raise Stop

    with pytest.raises(Stop):
        moving_load_response(*args, progress=cancel)


def test_attenuation():
    """Peak, RMS and reduction relative to the shallowest depth (paper 000: 76 → 30 → 1.5)."""
    t = np.linspace(0, 1, 1000, endpoint=False)
    acc = np.vstack([76 * np.sin(2 * np.pi * 5 * t), 30 * np.sin(2 * np.pi * 5 * t), 1.5 * np.sin(2 * np.pi * 5 * t)])
    r = attenuation([0.2, 0.0, 0.5], acc[[1, 0, 2]])  # the reference is the shallowest row
    np.testing.assert_allclose(r["peak"], [30, 76, 1.5], rtol=1e-4)
    np.testing.assert_allclose(r["rms"], np.array([30, 76, 1.5]) / np.sqrt(2), rtol=1e-12)
    np.testing.assert_allclose(r["reduction_percent"], [100 * (1 - 30 / 76), 0, 100 * (1 - 1.5 / 76)],
                               rtol=1e-4)
    with pytest.raises(ValueError, match="one row per depth"):
        attenuation([0.0, 0.2], acc)


# ---------------------------------------------------------------- input errors
def test_input_errors():
    hs = layer_from_young(np.inf, 1e8, 0.3, 1800)
    with pytest.raises(ValueError, match="half-space"):
        stiffness_matrix_response(1.0, 1.0, [layer_from_young(1.0, 1e8, 0.3, 1800)], 0.0)
    with pytest.raises(ValueError, match="only the last"):
        stiffness_matrix_response(1.0, 1.0, [hs, hs], 0.0)
    with pytest.raises(ValueError, match="depths"):
        stiffness_matrix_response(1.0, 1.0, [hs], -1.0)
    with pytest.raises(ValueError, match="surface"):
        stiffness_matrix_response(1.0, 1.0, [hs], 0.0, surface="glued")
    with pytest.raises(ValueError, match="Layer.mu"):
        Layer(1.0, 1e8, -1.0, 1800)
    with pytest.raises(ValueError, match="nu"):
        layer_from_young(1.0, 1e8, 0.5, 1800)
    with pytest.raises(ValueError, match="speed"):
        moving_load_response([hs], None, 0.0, [0.0], 100, 1.0, [(1, 0, 0)], [0.0])
    with pytest.raises(ValueError, match="harmonics"):
        moving_load_response([hs], None, 5.0, [0.0], 100, 1.0, [(1, -3, 0)], [0.0])
    with pytest.raises(ValueError, match="axle_positions"):
        moving_load_response([hs], None, 5.0, [0.0], 100, 1.0, [(1, 0, 0)], [])
    with pytest.raises(ValueError, match="stiffness_per_area"):
        equivalent_layer_thickness(0.0, 1e8, 0.3)
    assert np.isinf(stiffness_matrix_response(0.0, 0.0, [hs], 0.0))


def test_point_order_paths_agree():
    """Increasing, decreasing and mixed |k| orders (the kernel's three code paths) agree."""
    from solvers.ground import layered_displacements
    layers = track_layers()
    k = -np.geomspace(0.01, 3000, 300)          # |k| increasing
    w = np.abs(k) * 7.0 + 40.0
    a = layered_displacements(k, w, layers, [0.01, 0.3, 0.6], beam=BEAM)
    b = layered_displacements(k[::-1], w[::-1], layers, [0.01, 0.3, 0.6], beam=BEAM)[:, ::-1]
    p = np.random.default_rng(3).permutation(k.size)
    c = layered_displacements(k[p], w[p], layers, [0.01, 0.3, 0.6], beam=BEAM)
    single = np.array([layered_displacements(k[i:i + 1], w[i:i + 1], layers, [0.01, 0.3, 0.6], beam=BEAM)[:, 0]
                       for i in (0, 150, 299)]).T
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a[:, p], c)
    np.testing.assert_allclose(a[:, [0, 150, 299]], single, rtol=1e-13, atol=1e-300)


def test_long_wave_limit_is_cole_huth_of_the_bottom_halfspace():
    """H(k, kV)|k| → the Cole–Huth factor of the half-space below the stack as k → 0 (docs §7.1)."""
    from solvers.ground import layered_displacements
    layers = track_layers()
    V = 6.94
    k = np.array([1e-7])
    c = layered_displacements(k, k * V, layers, [0.0, 0.5], beam=BEAM) * k
    hs = layers[-1]
    np.testing.assert_allclose(c.real, cole_huth_factor(V, hs.lam, hs.mu, hs.rho), rtol=1e-6)


def test_auto_padding_and_t_first():
    """Default padding reports its image estimates below 1 %; t_first sets the passing time
    (the default t_first is the time the first axle passes x_sensor)."""
    layers = [layer_from_young(0.02, 1.2e7, 0.45, 1200, 0, 4.5e5),
              layer_from_young(0.25, 3.1e7, 0.3, 1700, 0, 5.25e5),
              layer_from_young(np.inf, 3.0e8, 0.35, 2000, 0, 5.25e5)]
    args = (layers, BEAM, 7.0, [0.02], 1024.0, 3.0, [(25e3, 0, 0), (1e3, 12.0, 0.0)], [0.0, 2.0])
    a = moving_load_response(*args, t_first=1.0)
    b = moving_load_response(*args, x_sensor=7.0)
    assert a["info"]["image_estimate_acceleration"] < 1e-2
    np.testing.assert_array_equal(a["acceleration"], b["acceleration"])
    # t_first moves the passage: 0.5 s later = 512 samples later (interior of the window)
    c = moving_load_response(*args, t_first=1.5, pad_length=a["info"]["pad_length"])
    np.testing.assert_allclose(c["acceleration"][:, 612:2900], a["acceleration"][:, 100:2388],
                               atol=1e-6 * np.abs(a["acceleration"]).max())


@pytest.mark.parametrize("damped", [True, False])
def test_adaptive_evaluation_matches_every_bin(damped):
    """docs §7.2: solving the transfer on a coarse grid refined where a local cubic misses
    gives the same passage as solving every bin, to the order of interp_tol (default 1e-7:
    measured 2e-8 velocity, 7e-8 acceleration relative to the peak here, far below the FFT
    image error ~1e-3), with far fewer solved bins. Undamped
    layers keep sharp Rayleigh/branch-point features on the harmonic lines: the refinement
    has to find them."""
    layers = track_layers(damped)
    args = (layers, BEAM, 6.94, [0.01, 0.2, 0.5], 8192.0, 1.5,
            [(30e3, 0, 0), (1e3, 20.0, 0.3), (500.0, 180.0, 1.0)], [0.0, 2.0, 9.0])
    full = moving_load_response(*args, x_sensor=10.0, interp_tol=0.0, pad_length=30.0)
    fast = moving_load_response(*args, x_sensor=10.0, pad_length=30.0)
    assert fast["info"]["n_evaluated"] < 0.3 * full["info"]["n_evaluated"]
    for q in ("velocity", "acceleration"):
        err = np.max(np.abs(fast[q] - full[q])) / np.max(np.abs(full[q]))
        assert err < 1e-7, (q, err)


def test_adaptive_lines_finds_a_narrow_peak_between_coarse_bins():
    """A Lorentzian one bin wide, placed between the coarse nodes, is found and resolved: its
    1/Δ² tails fail the midpoint test around it (docs §7.2)."""
    from solvers.ground.moving import _adaptive_lines, _fill_sum
    p0, g = 1234.3, 0.7

    def fun(line, p):
        return (1.0 / (p - p0 + 1j * g) + 1e-3 * np.sin(p / 500.0))[None, :]

    nodes, vals, n = _adaptive_lines(fun, [(1, 5000)], lambda i, p: np.ones((1, 1, p.size)), 1e-9)
    out = _fill_sum([(nodes[0], vals[0], 1.0, 5000)], 1, 5000)
    exact = fun(None, np.arange(1, 5001.0))
    assert n < 2500
    assert np.max(np.abs(out - exact)) < 1e-6 * np.max(np.abs(exact))


# --------------------------------------------------------------------------- issue 14: mutations the ground cases must catch
_STEP_MUTATIONS = [  # one stress term of the layer recursion (solvers.ground.layered._layer_step) with its sign flipped
    ("Sd0 = (a, sx0, B, sz0)", "Sd0 = (-a, sx0, B, sz0)"),                 # σ_xz of the down-going P mode at the top
    ("Su0 = (-a, sx0, B, -sz0)", "Su0 = (-a, sx0, B, sz0)"),               # σ_zz of the up-going second mode
    ("xsz = isg * ((mk * cT - Gp) * fT + B * Df)", "xsz = isg * ((mk * cT - Gp) * fT - B * Df)"),
]


def _case_status(case_id):
    from solvers.validation import all_cases
    from solvers.validation.registry import run_case
    return run_case(all_cases()[case_id])


# Unmutated, the case passes by far (error < 1e-8): checked on the run of the verification suite
# (tests/validation/test_validate.py, RESULTS), not on a second run of the case here.


@pytest.mark.parametrize("old,new", _STEP_MUTATIONS, ids=["P-shear-top", "X-normal-up", "X-normal-bottom"])
def test_a_sign_flip_in_the_layer_recursion_fails_a_case(monkeypatch, old, new):
    import inspect
    import solvers.ground.layered as L
    src = inspect.getsource(L._layer_step)
    assert src.count(old) == 1, old
    ns = dict(vars(L))
    exec(src.replace(old, new), ns)
    monkeypatch.setattr(L, "_layer_step", ns["_layer_step"])
    r = _case_status("layered-damped-propagator")
    assert r["status"] == "FAIL" and r["error"] > 1e-2, r


@pytest.mark.parametrize("factor", [2.0, -1.0], ids=["doubled", "negative"])
def test_wrong_kelvin_voigt_damping_fails_a_case(monkeypatch, factor):
    import solvers.ground.layered as L
    monkeypatch.setattr(L, "_moduli", lambda layer, w: (layer.lam + factor * 1j * w * layer.lam_star,
                                                         layer.mu + factor * 1j * w * layer.mu_star))
    r = _case_status("layered-damped-propagator")
    assert r["status"] == "FAIL" and r["error"] > 1e-2, r


def test_ignoring_the_layer_loss_factors_fails_the_case(monkeypatch):
    import solvers.ground.layered as L
    monkeypatch.setattr(L, "_moduli", lambda layer, w: (layer.lam + 1j * w * layer.lam_star,
                                                         layer.mu + 1j * w * layer.mu_star))
    r = _case_status("layered-damped-propagator")
    assert r["status"] == "FAIL" and r["error"] > 1e-2, r


def test_a_layer_loss_factor_keeps_real_fields_real_and_reaches_the_passage():
    # f̃(−k, −ω) = conj f̃(k, ω) with λ(1 + iη·sgn ω); the schema field is passed to the solver's layers
    from solvers.passage import ground_layers
    from solvers.presets import get_preset
    lay = [layer_from_young(1.0, 100e6, 0.3, 1900.0, loss_factor=0.1), layer_from_young(np.inf, 200e6, 0.3, 2000.0, loss_factor=0.05)]
    a = stiffness_matrix_response(2.0, 2 * np.pi * 30.0, lay, 0.5)
    b = stiffness_matrix_response(-2.0, -2 * np.pi * 30.0, lay, 0.5)
    assert b == pytest.approx(np.conj(a), rel=1e-12)
    s = get_preset("solares-feve")
    layers = [L.model_copy(update=dict(loss_factor=0.1)) for L in s.track.layers]
    g = ground_layers(s.model_copy(update=dict(track=s.track.model_copy(update=dict(layers=layers)))))
    assert all(x.loss_factor == 0.1 for x in g)
    with pytest.raises(ValueError, match="loss_factor"):
        Layer(1.0, 1e8, 1e8, 2000.0, loss_factor=-0.1)
