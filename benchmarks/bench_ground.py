"""Benchmark of the layered ground passage (solvers.ground.moving_load_response).

One full passage of the paper-000 train (3 cars, 12 axles, 25 km/h) at 8192 Hz at three depths
(sleeper, ballast 0.2 m, ground 0.5 m), on the layers of the ``solares-feve`` preset. Prints

* the wall time (median of 5),
* the FFT floor: the time numpy (and scipy) need for the inverse FFTs of the same arrays, and
  the ratio wall / floor,
* the growth when duration or fs doubles (against N log N),
* the share of the time in the layered solve, the FFTs and the rest.

Run: ``python benchmarks/bench_ground.py``. The load set (a static axle load and three
harmonics) is representative, fixed here so that the benchmark does not depend on the quarter car.
"""
from __future__ import annotations

import cProfile
import os
import pstats
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from solvers.ground import beam_per_width, layer_from_young, moving_load_response  # noqa: E402


def scenario():
    try:
        from solvers import passage
        from solvers.presets.solares import solares_feve
        sc = solares_feve()
        layers = passage.ground_layers(sc)
        beam = passage.rail_beam(sc)
        depths = sorted({passage.sensor_depth_model(sc, s) for s in sc.sensors})
        axles = np.asarray(sc.train.axle_positions())
        V = sc.speed
        src = "preset solares-feve"
    except Exception as exc:  # the preset belongs to another module: fall back to fixed values
        layers = [layer_from_young(0.02, 1.2e7, 0.45, 1200, 0, 4.5e5),
                  layer_from_young(0.14, 5.6e7, 0.3, 268, 0, 4.0e5),
                  layer_from_young(0.25, 3.1e7, 0.3, 1700, 0, 5.25e5),
                  layer_from_young(2.0, 1.0e8, 0.35, 1900, 0, 5.25e5),
                  layer_from_young(np.inf, 3.0e8, 0.35, 2000, 0, 5.25e5)]
        beam = beam_per_width(210e9 * 1.61e-5, 0.34 * 81e9 * 5.73e-3, 45.0, 7850 * 1.61e-5, 2.0)
        depths = [0.02, 0.22, 0.52]
        axles = np.array([0, 2.1, 11, 13.1, 16.5, 18.6, 27.5, 29.6, 33, 35.1, 44, 46.1])
        V = 25 / 3.6
        src = f"fallback values ({type(exc).__name__})"
    width = 2.0
    harmonics = [(53e3 / width, 0.0, 0.0), (4e3 / width, 0.386, 0.3), (2.5e3 / width, 11.6, 1.0),
                 (1.5e3 / width, 23.1, 2.0)]
    return layers, beam, V, depths, axles, harmonics, src


def median_time(f, n=5):
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def main():
    layers, beam, V, depths, axles, harmonics, src = scenario()
    fs = 8192.0
    duration = axles[-1] / V + 2.0

    def run(dur=duration, f=fs):
        return moving_load_response(layers, beam, V, depths, f, dur, harmonics, axles, t_first=1.0)

    out = run()
    info = out["info"]
    N = info["n_fft"]
    print(f"scenario: {src}; V = {V:.3f} m/s, {len(axles)} axles, {len(harmonics)} loads, "
          f"depths {np.round(depths, 3).tolist()} m, duration {duration:.2f} s at {fs:.0f} Hz")
    print(f"FFT length N = {N} (padding {info['pad_length']:.1f} m each side), bins solved "
          f"{info['n_evaluated']} of {info['n_bins']} (docs/ground_model.md §7.2), wrap estimates: velocity {info['image_estimate_velocity']:.1e}, "
          f"acceleration {info['image_estimate_acceleration']:.1e}")
    wall = median_time(run)
    cpu = []
    for _ in range(5):
        c = time.process_time()
        run()
        cpu.append(time.process_time() - c)
    cpu = float(np.median(cpu))
    spec = np.zeros((3, len(depths), N // 2 + 1), complex)
    t_np = median_time(lambda: np.fft.irfft(spec, n=N, axis=-1))
    cpu_np = []
    for _ in range(5):
        c = time.process_time()
        np.fft.irfft(spec, n=N, axis=-1)
        cpu_np.append(time.process_time() - c)
    cpu_np = float(np.median(cpu_np))
    from scipy import fft as sfft
    t_sp = median_time(lambda: sfft.irfft(spec, n=N, axis=-1))
    print(f"wall time (median of 5): {wall * 1e3:.1f} ms   [target < 300 ms on 2 cores]; "
          f"CPU time of this process {cpu * 1e3:.1f} ms (less sensitive to a loaded machine); "
          f"load average {os.getloadavg()[0]:.1f}")
    print(f"FFT floor, {3 * len(depths)} inverse real FFTs of length {N}: numpy {t_np * 1e3:.1f} ms, "
          f"scipy {t_sp * 1e3:.1f} ms; wall / numpy floor = {wall / t_np:.1f}   [target <= 10]; "
          f"CPU / numpy CPU = {cpu / cpu_np:.1f}")

    # growth
    for label, kw in (("duration x2", dict(dur=2 * duration)), ("fs x2", dict(f=2 * fs))):
        o2 = run(**kw)
        N2 = o2["info"]["n_fft"]
        w2 = median_time(lambda: run(**kw), n=3)
        nlogn = (N2 * np.log(N2)) / (N * np.log(N))
        print(f"{label}: N {N} -> {N2}, time x{w2 / wall:.2f} (N log N x{nlogn:.2f})")

    # shares
    prof = cProfile.Profile()
    prof.enable()
    run()
    prof.disable()
    st = pstats.Stats(prof)
    tot = layered = ffts = interp = 0.0
    for (fname, _, func), (cc, nc, tt, ct, callers) in st.stats.items():
        if func == "moving_load_response":
            tot = max(tot, ct)
        if func == "layered_displacements":
            layered += ct
        if func in ("_cubic_local", "_fill_sum"):
            interp += ct
        if "c2r" in func:
            ffts += tt
    if tot > 0:
        rest = tot - layered - ffts - interp
        print(f"time shares (profiled run {tot * 1e3:.0f} ms): layered solve {100 * layered / tot:.0f} %, "
              f"interpolation of the unsolved bins {100 * interp / tot:.0f} %, "
              f"inverse FFTs {100 * ffts / tot:.0f} %, rest (probe, spectra assembly, delays, "
              f"closed-form singular part) {100 * rest / tot:.0f} %")


if __name__ == "__main__":
    main()
