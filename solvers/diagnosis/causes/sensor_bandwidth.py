"""The recording chain low-passes the signal below the band compared: a level deficit above a corner.

Evidence: the smoothed measured/model difference falling 3 dB below its 40–120 Hz level and
staying there. Fit: Butterworth corner and order (1–4) applied to both channels, on the band
levels. Claim: corner inside the band (above twice its lowest frequency, below 0.8 f_max).
"""
from __future__ import annotations

import math

import numpy as np

from solvers.diagnosis.causes.base import HALF_BAND, Cause, Fit, Resolution, SearchBound
from solvers.diagnosis.search import minimize_scalar
from solvers.diagnosis.context import Ctx, misfit
from solvers.diagnosis.model import Extension


#: Highest corner searched [Hz].
SENSOR_FC_MAX = 2000.0


def corner_search_low(bands) -> float:
    """Lowest corner searched [Hz]: twice the lowest compared frequency, at least 40 Hz (a
    chain that cut the band's bottom octave would have been noticed, and a corner there trades
    against the roughness's slope). With the bands from 30 Hz (context: max(f_min, 30)) it is
    60 Hz."""
    return max(40.0, 2.0 * bands[0][0])


class SensorBandwidth(Cause):
    name = "sensor_bandwidth"
    impact = False
    bias_dominated = ()
    uses = "band levels after the roughness fit (a deficit fixed in frequency at both speeds)"

    def evidence(self, obs) -> dict:
        f = obs.f
        dsm = obs.dsm
        okf = (f >= 40) & (f <= 1000)
        ref = np.median(dsm[(f >= 40) & (f <= 120)])
        below = okf & (dsm < ref - 3.0)
        fc = None
        if below.any():
            # first frequency after which the deficit stays below -3 dB
            idx = np.flatnonzero(okf)
            stay = [i for i in idx if np.all(dsm[i:idx[-1] + 1] < ref - 3.0)]
            fc = float(f[stay[0]]) if stay else None
        return {"corner_estimate_hz": fc, "deficit_at_fmax_db": float(dsm[okf][-1] - ref),
                "score": max(0.0, -(dsm[okf][-1] - ref)) / 20}

    def fit(self, ctx: Ctx, base: Extension, ev: dict) -> Fit:
        kind = "time" if self.metric == "impact" else self.metric
        J = lambda e: misfit(ctx, base.merged(e), kind)  # noqa: E731
        cause = self.name
        best = None
        for order in (1, 2, 3, 4):
            # corners from twice the lowest compared frequency (corner_search_low)
            lo_fc = corner_search_low(ctx.recs[0].bands)
            x, val = minimize_scalar(lambda lf: J(Extension(sensor_fc=math.exp(lf), sensor_order=order)), math.log(lo_fc), math.log(SENSOR_FC_MAX))
            if best is None or val < best[2]:
                best = (order, math.exp(x), val)
        return Fit(cause, Extension(sensor_fc=best[1], sensor_order=best[0]), {"corner_frequency_hz": best[1], "order": best[0]})

    def significant(self, fit: Fit, opt, ev: dict | None = None, bands=None, ctx: Ctx | None = None) -> tuple[bool, str]:
        lo_fc = 2.0 * bands[0][0] * 1.05 if bands is not None else 0.0
        return (lo_fc < fit.parameters["corner_frequency_hz"] < 0.8 * opt.f_max,
                "corner below 0.8 f_max and above twice the lowest compared frequency (else it trades against the roughness slope)")

    def agree(self, a: Fit, b: Fit, res: Resolution | None = None) -> tuple[bool, str]:
        """The same corner within half a 1/6-octave band (HALF_BAND: at the corner the deficit
        is 3 dB, placed by the bands around it); the order is not compared (it trades against
        the corner over the bands above it)."""
        fa, fb = a.parameters["corner_frequency_hz"], b.parameters["corner_frequency_hz"]
        r = max(fa / fb, fb / fa)
        return r <= HALF_BAND, (f"corners {fa:.1f} and {fb:.1f} Hz, ratio {r:.3f} "
                                f"({'<=' if r <= HALF_BAND else '>'} {HALF_BAND:.3f}, half a 1/6-octave band)")

    def search_bounds(self, fit: Fit, ctx: Ctx) -> dict[str, SearchBound]:
        """The corner over [corner_search_low, SENSOR_FC_MAX] (searched in log), at half a
        1/6-octave band (HALF_BAND, the resolution of :meth:`agree`)."""
        return {"corner_frequency_hz": SearchBound(corner_search_low(ctx.recs[0].bands), SENSOR_FC_MAX, HALF_BAND, True,
                                                   "half a 1/6-octave band (HALF_BAND)")}

    def param_space(self, fit: Fit, ctx: Ctx, base: Extension):
        P = fit.parameters
        order = P["order"]
        return (np.array([math.log(P["corner_frequency_hz"])]),
                lambda z: Extension(sensor_fc=math.exp(z[0]), sensor_order=order), [0.02], "spectrum",
                lambda z: {"corner_frequency_hz": math.exp(z[0])})

    def scenario_changes(self, nominal, P: dict) -> tuple[dict, list[str]]:
        return {f"sensors.{i}.bandwidth": min(P["corner_frequency_hz"], s.fs / 2) for i, s in enumerate(nominal.sensors)}, []


CAUSE = SensorBandwidth()
