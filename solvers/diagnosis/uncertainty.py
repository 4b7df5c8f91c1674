"""Uncertainty of a finding's parameters: Gauss–Newton covariance with correlated residuals.

:func:`parameter_uncertainty` takes a fitted cause's own parametrisation
(:meth:`~solvers.diagnosis.causes.base.Cause.param_space`), differentiates its misfit vector
and maps the covariance to the reported parameters (delta method). It is the spread the data's
residual allows, not the surrogate's model-form bias: each cause names the parameters whose
truth-world error is many times this spread (``Cause.bias_dominated``).
"""
from __future__ import annotations

import math

import numpy as np

from solvers.diagnosis.causes import get
from solvers.diagnosis.causes.base import Fit
from solvers.diagnosis.context import Ctx, misfit_vectors
from solvers.diagnosis.model import Extension


def effective_samples(r: np.ndarray) -> tuple[float, float]:
    """(n_eff, τ) of a residual series: n_eff = n / τ, τ = 1 + 2 Σ_k ρ_k (Bartlett).

    ρ_k is the sample autocorrelation (biased estimator, mean removed). The sum runs over the
    initial positive sequence (k = 1 … up to the first ρ_k ≤ 0, at most n/4 lags): beyond it the
    estimates are noise, and for the band-passed residuals of the time misfit the sum over all
    lags tends to −1/2 (no power at zero frequency), which is not the correlation that matters for
    a parameter whose sensitivity lies in the same band. τ ≥ 1 (never credited with more than n).
    """
    x = np.asarray(r, float) - float(np.mean(r))
    n = x.size
    if n < 3 or not np.any(x):
        return float(n), 1.0
    m = 1 << int(math.ceil(math.log2(2 * n)))
    X = np.fft.rfft(x, m)
    acf = np.fft.irfft(X * np.conj(X), m)[:n]
    rho = acf / acf[0]
    K = max(1, n // 4)
    neg = np.flatnonzero(rho[1:K + 1] <= 0.0)
    k_end = int(neg[0]) if neg.size else K
    tau = max(1.0, 1.0 + 2.0 * float(np.sum(rho[1:1 + k_end])))
    return n / tau, tau


def gauss_newton_covariance(J: np.ndarray, r: np.ndarray, n_constraints: int = 0) -> np.ndarray:
    """Covariance of least-squares parameters: s²·τ·(JᵀJ)⁻¹ at the optimum.

    J: (n, p) Jacobian of the residual vector r (n,) with respect to the parameters. The
    residual variance s² = Σr²/(n − p − n_constraints) is that of independent samples; the
    residuals of a time series are correlated, so it is inflated by τ = n/n_eff
    (:func:`effective_samples`): the data carry n_eff independent samples, not n.
    ``n_constraints``: linear constraints already imposed on r (e.g. 1 for a removed mean).
    """
    J = np.atleast_2d(np.asarray(J, float))
    if J.shape[0] != np.size(r):
        J = J.T
    r = np.asarray(r, float)
    n, p = J.shape
    dof = max(n - p - n_constraints, 1)
    s2 = float(r @ r) / dof
    _, tau = effective_samples(r)
    return s2 * tau * np.linalg.pinv(J.T @ J)


UNCERTAINTY_NOTE = ("1-sigma from the calibration residual: Gauss-Newton covariance s^2 (J^T J)^-1 "
                    "at the optimum, s^2 inflated by n/n_eff for the residual's autocorrelation; "
                    "excludes the surrogate's model-form bias.")


def parameter_uncertainty(fit: Fit, ctx: Ctx, base: Extension) -> dict:
    """1-σ uncertainty of the fitted continuous parameters [their own units].

    Gauss–Newton covariance s²·τ·(JᵀJ)⁻¹ (:func:`gauss_newton_covariance`) of the fit's misfit
    vector at the optimum, Jacobian by central differences in the fit's parametrisation (log
    for factors, amplitudes, corner, gap), mapped to the reported parameters by the delta
    method. 2p misfit evaluations. Integer parameters (axle, order, sleeper) get none. It is
    the spread the data's residual allows, not the bias of the surrogate's model-form error
    (docs/diagnosis.md).
    """
    sp = get(fit.cause).param_space(fit, ctx, base)
    if sp is None:
        return {}
    z0, make, steps, kind, rep = sp
    r0 = misfit_vectors(ctx, base.merged(make(z0)), kind)
    cols = []
    for i, h in enumerate(steps):
        zp, zm = z0.copy(), z0.copy()
        zp[i] += h
        zm[i] -= h
        vp = misfit_vectors(ctx, base.merged(make(zp)), kind)
        vm = misfit_vectors(ctx, base.merged(make(zm)), kind)
        if not vp.shape == vm.shape == r0.shape:
            # the envelope misfit with a fitted lag (no wheel detector) compares the samples the
            # lag and the mask leave, so its length moves with the parameters: no Jacobian
            raise ValueError(f"the {kind} misfit vector changes length with the parameters "
                             f"({vm.size}, {r0.size}, {vp.size} samples): no Gauss-Newton covariance")
        cols.append((vp - vm) / (2 * h))
    J = np.stack(cols, axis=1)
    # a removed mean per record (spectrum), or the one of the channel ratio (transfer)
    cov = gauss_newton_covariance(J, r0, n_constraints={"spectrum": len(ctx.recs), "transfer": 1}.get(kind, 0))
    # delta method: reported q(θ), G = ∂q/∂θ (no model runs)
    q0 = rep(z0)
    keys = list(q0)
    G = np.zeros((len(keys), z0.size))
    for i, h in enumerate(steps):
        zp, zm = z0.copy(), z0.copy()
        zp[i] += 1e-3 * h
        zm[i] -= 1e-3 * h
        qp, qm = rep(zp), rep(zm)
        G[:, i] = [(qp[k] - qm[k]) / (2e-3 * h) for k in keys]
    var = np.einsum("ij,jk,ik->i", G, cov, G)
    return {k: float(math.sqrt(max(vv, 0.0))) for k, vv in zip(keys, var) if np.isfinite(vv) and vv > 0}
