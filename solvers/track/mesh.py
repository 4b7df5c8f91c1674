"""How many rail elements per sleeper span a frequency needs: the FE dispersion error.

The pinned–pinned resonances of a discretely supported rail lie where a free-rail bending
wave fits the sleeper span: wavelength 2d (first), d (second), … The supports shift them only
slightly, so the frequency error the mesh makes at a pinned–pinned dip is that of the free FE
rail at the same wavenumber. For an infinite chain of equal elements (length h) the Bloch
wave u_n = û·e^{-ikhn} gives the 2×2 Hermitian eigenproblem

    [K₂₂ + K₁₁ + K₁₂·e^{-ikh} + K₂₁·e^{ikh}] û = ω²·[M₂₂ + M₁₁] û

(K_ab the 2×2 blocks of the element stiffness, M the lumped masses of
``solvers.track.model.beam_element``); its lower root is the FE bending branch ω_h(k). The
exact branch ω(k) of the continuous beam is the lower root of

    Euler:      EI·k⁴ = ρA·ω²
    Timoshenko: EI·k⁴ − (ρI + EIρ/(κG))·ω²k² − ρA·ω² + ρ²I·ω⁴/(κG) = 0.

The relative error ω_h(k)/ω(k) − 1 at the wavenumber of the highest requested frequency is
the accuracy the mesh gives the pinned–pinned dips up to that frequency (the error grows with
k, so lower dips are more accurate). ``elements_per_span`` picks the fewest elements that keep
|error| ≤ ``PP_TOLERANCE``.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from solvers.track.model import beam_element, rail_wavenumber

PP_TOLERANCE = 0.005      # accuracy of the pinned–pinned dip frequencies the default mesh keeps [-]
MAX_ELEMENTS_PER_SPAN = 64  # the schema's upper bound of n_elements_per_span


def exact_frequency(rail, k, beam="timoshenko"):
    """Circular frequency ω [rad/s] of the free bending wave of wavenumber k [rad/m] (lower branch)."""
    EI = rail.E * rail.second_moment
    rA = rail.density * rail.area
    if beam == "euler":
        return math.sqrt(EI * k ** 4 / rA)
    rI = rail.density * rail.second_moment
    kG = rail.shear_coefficient * rail.G
    a = rI * rail.density / kG
    b = -(rI * k * k + EI * rail.density * k * k / kG + rA)
    c = EI * k ** 4
    w2 = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
    return math.sqrt(w2)


def fe_frequency(rail, k, h, beam="timoshenko"):
    """Circular frequency ω_h [rad/s] of the FE rail (elements of length h [m]) at wavenumber k [rad/m]."""
    ke, me = beam_element(rail.E, rail.second_moment, rail.G, rail.area, rail.shear_coefficient,
                          rail.density, h, beam)
    z = np.exp(-1j * k * h)
    K = ke[2:, 2:] + ke[:2, :2] + ke[:2, 2:] * z + ke[2:, :2] * np.conj(z)
    m = me[:2] + me[2:]
    Ms = np.diag(1 / np.sqrt(m))
    w2 = np.linalg.eigvalsh(Ms @ K @ Ms)
    return float(math.sqrt(max(w2.min(), 0.0)))


def dispersion_error(rail, spacing, n_e, f, beam="timoshenko"):
    """Relative frequency error ω_h/ω − 1 [-] of the mesh (n_e elements per span) at the bending wave of f [Hz]."""
    k = rail_wavenumber(rail, f, beam)
    return fe_frequency(rail, k, spacing / n_e, beam) / exact_frequency(rail, k, beam) - 1.0


def elements_per_span(rail, spacing, f_max, beam="timoshenko", tol=PP_TOLERANCE):
    """Fewest rail elements per sleeper span (≥ 4) whose dispersion error at f_max [Hz] is within tol.

    Returns (n_e, error). ValueError when even MAX_ELEMENTS_PER_SPAN cannot reach tol.
    Remembered per (rail, spacing, f_max, beam, tol): the search solves up to 61 eigenproblems,
    and every submission of a receptance is costed with it (a rail is frozen, so equal
    arguments give the same answer).
    """
    try:
        return _elements_per_span(rail, float(spacing), float(f_max), beam, float(tol))
    except TypeError:  # an argument that cannot be a cache key (not hashable)
        return _search_elements(rail, spacing, f_max, beam, tol)


@functools.lru_cache(maxsize=256)
def _elements_per_span(rail, spacing, f_max, beam, tol):
    return _search_elements(rail, spacing, f_max, beam, tol)


def _search_elements(rail, spacing, f_max, beam, tol):
    for n_e in range(4, MAX_ELEMENTS_PER_SPAN + 1):
        err = dispersion_error(rail, spacing, n_e, f_max, beam)
        if abs(err) <= tol:
            return n_e, err
    raise ValueError(f"analysis.f_max = {f_max} Hz: even {MAX_ELEMENTS_PER_SPAN} rail elements per span leave a "
                     f"pinned–pinned frequency error above {tol:.1%}; lower analysis.f_max")
