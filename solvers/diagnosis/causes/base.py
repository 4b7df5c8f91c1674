"""One cause of the catalogue behind a small interface: :class:`Cause`.

A cause module (``solvers/diagnosis/causes/<name>.py``) holds everything about its cause:
the evidence it reads from the residual of the model under test (:meth:`Cause.evidence`), its
model extension fitted on the calibration data (:meth:`Cause.fit`), what of it is refitted on
the validation data (:meth:`Cause.transfer`, the nuisance parameters), the claim test on its
own parameters and evidence (:meth:`Cause.significant`), its parametrisation for the
uncertainty (:meth:`Cause.param_space`), the parameters whose statistical spread is not their
error (:attr:`Cause.bias_dominated`) and how a finding is written into a scenario
(:meth:`Cause.scenario_changes`), and the agreement test of two independent fits of the cause
(:meth:`Cause.agree`, with :attr:`Cause.agreement_claims` saying whether agreement may be a
claim basis), and the range each key parameter was searched over (:meth:`Cause.search_bounds`:
core refuses a claim whose key parameter lies at a bound). The orchestrator (:mod:`solvers.diagnosis.core`) knows
causes only through this interface and the registry (:data:`solvers.diagnosis.causes.REGISTRY`).

To add a cause: a module with a :class:`Cause` subclass, registered in ``causes/__init__.py``,
its name and primary metric in ``solvers.diagnosis_schema`` (CAUSES, PRIMARY_METRIC,
MIN_GAIN_PCT), and a truth-world effect in ``tests/diagnosis`` (world 1) and
``tests/diagnosis/world2`` (world 2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solvers.diagnosis.context import Ctx, envelope, misfit, sosfiltfilt
from solvers.diagnosis.inputs import PRIMARY_METRIC
from solvers.diagnosis.model import Extension
from solvers.diagnosis.nuisance import fit_unsprung, unsprung_base
from solvers.diagnosis.search import minimize_scalar


@dataclass
class Fit:
    cause: str
    ext: Extension                 # the extension alone (to merge onto the base)
    parameters: dict
    nuisance: str = ""             # what is refitted on the validation data
    channel: str | None = None     # the one channel location the extension acts on (None: every channel)


@dataclass(frozen=True)
class Resolution:
    """What limits how well two independent fits of one cause can agree: the data sets'
    durations, speeds and sampling rate (the agreement tolerances derive from them)."""

    duration_s: float              # the shorter of the two data sets' windows [s]
    speeds_m_s: tuple              # the two data sets' reported speeds [m/s]
    fs: float                      # sampling rate [Hz]

    @classmethod
    def of(cls, a: Ctx, b: Ctx) -> "Resolution":
        fs = float(a.recs[0].fs)
        return cls(min(a.i1 - a.i0, b.i1 - b.i0) / fs, (float(a.speed), float(b.speed)), fs)


#: Ratio of two corner or peak frequencies fitted on the 1/6-octave band levels that counts as
#: the same [-]: half a band (2^(1/12) = 1.059). A peak or a corner is placed by the levels of
#: the bands it straddles, so two fits of one feature land within half a band of each other;
#: two features a band apart or more are different features.
HALF_BAND = 2 ** (1 / 12)


@dataclass(frozen=True)
class SearchBound:
    """The range one key parameter of a fit was searched over, and the resolution within which
    a fitted value counts as lying at a bound of it (core: a claim whose key parameter lies at a
    bound is refused, ``core.bound_test``).

    ``resolution`` is the cause's own stated resolution of that parameter, the tolerance its
    :meth:`Cause.agree` uses ("two values closer than it are one value at the cause's
    resolution"): a ratio (> 1) where ``log``, else an absolute distance in the parameter's
    unit. A value that close to the bound cannot be told from the bound value, and a fit that
    reaches the edge of its range says the optimum may lie beyond it (or the extension is
    soaking up another effect): it is no evidence of the parameter's value."""

    lo: float
    hi: float
    resolution: float
    log: bool = True
    why: str = ""                  # where the resolution comes from, in words

    def at(self, x: float, sigma: float = 0.0) -> tuple[str, float, float] | None:
        """(``"lower"``/``"upper"``, the bound, the tolerance used) when ``x`` lies within
        max(resolution, ``sigma``) of a bound (or beyond it), else None. ``sigma``: the value's
        1-σ where known (a value whose 1-σ reaches the bound is not placed inside the range
        by the data either)."""
        if not (math.isfinite(x) and (x > 0 or not self.log)):
            return None
        if self.log:
            tol = max(math.log(self.resolution), (sigma / x) if sigma and sigma > 0 else 0.0)
            d_lo, d_hi = math.log(x / self.lo), math.log(self.hi / x)
        else:
            tol = max(self.resolution, sigma if sigma and sigma > 0 else 0.0)
            d_lo, d_hi = x - self.lo, self.hi - x
        if min(d_lo, d_hi) > tol:
            return None
        return ("lower", self.lo, tol) if d_lo <= d_hi else ("upper", self.hi, tol)


def ratio_agree(a: float, b: float, tol: float, what: str) -> tuple[bool, str]:
    """(same side of 1 and max(a/b, b/a) <= tol, in words): two factors on a nominal value."""
    if not (a > 0 and b > 0):
        return False, f"{what}: a non-positive value ({a:.4g}, {b:.4g})"
    r = max(a / b, b / a)
    side = (a > 1) == (b > 1)
    ok = side and r <= tol
    why = (f"{what} {a:.4g} and {b:.4g}: " + ("" if side else "on either side of the nominal, ")
           + f"ratio {r:.3f} {'<=' if r <= tol else '>'} {tol:.3f}")
    return ok, why


class Cause:
    """Interface of one cause; the defaults are those of a cause without nuisance parameters."""

    #: catalogue name (solvers.diagnosis_schema.CAUSES)
    name: str = ""
    #: an impact cause (flat, joint): judged on impulse timing; its band-level view may lose
    impact: bool = False
    #: reported parameters whose statistical 1-sigma is not their error (model-form bias)
    bias_dominated: tuple = ()
    #: which evidence the cause rests on, in words (docs and the result)
    uses: str = ""
    #: whether two agreeing independent fits (calibration and validation data) may claim the
    #: cause below its gain threshold (core: the "agreement" claim basis). False where fits on
    #: data WITHOUT the cause agree with each other too (a consistent model-form bias agrees
    #: with itself): benchmarks/calibrate_claims.py measures it on world 2's tuning cases
    agreement_claims: bool = True
    #: why agreement may or may not be a claim basis for this cause (the calibration's figures)
    agreement_note: str = ""
    #: whether the cause's claim rests on the wheel–track (P2) resonance, which the passing
    #: consist's unsprung mass moves too: then the cause is fitted and scored over a model with
    #: that mass fitted (:meth:`nuisance_base`; solvers.diagnosis.nuisance). False: the
    #: scenario's nominal car, so the mass cannot move the cause's parameters
    fits_unsprung: bool = False
    #: whether the other view of the data (core: the band levels for a cause fitted on the
    #: waveform, envelope or impacts; the waveform for a spectral one, where the model predicts
    #: it) may refuse the claim when the fit makes it worse. False where that view moves as much
    #: under the cause's parameter on data WITHOUT the cause as it does where the cause is
    #: present, so that its loss says nothing of the cause (the speed factor:
    #: speed_error.SPEED_OTHER_VIEW_NOTE)
    other_view_judges: bool = True

    @property
    def metric(self) -> str:
        """The primary misfit the cause's validated gain is measured on."""
        return PRIMARY_METRIC[self.name]

    def objective(self, ctx: Ctx, base: Extension):
        """e ↦ misfit of base + e on ctx in the metric the cause is fitted on (impacts: the
        waveform, sharp in position and phase; they are judged on the impact envelope)."""
        kind = "time" if self.metric == "impact" else self.metric
        return lambda e: misfit(ctx, base.merged(e), kind)

    def evidence(self, obs) -> dict:  # pragma: no cover - every cause overrides it
        raise NotImplementedError

    def fit(self, ctx: Ctx, base: Extension, ev: dict) -> Fit:  # pragma: no cover
        raise NotImplementedError

    def nuisance_base(self, ctx: Ctx, base: Extension) -> Extension:
        """The model this cause is fitted and scored over on ``ctx``: ``base``, with the
        unsprung mass fitted on ``ctx`` where the cause needs it (:attr:`fits_unsprung`)."""
        return unsprung_base(ctx, base, self.metric) if self.fits_unsprung else base

    def transfer(self, fit: Fit, val: Ctx, base: Extension) -> Extension:
        """The fitted extension for the validation data: only nuisance parameters refitted."""
        return fit.ext

    def retune(self, ctx: Ctx, ext: Extension) -> Extension:
        """``ext`` with this cause's per-run nuisance parameters re-fitted on ``ctx``, where the
        model already holds this cause and another cause has just changed it (default: none)."""
        return ext

    def significant(self, fit: Fit, opt, ev: dict | None = None, bands=None, ctx: Ctx | None = None) -> tuple[bool, str]:
        """(passes, rule in words): the effect test on the cause's own parameters/evidence."""
        return True, ""

    def param_space(self, fit: Fit, ctx: Ctx, base: Extension):
        """(θ0, θ ↦ Extension, steps, misfit kind, θ ↦ {reported parameter: value}), or None."""
        return None

    def evidence_claim(self, fit: Fit, cal: Ctx, val: Ctx, base: Extension, base_val: Extension,
                       min_gain_pct: float = 0.0) -> dict | None:
        """A claim basis on what the cause itself changes, for a cause whose effect the band
        levels and the waveform cannot show without the roughness's phase (core: the
        "evidence" basis, tried where the effect test passed and the gain basis did not).
        Measured on the validation data with the parameters fitted on the calibration data,
        like every claim. None: the cause has none; else {'passed': bool, 'test': str, ...}."""
        return None

    def agree(self, a: Fit, b: Fit, res: Resolution | None = None) -> tuple[bool, str]:
        """(agree, reason): whether two fits of this cause made independently on two data sets
        (calibration, validation) found the same cause — its key parameters equal within their
        resolution (``res``: the data's duration, speeds, sampling rate). Every cause states
        its own; the default refuses (no agreement test declared)."""
        return False, "no agreement test declared for this cause"

    def search_bounds(self, fit: Fit, ctx: Ctx) -> dict[str, SearchBound]:
        """{reported key parameter: :class:`SearchBound`}: the range the fit on ``ctx`` searched
        each key parameter over, with the resolution of :meth:`agree`. Core refuses a claim
        whose key parameter lies within it of a bound (``core.bound_test``). Default: none
        stated (no bound test)."""
        return {}

    def scenario_changes(self, nominal, P: dict, channel: str | None = None) -> tuple[dict, list[str]]:
        """(changes for solvers.config.with_changes, notes for the description); ``channel``:
        the finding's channel location, for a cause that acts on one channel (Fit.channel)."""
        return {}, []


class FactorCause(Cause):
    """A cause that is one factor on a track property of the model (``Extension.<field>``),
    fitted in log over ``bounds`` on the cause's metric, claimed when it leaves
    [1/effect, effect]."""

    field: str = ""                 # Extension field multiplied (ballast_factor, damping_factor)
    param: str = ""                 # reported parameter name
    bounds: tuple = (0.2, 5.0)      # factor range searched [-]
    effect: float = 1.15            # smallest factor that counts as an effect [-]
    effect_rule: str = ""
    fits_unsprung = True            # a softer ballast and a heavier wheel both lower P2

    def _ext(self, base: Extension, f: float, unsprung: float | None = None) -> Extension:
        u = base.unsprung_factor if unsprung is None else unsprung
        return Extension(**{self.field: f * getattr(base, self.field)}, unsprung_factor=u)

    def _fit_factor(self, ctx: Ctx, base: Extension, u: float) -> float:
        J = self.objective(ctx, base)
        x, _ = minimize_scalar(lambda lx: J(self._ext(base, math.exp(lx), u)), math.log(self.bounds[0]), math.log(self.bounds[1]))
        return math.exp(x)

    def fit(self, ctx: Ctx, base: Extension, ev: dict) -> Fit:
        """The factor jointly with the passage's unsprung mass (a nuisance: both move the P2
        resonance, solvers.diagnosis.nuisance): factor at the base's mass, the mass at that
        factor, the factor again at that mass (one round of coordinate descent; the mass
        was already fitted over the base, :meth:`nuisance_base`, so it moves little unless
        the track did)."""
        u0 = base.unsprung_factor
        f = self._fit_factor(ctx, base, u0)
        u = fit_unsprung(ctx, base.merged(self._ext(base, f, u0)), self.metric)
        if u != u0:
            f = self._fit_factor(ctx, base, u)
        return Fit(self.name, self._ext(base, f, u), {self.param: f},
                   nuisance="unsprung-mass factor (the passing consist's wheels) refitted on the validation data")

    def transfer(self, fit: Fit, val: Ctx, base: Extension) -> Extension:
        """The factor as fitted; the validation passage's unsprung mass refitted there (another
        consist may have passed)."""
        f = fit.parameters[self.param]
        u = fit_unsprung(val, base.merged(self._ext(base, f, base.unsprung_factor)), self.metric)
        return self._ext(base, f, u)

    def significant(self, fit: Fit, opt, ev: dict | None = None, bands=None, ctx: Ctx | None = None) -> tuple[bool, str]:
        return abs(math.log(fit.parameters[self.param])) > math.log(self.effect), self.effect_rule

    def agree(self, a: Fit, b: Fit, res: Resolution | None = None) -> tuple[bool, str]:
        """The same side of nominal and a ratio within ``effect``: the effect threshold is the
        smallest factor the cause tells from 1, so two factors closer than it are one value at
        the cause's resolution (stiffness 1.15: the track resonance f ∝ √k moves by 7 %, about
        half a 1/6-octave band, HALF_BAND; damping 1.3: the resonance peak's level, ∝ 1/ζ,
        by 2.3 dB)."""
        return ratio_agree(a.parameters[self.param], b.parameters[self.param], self.effect, self.param)

    def search_bounds(self, fit: Fit, ctx: Ctx) -> dict[str, SearchBound]:
        """The factor over ``bounds`` (searched in log), at the resolution of :meth:`agree`
        (``effect``: a factor within it of a bound is one value with the bound)."""
        return {self.param: SearchBound(self.bounds[0], self.bounds[1], self.effect, True,
                                        f"the factor's resolution, its effect threshold {self.effect:g}")}

    def param_space(self, fit: Fit, ctx: Ctx, base: Extension):
        """(log factor, log unsprung factor): the mass is fitted with the factor, so the
        factor's reported σ is its marginal one, the mass's share of the P2 shift included (the
        mass itself is a nuisance: not reported)."""
        return (np.array([math.log(fit.parameters[self.param]), math.log(fit.ext.unsprung_factor)]),
                lambda z: self._ext(base, math.exp(z[0]), math.exp(z[1])), [0.02, 0.02], self.metric,
                lambda z: {self.param: math.exp(z[0])})


def inside(x0, lo, hi):
    """A start point strictly inside the bounds [lo, hi] (least_squares refuses one outside)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    span = hi - lo
    return np.clip(np.asarray(x0, float), lo + 1e-6 * span, hi - 1e-6 * span)


def energy_matched_amplitude(ctx, base, make, a0):
    """Defect amplitude by energy matching where the defect acts [same unit as a0].

    A least-squares amplitude is shrunk by every timing or waveform mismatch between model and
    data (the fit trades amplitude for the uncorrelated part: the optimum is the correlation
    times the true ratio). Matching the energy of the residual to the energy of the modelled
    defect response in the samples where that response exceeds 20 % of its peak removes this
    bias; the surrogate is linear in the defect amplitude, so one ratio does it.
    """
    r = ctx.recs[0]
    w = slice(ctx.i0, ctx.i1)
    b0 = sosfiltfilt(r.sos, r.fw.run(base))[w]
    y = sosfiltfilt(r.sos, r.fw.run(base.merged(make(a0))))[w] - b0
    env = envelope(y, r.fs, 0.01)
    m = env > 0.2 * env.max()
    if not m.any() or not np.any(y[m]):
        return a0
    res = r.meas_bp[w] - b0
    # subtract the residual's own level outside the defect windows (model-form error and noise)
    floor = np.mean(res[~m] ** 2) if (~m).any() else 0.0
    ratio = math.sqrt(max(np.mean(res[m] ** 2) - floor, 0.0) / np.mean(y[m] ** 2))
    # a correction beyond a factor 3 means the defect explains little of the residual there:
    # keep the least-squares value rather than inflate a defect the data hardly show
    return a0 * ratio if 1 / 3 <= ratio <= 3 else a0
