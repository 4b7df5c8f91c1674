"""A wheel flat's impact under world 2's nonlinear Hertz contact (with loss of contact) against
the linearised contact (``TimeDomainOptions.contact = 'linear'``), on world 2's smooth site
(tests.diagnosis.world2.world.smooth_site: no roughness, uniform support), one motor car.

Per speed: the linearised contact force's minimum over the static load (below 0: the wheel
would leave the rail), the time share of contact loss under Hertz, and the ratios Hertz/linear
of the impact's peak 4 ms RMS above 150 Hz (the band of context.impulses) on the rail and the
sleeper channel. The diagnosis's surrogate is linear: a ratio below 1 is the share of the
impact it over-predicts at the true length.

    python benchmarks/flat_contact_loss.py --length 0.045 --speeds 5,10,20,30,40
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
from scipy import signal

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solvers.track import timedomain as td  # noqa: E402
from solvers.track.config import WheelFlat  # noqa: E402
from tests.diagnosis.world2 import site as st  # noqa: E402
from tests.diagnosis.world2 import world as W  # noqa: E402


def run(v: float, L: float, contact: str, consist: str = "M", fs: float = 5000.0, axle: int = 0) -> dict:
    site = W.smooth_site(W.Effects(flat={"axle": axle, "length_m": L, "phase_m": 0.0}))
    dt, _ = W.model_step(fs)
    run_in, T = W.passage_timing(v, consist)
    T = min(T, (run_in + 4.0) / v)                  # the first bogie over the sensor
    C = 2 * math.pi * st.true_train(consist)[1]
    scn, opts, _ = W.true_scenario(site, v, consist, fs, T, run_in, dt)
    ph = (run_in - 0.3 * C) % C                      # impacts 0.3 C before and 0.7 C after the sensor
    scn = scn.model_copy(update={"defects": scn.defects.model_copy(update={
        "wheel_flats": [WheelFlat(axle=axle, length=L, shape="rounded", phase=ph)]})})
    sim = td.simulate(scn, opts.model_copy(update={"contact": contact}), extra_rail_x=(0.0,))
    return {"rail": -sim.acceleration("rail@0.0"), "sleeper": -sim.acceleration("sleeper0"), "dt": dt,
            "F": sim.force[:, axle], "P": float(sim.static_load[axle])}


def peak_rms(x, dt: float) -> float:
    y = signal.sosfiltfilt(signal.butter(4, 150.0, "high", fs=1 / dt, output="sos"), x)
    n = max(int(0.004 / dt), 1)
    return float(np.sqrt(np.max(np.convolve(y * y, np.ones(n) / n, mode="same"))))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--length", type=float, default=0.045, help="flat length [m]")
    ap.add_argument("--speeds", default="5,10,20,30,40", help="speeds [m/s], comma-separated")
    a = ap.parse_args(argv)
    try:
        speeds = [float(s) for s in a.speeds.split(",") if s.strip()]
    except ValueError:
        ap.error(f"--speeds: not a comma-separated list of numbers: {a.speeds!r}")
    if not (0.0 < a.length < 0.2) or not speeds or min(speeds) <= 0:
        ap.error("--length must lie in (0, 0.2) m and --speeds be positive")
    for v in speeds:
        h, lin = run(v, a.length, "hertz"), run(v, a.length, "linear")
        print(json.dumps({"speed_m_s": v, "length_m": a.length,
                          "linear_min_force_over_static": round(float(lin["F"].min() / lin["P"]), 3),
                          "hertz_contact_loss_share": round(float(np.mean(h["F"] <= 0)), 5),
                          "rail_peak_ratio": round(peak_rms(h["rail"], h["dt"]) / peak_rms(lin["rail"], lin["dt"]), 3),
                          "sleeper_peak_ratio": round(peak_rms(h["sleeper"], h["dt"]) / peak_rms(lin["sleeper"], lin["dt"]), 3)}),
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
