"""Nuisance parameters of the model itself, fitted on a data set before the causes that need them.

The unsprung mass of the passing wheels. The diagnosis knows the scenario's nominal car; the
passing consist's cars differ (motor cars carry the traction motor and gearbox on or near the
axle, trailer cars do not: world 2's fleet has 950 and 775 kg per wheel against the nominal
car's 850, ``tests/diagnosis/world2``), and each passage may be another consist. The unsprung
mass m1 sets the wheel–track (P2) resonance, f_P2 ≈ (1/2π)√(k_t/(m1 + m_t)) with k_t, m_t the
track's dynamic stiffness and mass at the contact: a ±10 % mass moves P2 by ∓5 %, which is what
a ballast factor of 0.80 or 1.23 does on world 2's nominal track (docs/diagnosis.md, "Timoshenko
rail"). Left out of the model, the ballast-stiffness and damping fits follow the consist instead
of the track. Fitted here on a data set's band levels (after the roughness fit) over ``UNSPRUNG_BOUNDS``,
only for the causes whose claim rests on P2 (``Cause.fits_unsprung``: the stiffness and damping
factors, causes/base.py ``FactorCause``): their gain is measured against the model with the mass
fitted too (:func:`unsprung_base`), so the mass alone earns them nothing, and they refit it
jointly with their factor. Every other cause is fitted and scored on the nominal car: an impact
or a chain low-pass is told apart by its timing or by bands far above P2, and a mass fitted on a
nominal vehicle is noise that would move their parameters (tests/diagnosis/test_unsprung.py
checks that a world-1 rail-joint fit is the same with the mass forced to its bound).
"""
from __future__ import annotations

import math
from dataclasses import replace

from solvers.diagnosis.context import Ctx, misfit
from solvers.diagnosis.model import Extension
from solvers.diagnosis.search import minimize_scalar

#: Range of the unsprung-mass factor on the scenario's car [-]: log-symmetric ±25 %, wider than
#: the spread of one fleet's car types (world 2: 775–950 kg per wheel, 0.91–1.12 of its nominal
#: 850 kg) and narrow enough not to stand in for a track change (the P2 frequency moves by at
#: most ∓12 %).
UNSPRUNG_BOUNDS = (0.8, 1.25)
#: grid points of the bounded scalar search (then refined between the best point's neighbours)
UNSPRUNG_GRID = 5


def fit_unsprung(ctx: Ctx, ext: Extension, kind: str = "spectrum") -> float:
    """The unsprung-mass factor that, with everything else of ``ext`` fixed, minimises the
    misfit ``kind`` of ``ctx`` [-] (searched in log over :data:`UNSPRUNG_BOUNDS`)."""
    lo, hi = (math.log(b) for b in UNSPRUNG_BOUNDS)
    x, _ = minimize_scalar(lambda lu: misfit(ctx, replace(ext, unsprung_factor=math.exp(lu)), kind),
                           lo, hi, n_grid=UNSPRUNG_GRID)
    return math.exp(x)


def unsprung_base(ctx: Ctx, base: Extension, kind: str = "spectrum") -> Extension:
    """``base`` with its unsprung-mass factor fitted on ``ctx`` (:func:`fit_unsprung` from the
    whole range, everything else of ``base`` fixed): the model a P2 cause's gain is measured
    against. Cached on the data set's first record per window, model and misfit (the stiffness
    and the damping candidate of a round read the same one)."""
    cache = ctx.recs[0].cache
    key = ("UNSPRUNG_BASE", ctx.i0, ctx.i1, repr(base), kind)
    if key not in cache:
        cache[key] = replace(base, unsprung_factor=fit_unsprung(ctx, replace(base, unsprung_factor=1.0), kind))
    return cache[key]
