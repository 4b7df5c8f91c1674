"""The passage chain of paper 000 (Hertz → eq 6 → quarter car → layered moving loads)."""
import numpy as np
import pytest

from solvers.config import with_changes
from solvers.passage import (contact_stiffness_per_axle, layer_thicknesses, run_passage,
                             track_spring)
from solvers.presets import get_preset


@pytest.fixture(scope="module")
def solares():
    return get_preset("solares-feve")


@pytest.fixture(scope="module")
def result(solares):
    return run_passage(solares)


def test_each_equivalent_layer_has_the_element_stiffness_of_paper_000(solares):
    """Paper 000 ("Analytical model"): each discrete element becomes a continuous layer whose
    vertical stiffness equals the element's. Checked on the layers the passage hands to the
    layered solver: each one, on a near-rigid base, statically loaded at a long wavelength, has a
    stiffness over the equivalence area equal to paper 000 table 5 (k_railpad 6.56e5,
    k_sleeper 6.5e5, k_ballast 2e5, k_ground 1e5 kN/m). rel 1e-5: the k → 0 limit is approached
    at (k·h)² = 1e-8 and the base compliance is 1e-12 of the layer's (as in test_ground)."""
    from solvers.ground.layered import layer_from_young, stiffness_matrix_response
    from solvers.passage import equivalence_area, ground_layers
    table5 = [6.56e8, 6.5e8, 2e8, 1e8]  # [N/m]
    area = equivalence_area(solares)
    layers, h = ground_layers(solares)[:-1], layer_thicknesses(solares)
    assert len(layers) == len(table5)
    for L, hj, k_paper in zip(layers, h, table5):
        base = layer_from_young(np.inf, 1e12 * 3e8, 0.3, 1000.0)
        g = complex(stiffness_matrix_response(1e-4 / hj, 0.0, [L, base], 0.0))  # surface compliance [m³/N]
        assert area / g.real == pytest.approx(k_paper, rel=1e-5)
    # and the thicknesses the preset documents (solvers/presets/solares.py: the moduli are chosen
    # for a pad of 20 mm, a sleeper of 140 mm, ballast 250 mm and ground 1 of 2 m)
    assert np.allclose(h, [0.02, 0.14, 0.25, 2.0], rtol=1e-9)


def test_track_spring_is_series_of_the_appendix_values(solares):
    car = solares.train.cars[0]
    k1, springs = track_spring(solares, car)
    _, k_h = contact_stiffness_per_axle(solares, car)
    ref = 1 / (1 / k_h + 1 / 7.35e9 + 1 / 6.56e8 + 1 / 6.5e8 + 1 / 2e8 + 1 / 1e8)
    assert k1 == pytest.approx(ref, rel=1e-12)
    # the softest element (ground, 1e8 N/m) dominates: k1 a little below it
    assert 5e7 < k1 < 1e8


def test_passage_outputs_every_sensor_with_units(result, solares):
    names = {s.name for s in result.series}
    assert {"acc_sleeper", "acc_ballast_0_2_m", "acc_ground_0_5_m"} <= names
    accs = [s for s in result.series if s.group == "accelerogram" and s.quantity == "acceleration"]
    assert len(accs) == 3 and all(s.unit == "m/s^2" for s in accs)
    assert all(k.endswith("]") for k in result.metrics)
    assert result.provenance.scenario_hash == solares.scenario_hash()


def test_attenuation_with_depth_is_monotonic(result):
    rows = result.tables["attenuation"]
    peaks = [r["peak [m/s^2]"] for r in rows]
    assert peaks[0] > peaks[1] > peaks[2] > 0


def test_quasi_static_passage_is_low_frequency_and_attenuates_with_depth(solares):
    # flat rail, no harmonics: only the moving static axle loads. Their response is the
    # deflection basin sweeping past at V: wavelengths of the basin (>~0.1 m under the rail
    # on its soft pad, wider at depth) give content below V/0.05 m ≈ 140 Hz, and the basin
    # widens with depth, so the acceleration falls with depth much faster than the displacement.
    flat = with_changes(solares, {"rail_profile": None, "analysis": {"kind": "passage", "n_harmonics": 0}})
    r = run_passage(flat)
    f = None
    peaks = []
    for key in ("acc_sleeper", "acc_ballast_0_2_m", "acc_ground_0_5_m"):
        a = r.arrays[key]
        assert np.all(np.isfinite(a))
        f = np.fft.rfftfreq(a.size, 1 / 8192)
        P = np.abs(np.fft.rfft(a)) ** 2
        assert P[f < 140].sum() > 0.97 * P.sum(), key
        peaks.append(np.abs(a).max())
    assert peaks[0] > 3 * peaks[1] > 3 * 2 * peaks[2] > 0


def test_dynamic_part_is_linear_in_the_rail_profile(solares, result):
    # quarter car and layered model are linear: doubling the profile doubles the harmonic
    # loads and so the dynamic part of the response, a(2z) − a(0) = 2·(a(z) − a(0))
    z = np.asarray(solares.rail_profile.elevation)
    x = solares.rail_profile.position
    prof = lambda c: {"rail_profile": {"position": x, "elevation": (c * z).tolist()}}  # noqa: E731
    a0 = run_passage(with_changes(solares, prof(0.0))).arrays["acc_sleeper"]
    a1 = result.arrays["acc_sleeper"]         # run_passage(solares): the module's run
    a2 = run_passage(with_changes(solares, prof(2.0))).arrays["acc_sleeper"]
    d1, d2 = a1 - a0, a2 - a0
    assert np.abs(d1).max() > 0.05 * np.abs(a0).max()  # the profile matters at all
    assert np.linalg.norm(d2 - 2 * d1) < 1e-3 * np.linalg.norm(d2)


# --------------------------------------------------------------------------- issue 14: padding per depth, warnings in the result
def test_auto_padding_is_converged_at_every_depth_on_the_solares_loads(solares, result):
    # benchmarks/padding_convergence.py: with one estimate normalised by the largest peak the padding stopped at
    # 24 m and the 0.2 m / 0.5 m peaks were 2.4 % / 3.1 % low (attenuation 11.5 % / 31.9 % instead of 8.8 % / 29.4 %)
    import solvers.ground.moving as moving
    s = solares
    auto = result                               # run_passage(solares) with the automatic padding: the module's run
    orig = moving.moving_load_response
    try:
        moving.moving_load_response = lambda *a, **kw: orig(*a, **{**kw, "pad_length": 400.0})
        ref = run_passage(s)
    finally:
        moving.moving_load_response = orig
    pads = [g["pad_length [m]"] for g in auto.info["fft_padding"]]
    assert min(pads) > 24.2
    for ra, rr in zip(auto.tables["attenuation"], ref.tables["attenuation"]):
        assert ra["peak [m/s^2]"] == pytest.approx(rr["peak [m/s^2]"], rel=5e-3), ra["sensor"]
        assert ra["peak reduction [%]"] == pytest.approx(rr["peak reduction [%]"], abs=0.5), ra["sensor"]
    est = auto.info["fft_padding"][0]["image_estimate_acceleration_per_depth"]
    assert len(est) == 3 and max(est.values()) <= 5e-3


def test_solver_warnings_reach_the_passage_result(monkeypatch):
    # an unreachable image tolerance makes the padding hit its cap: the RuntimeWarning must be in result.warnings
    import solvers.ground.moving as moving
    from solvers.passage import run_passage
    from solvers.presets import get_preset
    monkeypatch.setattr(moving, "IMAGE_TOL", 1e-14)
    s = get_preset("solares-feve")
    s = s.model_copy(update=dict(analysis=s.analysis.model_copy(update=dict(n_harmonics=0))))
    r = run_passage(s)
    assert any("FFT images of that order remain" in w for w in r.warnings), r.warnings


def test_the_quarter_cars_loss_of_contact_warning_reaches_the_result():
    # benchmarks/solares_profile_amplitude.py: 1.37 mm at the 0.785 m wavelength of the 8.85 Hz mode gives the
    # published 75 m/s² but a 3.3 MN dynamic force on a 105 kN axle; the linear chain must say the wheel lifts off
    import math
    from solvers.timeseries import RailProfile
    s = get_preset("solares-feve")
    x = np.arange(0.0, 60.0, 0.01)
    prof = RailProfile(position=x, elevation=1.37e-3 * np.sin(2 * math.pi * x / 0.785))
    r = run_passage(s.model_copy(update=dict(rail_profile=prof)))
    assert any("contact force becomes negative" in w for w in r.warnings), r.warnings
    assert r.metrics["sleeper.max_peak [m/s^2]"] > 30.0
