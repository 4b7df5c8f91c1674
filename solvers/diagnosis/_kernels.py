"""Compiled loops of the diagnosis' forward model (numba): the only module of
``solvers.diagnosis`` that imports numba (DESIGN.md §2: a compiled-kernel library behind one
small module, like ``solvers/track/_kernels.py``).

numba is imported on the first call of :func:`compiled`, so importing the diagnosis costs no
compiler start-up; a diagnosis that needs a loop (the voided sleeper's contact) pays it once.
"""
from __future__ import annotations

_COMPILED: dict = {}


def compiled(fn):
    """``fn`` (a NumPy-only function of arrays and floats) compiled by numba on first use."""
    if fn not in _COMPILED:
        import numba
        _COMPILED[fn] = numba.njit(cache=True, nogil=True, fastmath=False)(fn)
    return _COMPILED[fn]
