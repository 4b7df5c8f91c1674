"""Bounded scalar search shared by the causes and the nuisance fits: a grid, then Brent's
bounded method (``scipy.optimize.minimize_scalar``) between the grid point's neighbours.

The grid first, because the misfits of a defect's size or a factor are not unimodal over the
whole range (a sinusoid's wavelength, a corner frequency against the band edges): Brent alone
finds the local minimum nearest its start.
"""
from __future__ import annotations

import numpy as np
from scipy import optimize


def minimize_scalar(fun, lo, hi, n_grid=9):
    """(x, fun(x)) of the least ``fun`` on [lo, hi]: ``n_grid`` points, then Brent between the
    best point's neighbours (xatol 1e-3 of the range); the grid point when Brent does no better."""
    xs = np.linspace(lo, hi, n_grid)
    vals = [fun(x) for x in xs]
    i = int(np.argmin(vals))
    a, b = xs[max(i - 1, 0)], xs[min(i + 1, n_grid - 1)]
    r = optimize.minimize_scalar(fun, bounds=(a, b), method="bounded", options={"xatol": (hi - lo) * 1e-3})
    return (float(r.x), float(r.fun)) if r.fun <= vals[i] else (float(xs[i]), float(vals[i]))
