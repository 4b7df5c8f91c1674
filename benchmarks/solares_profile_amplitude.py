"""What profile the paper-000 linear chain needs for the published 75 m/s² on the Solares sleeper.

Measures, on the shipped ``solares-feve`` preset (its quarter car, track spring k1 and layers):
1. the quarter car's lower mode (sprung mass on the primary and the track spring, no track
   damping) from the analytic FRF (solvers.vehicle.quarter_car.quarter_car_frf): frequency,
   damping ratio (half-power width) and |H_F| at the peak against the static value of k1;
2. the wavelength V/f of that mode at the preset's 25 km/h;
3. the sleeper peak acceleration of a passage over a pure sinusoidal profile of that
   wavelength and 1 mm amplitude (120 m long, so the 2.8 s build-up of the 0.6 %-damped mode is
   reached), and the amplitude that gives 75 m/s² (checked by a second passage);
4. at that amplitude, the dynamic contact force against the static axle load: above 1 the wheel
   would lift off, which the linear chain (eq 6: linear contact spring in series) ignores and a
   Hertz contact with loss forbids.

    .venv/bin/python benchmarks/solares_profile_amplitude.py
"""
from __future__ import annotations

import math

import numpy as np

from solvers.timeseries import RailProfile
from solvers.passage import run_passage, track_spring
from solvers.presets import get_preset
from solvers.vehicle.quarter_car import quarter_car_frf

TARGET = 75.0  # [m/s²], paper 000 tables 3–4 (modelled max peak 75–76)


def sine_profile(wavelength, amplitude, length=120.0, dx=0.01):
    x = np.arange(0.0, length + 1e-9, dx)
    return RailProfile(position=x, elevation=amplitude * np.sin(2 * math.pi * x / wavelength))


def sleeper_peak(s):
    r = run_passage(s)
    row = r.tables["attenuation"][0]
    return row["peak [m/s^2]"], r


def main():
    s = get_preset("solares-feve")
    car = s.train.cars[0]
    k1, _ = track_spring(s, car)
    f = np.linspace(5.0, 15.0, 20001)
    _, _, _, HF = quarter_car_frf(f, car.unsprung_mass, car.sprung_mass, k1, car.primary_stiffness, car.primary_damping)
    i = int(np.argmax(np.abs(HF)))
    fm, Hm = f[i], abs(HF[i])
    half = np.flatnonzero(np.abs(HF) >= Hm / math.sqrt(2))
    zeta = (f[half[-1]] - f[half[0]]) / (2 * fm)
    lam = s.speed / fm
    print(f"quarter-car mode {fm:.3f} Hz, damping ratio {100 * zeta:.2f} %, |H_F| = {Hm:.3e} N/m = "
          f"{Hm / k1:.1f} x k1 (k1 = {k1:.3e} N/m); wavelength at {s.speed * 3.6:.0f} km/h: {lam:.3f} m")
    Q = car.static_axle_load
    a1, r1 = sleeper_peak(s.model_copy(update=dict(rail_profile=sine_profile(lam, 1e-3))))
    a0, _ = sleeper_peak(s.model_copy(update=dict(rail_profile=sine_profile(lam, 1e-9))))
    A75 = 1e-3 * (TARGET - a0) / (a1 - a0)
    a75, r75 = sleeper_peak(s.model_copy(update=dict(rail_profile=sine_profile(lam, A75))))
    F = np.asarray(r75.arrays["load_force"]) if hasattr(r75, "arrays") else None
    Fd = float(np.max(np.abs(F - Q))) if F is not None else float("nan")
    print(f"flat: {a0:.3f} m/s^2; 1 mm at {lam:.3f} m: {a1:.2f} m/s^2 -> {1e3 * A75:.2f} mm for {TARGET:g} m/s^2 "
          f"(check: {a75:.2f} m/s^2)")
    print(f"at {1e3 * A75:.2f} mm: dynamic contact force amplitude {Fd / 1e3:.0f} kN per axle against a static "
          f"axle load of {Q / 1e3:.0f} kN ({Fd / Q:.1f} x): the wheel would lift off (contact force "
          f"min {float(F.min()) / 1e3:.0f} kN < 0)")
    print(f"preset profile (1 mm joint dips + 0.5 mm RMS) gives {sleeper_peak(s)[0]:.3f} m/s^2")


if __name__ == "__main__":
    main()
