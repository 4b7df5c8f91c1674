"""``core._evaluate_fit`` with everything but the claim rule stubbed (shared by the claim-rule tests).

The cause's fit returns ``params`` on the extension ``ext``, its transfer returns ``ext``, the
retune and the unsprung-mass base are the identity, the second (agreement) fit is recorded and
refused, and ``misfit(ctx, e, kind)`` gives every misfit: only the claim rule's branching runs.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from solvers.diagnosis import core
from solvers.diagnosis.causes import Fit
from solvers.diagnosis.causes.base import Cause
from solvers.diagnosis.model import Extension


def evaluate_stubbed(monkeypatch, cause, ext, params, misfit, opt):
    """(the round-0 row of ``cause``, the causes whose second fit ran)."""
    monkeypatch.setattr(core, "fit_cause", lambda c, ctx, base, ev: Fit(c, ext, dict(params)))
    monkeypatch.setattr(core, "transfer", lambda fit, val, base: ext)
    monkeypatch.setattr(Cause, "retune", lambda self, ctx, e: e)
    # the stiffness and damping candidates' unsprung-mass fit (a model run) left out too
    monkeypatch.setattr(Cause, "nuisance_base", lambda self, ctx, base: base)
    monkeypatch.setattr(core, "misfit", misfit)
    ran = []

    def fake_agreement(c, fit, cal, val, base_val, opt):
        ran.append(c)
        return {"agreement": False, "agreement_reason": "stub", "validation_fit_parameters": {},
                "validation_fit_significant": False, "agreement_seconds": 0.0}
    monkeypatch.setattr(core, "_agreement", fake_agreement)
    ctx = SimpleNamespace(recs=[SimpleNamespace(bands=(np.array([20.0]), np.array([1000.0])))])
    return core._evaluate_fit(cause, ctx, ctx, Extension(), {}, opt), ran
