r"""Analysis ``turnout_passage``: the train passing a crossing in the time-domain model (paper 001, method A in spirit).

The crossing is an input profile e(x) (up positive) of the wheel's contact path, with s = x − x_A
measured from the gap's edge A:

    −L_dip ≤ s < 0        e = −h_dip·(1 − cos(π(s + L_dip)/L_dip))/2      (wing rail sloping away)
    0 ≤ s < L             e = −d·(1 − s/L)                                  (gap: the nose/ramp lies d lower
                                                                            at A and climbs back over L)
    L ≤ s < L + L_nose    e = h_nose·(1 − cos(2π(s − L)/L_nose))/2          (raised nose, transfer)

The time-domain model (:func:`solvers.track.timedomain.simulate`: moving Hertz contacts with loss of
contact, the whole train, absorbing track ends) flies the wheel over the step at A and lands it on
the ramp by itself. The track carries the turnout's bearers, ballast per area and crossing block
(:func:`solvers.turnout.modes.build_turnout_track`). x_A is placed so that the flight of
:mod:`solvers.turnout.impact` at the scenario speed lands on the reference sleeper (x = 0), where
the crossing-nose accelerometer sits.

Where both apply (a stiff track, short flight) the passage's landing point and vertical velocity
are compared with the impact model (validation case ``turnout-passage-vs-impact``).
"""
from __future__ import annotations

import math

import numpy as np

from solvers.config import G_STANDARD, Scenario
from solvers.timeseries import RailProfile
from solvers.results import ProcessingStep, Provenance, Result
from solvers.run import register

MODEL = ("TrackVib crossing passage: time-domain vehicle-track model (paper 002 eqs 1-8) with the crossing as an input "
         "profile and the turnout's bearers (paper 001, method A in spirit)")


def crossing_elevation(s, d, L, dip_depth=0.0, dip_length=0.5, nose_rise=0.0, nose_length=0.4):
    """Elevation e(s) [m] (up positive) of the contact path at s [m] from the gap's edge (module docstring)."""
    s = np.asarray(s, float)
    e = np.zeros_like(s)
    if dip_depth > 0:
        m = (s >= -dip_length) & (s < 0)
        e[m] = -dip_depth * (1 - np.cos(math.pi * (s[m] + dip_length) / dip_length)) / 2
    m = (s >= 0) & (s < L)
    e[m] = -d * (1 - s[m] / L)
    if nose_rise > 0:
        m = (s >= L) & (s < L + nose_length)
        e[m] = nose_rise * (1 - np.cos(2 * math.pi * (s[m] - L) / nose_length)) / 2
    return e


def flange_bearing_profile(x_c: float, prof, span: float = 1e4) -> RailProfile:
    """A flange-bearing crossing: the contact path rises by ``lift`` over ``ramp_in``, stays for ``flat``
    and returns over ``ramp_out`` (piecewise linear: the wheel's vertical velocity changes by V·lift/ramp
    at each kink); the flat is centred on x_c [m]."""
    x0 = x_c - prof.flat / 2 - prof.ramp_in
    xs = [-span, x0, x0 + prof.ramp_in, x0 + prof.ramp_in + prof.flat, x0 + prof.ramp_in + prof.flat + prof.ramp_out, span]
    zs = [0.0, 0.0, prof.lift, prof.lift, 0.0, 0.0]
    return RailProfile(position=xs, elevation=zs)


def crossing_profile(x_A: float, d: float, L: float, prof, span: float = 1e4, step: float = 1e-3) -> RailProfile:
    """Samples of the crossing profile (module docstring) over ±span [m] around x_A [m]."""
    lo = -prof.dip_length if prof.dip_depth > 0 else 0.0
    hi = L + (prof.nose_length if prof.nose_rise > 0 else 0.0)
    s = np.arange(lo, hi + step / 2, step)
    s = s[s > 0]
    e = crossing_elevation(s, d, L, prof.dip_depth, prof.dip_length, prof.nose_rise, prof.nose_length)
    before = np.arange(lo, 0.0, step)
    e_before = crossing_elevation(before, d, L, prof.dip_depth, prof.dip_length, prof.nose_rise, prof.nose_length)
    # the step at the gap's edge: the dip's end, then the ramp's foot 1 µm later
    edge_lo = -prof.dip_depth if prof.dip_depth > 0 else 0.0
    xs = np.concatenate([[-span], before[:-1] if before.size else [], [-1e-6], [0.0], s, [hi + 1e-3], [span]]) + x_A
    zs = np.concatenate([[0.0], e_before[:-1] if before.size else [], [edge_lo], [-d], e, [0.0], [0.0]])
    keep = np.concatenate([[True], np.diff(xs) > 0])
    return RailProfile(position=xs[keep], elevation=zs[keep])


def run_turnout_passage(scenario: Scenario, progress=None) -> Result:
    from solvers.signals.filters import lowpass
    from solvers.track.timedomain import simulate
    from solvers.turnout.analysis import crossing_drop, levels_table, vehicle_per_wheel
    from solvers.turnout.impact import flange_gap_impact
    from solvers.turnout.modes import build_turnout_track

    a = scenario.analysis
    if scenario.rail_profile is not None:
        raise ValueError("rail_profile: the turnout passage builds the rail profile from analysis.crossing; leave rail_profile empty")
    veh = vehicle_per_wheel(scenario)
    d = crossing_drop(scenario)
    L = a.crossing.ramp_length
    V = scenario.speed
    at = flange_gap_impact(V, d, L, **veh, g=G_STANDARD)
    flange = a.profile.kind == "flange_bearing"
    if flange:
        if a.profile.lift <= 0:
            raise ValueError("analysis.profile.lift: a flange-bearing crossing needs a lift > 0 [m]")
        x_A = -(a.profile.ramp_in + a.profile.flat / 2)   # the transfer's start; the flat is centred on the sensor
        prof = flange_bearing_profile(0.0, a.profile)
    else:
        x_A = -at.x
        prof = crossing_profile(x_A, d, L, a.profile)
    sc = scenario.model_copy(update={"rail_profile": prof})

    def builder(track, k0, k1, **kw):
        return build_turnout_track(track, k0, k1, a.support, **kw)[0]

    sim = simulate(sc, a.options, progress=None if progress is None else (lambda f, m: progress(0.9 * f, m)),
                   rec_sleepers=1, extra_rail_x=[0.0], track_builder=builder)
    dt = sim.dt
    acc_up = -sim.acceleration("rail@0.0")
    fs = 1 / dt
    acc_lp = lowpass(acc_up, fs, a.f_lowpass) if a.f_lowpass < fs / 2 else acc_up
    t = sim.t
    x0w = sim.wheel_x[0]
    t_pass = (0.0 - x0w) / V
    half = a.window / 2
    per_axle = []
    for j, tj in enumerate(t_pass):
        m = (t >= tj - half) & (t <= tj + half)
        if m.sum() < 10:
            continue
        y = acc_lp[m]
        per_axle.append({"axle": j, "passage time [s]": float(tj), "max [g]": float(y.max()) / G_STANDARD,
                         "abs_min [g]": float(-y.min()) / G_STANDARD, "rms [g]": float(np.sqrt(np.mean(y * y))) / G_STANDARD})
    if not per_axle:
        raise ValueError("analysis.options.duration: no axle passes the crossing inside the simulated time")
    best = max(per_axle, key=lambda r: max(r["max [g]"], r["abs_min [g]"]))
    res = Result(kind="turnout_passage", scenario=sc.model_dump(mode="json"),
                 provenance=Provenance(model=MODEL, scenario_hash=scenario.scenario_hash(), steps=[
                     ProcessingStep(name="crossing_profile", parameters={"x_A_m": x_A, "drop_m": 0.0 if flange else d,
                                                                         "ramp_length_m": L, **a.profile.model_dump()}),
                     ProcessingStep(name="time_domain", parameters={"dt": a.options.dt, "integrator": a.options.integrator,
                                                                    "beam": a.options.beam, "contact": sim.info["contact_law"]}),
                     ProcessingStep(name="lowpass", parameters={"filter": "butterworth-4 zero-phase", "f_cut_hz": a.f_lowpass}),
                     ProcessingStep(name="levels", parameters={"window_s": a.window, "axle": best["axle"],
                                                               "sign": "acceleration up positive"})]))
    q = a.options.output_decimation  # stored series only; the levels above use every model sample
    rate = "model rate" if q == 1 else f"every {q}th model sample"
    res.add("time", t[::q], quantity="time", unit="s")
    res.add("crossing.acceleration", acc_up[::q], quantity="acceleration", unit="m/s^2", axis="time",
            label=f"crossing-nose vertical acceleration (up +), {rate}", group="accelerogram")
    res.add("crossing.acceleration_lowpass", acc_lp[::q], quantity="acceleration", unit="m/s^2", axis="time",
            label=f"crossing-nose vertical acceleration (up +), low-passed {a.f_lowpass:g} Hz", group="accelerogram")
    for j in range(sim.force.shape[1]):
        res.add(f"contact_force.wheel{j}", sim.force[::q, j], quantity="force", unit="N", axis="time",
                label=f"wheel {j} contact force", group="force")
    res.add("wheel0.displacement", sim.series("wheel0")[::q], quantity="displacement", unit="m", axis="time",
            label="wheel 0 vertical displacement (down +)", group="displacement")
    res.add("crossing.displacement", sim.series("rail@0.0")[::q], quantity="displacement", unit="m", axis="time",
            label="crossing-nose deflection (down +)", group="displacement")
    xs = np.linspace(x_A - 1.0, x_A + (a.profile.ramp_in + a.profile.flat + a.profile.ramp_out if flange else L) + 1.0, 801)
    res.add("profile.x", xs, quantity="position", unit="m")
    res.add("profile.elevation", np.interp(xs, prof.position, prof.elevation), quantity="elevation", unit="m",
            axis="profile.x", label="crossing contact-path profile (up +)", group="profile")
    res.tables["axles"] = per_axle
    gmax, gmin, grms = best["max [g]"], best["abs_min [g]"], best["rms [g]"]
    P = sim.static_load
    res.metrics.update({"crossing.max_acceleration [g]": gmax, "crossing.abs_min_acceleration [g]": gmin,
                        "crossing.rms_acceleration [g]": grms, "max_contact_force [N]": float(sim.force.max()),
                        "static_wheel_load [N]": float(P.max()), "dynamic_factor [-]": float((sim.force / P[None, :]).max()),
                        "drop [m]": 0.0 if flange else d, "gap_edge_x [m]": x_A})
    # the first wheel's flight: lift-off after the edge, landing when the force returns
    f0 = sim.force[:, 0]
    xw0 = sim.wheel_x[:, 0]
    i_edge = int(np.searchsorted(xw0, x_A))
    off = np.where(f0[i_edge:] <= 0)[0]
    if flange:
        if off.size:
            res.warnings.append("the first wheel lost contact over the flange-bearing crossing")
    elif off.size:
        i_off = i_edge + int(off[0])
        on = np.where(f0[i_off:] > 0)[0]
        if on.size:
            i_on = i_off + int(on[0])
            vw = sim.velocity("wheel0")
            # the wheel's sag below the undeformed surface at lift-off (rail deflection + Hertz approach):
            # z_w = u + δ − e (z down, e up, e as the time-domain model applies it)
            from solvers.track.timedomain import Irregularity
            j = max(i_edge - 1, 0)
            sag = float(sim.series("wheel0")[j] + Irregularity(sc, xw0[j] - 1, xw0[j] + 1)(np.array([xw0[j]]))[0])
            res.metrics["passage.lift_off_sag [m]"] = sag
            if d > sag:
                eff = flange_gap_impact(V, d - sag, L, **veh, g=G_STANDARD)
                res.metrics.update({"impact_model_from_sag.x [m]": eff.x, "impact_model_from_sag.vz [m/s]": eff.vz})
            else:
                res.warnings.append(f"the wheel sags {sag * 1e3:.3f} mm below the undeformed surface at lift-off, more than the "
                                    f"drop ({d * 1e3:.3f} mm): the flight is the track's rebound, outside the impact model")
            res.metrics.update({"passage.landing_x [m]": float(xw0[i_on] - x_A),
                                "passage.landing_vz [m/s]": float(vw[i_on] - vw[max(i_edge - 1, 0)]),
                                "passage.flight_time [s]": float((i_on - i_edge) * dt),
                                "impact_model.x [m]": at.x, "impact_model.vz [m/s]": at.vz, "impact_model.flight_time [s]": at.t})
    elif not flange:
        res.warnings.append("the first wheel did not lose contact at the gap (drop too small for the speed, or a dip as deep as the drop)")
    if a.measured is not None:
        levels_table(res, a.measured, gmax, gmin, grms)
    res.info.update(sim.info)
    if progress:
        progress(1.0, "done")
    return res


def turnout_passage_cost(scenario):
    from solvers.costs import time_domain_cost
    from solvers.turnout.analysis import crossing_drop
    if scenario.rail_profile is not None:
        raise ValueError("rail_profile: the turnout passage builds the rail profile from analysis.crossing; leave rail_profile empty")
    crossing_drop(scenario)
    return time_domain_cost(scenario, scenario.analysis.options, rec_sleepers=1)


register("turnout_passage", run_turnout_passage, estimate=turnout_passage_cost)
