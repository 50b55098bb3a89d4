"""SEDS objectives as CasADi per-sample functions, and their numpy references.

The symbolic side has two stages:

1. :func:`component_terms` maps ``theta`` to a packed vector ``terms`` of per-component
   quantities (log weights with normalising constants, ``mu_x``, inverse Cholesky factors,
   ``A_k``), computed once per evaluation, and to the stability constraints ``g``.
2. :func:`sample_function` is one sample's loss given ``terms``; mapped over the data with
   ``Function.map`` (``terms`` broadcast, outputs summed), the expression graph does not grow
   with the number of samples.

The NLP uses this form for the direction objective.  The likelihood and MSE are evaluated in
natural parameters built from ``terms`` (:mod:`seds_casadi.nlp.natural`), whose Hessians are
matrix products; the per-sample forms here define the same functions.

Objectives (``T`` samples, scaled units):

- ``"likelihood"``: ``-(1/T) sum_t log sum_k pi_k N(x_t; mu_x, Sigma_x) N(xd_t; A_k (x_t - xi*),
  Sigma_r)``, the joint density of eq. 5 factorised (eq. 19);
- ``"mse"``: ``(1/2T) sum_t |f(x_t) - xd_t|^2`` (eq. 21), plus ``w`` times the mean negative
  log density of the positions under the gating mixture, ``-(1/T) sum_t log sum_k pi_k
  N(x_t; mu_k, Sigma_x,k)`` (the density term, ``w = density_weight``; 0 is eq. 21 alone);
- ``"direction"``: ``(1/T) sum_t (1 - f.u / sqrt(|f|^2 + eps^2))`` with
  ``u = xd / sqrt(|xd|^2 + eps^2)``: one minus the mean cosine, smoothed at ``f = 0``.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..core.checks import as_array
from ..core.exceptions import InputError
from ..model.encodings import a_matrix, metric_from_vec, metric_trace, minors_constraints
from ..model.gmm import GMM
from ..model.linalg import cholesky, lower_from_vec, lower_inverse
from ..model.lyapunov import metric_floor
from .gmr import gmr_expression
from .layout import OBJECTIVES, Layout
from .settings import check_density_weight

DIRECTION_EPS = 1e-6  # velocity units of the data it is applied to (scaled: ~1e-6 of RMS speed)
_LOG2PI = math.log(2.0 * math.pi)


def packed_size(layout: Layout) -> int:
    """Length of ``terms`` per component times ``K``."""
    d = layout.n_dims
    per = 1 + d + 2 * d * d + (1 + d * d if layout.has_residual else 0)
    return layout.n_components * per


def _chol(S, d: int):
    return cholesky(S, d, ca.SX.zeros, ca.sqrt)


def _tri_inv(L, d: int):
    return lower_inverse(L, d, ca.SX.zeros)


def symbolic_metric(theta, layout: Layout, vec_P):
    """The symbolic ``P`` a layout uses: None (the identity, kept out of the graph), the NLP
    parameter ``vec_P`` (d^2) or ``theta``'s own block."""
    d = layout.n_dims
    if layout.p_role == "identity":
        return None
    if layout.p_role == "fixed":
        return ca.reshape(vec_P, d, d)
    return metric_from_vec(theta[layout.metric_slice], d, ca.SX.zeros)


def constraint_bounds(layout: Layout, delta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``lbg``, ``ubg`` and the mask of stability-minor rows of :func:`component_terms`'s ``g``.

    Minors are ``>= delta``; a jointly learned metric adds ``trace(L_P L_P^T) = d (1 - tau)``.
    """
    K, d = layout.n_components, layout.n_dims
    n_minors = K * d if layout.encoding == "minors" else 0
    lbg, ubg = [np.full(n_minors, float(delta))], [np.full(n_minors, np.inf)]
    if layout.p_role == "joint":
        target = d * (1.0 - metric_floor(d))
        lbg.append([target])
        ubg.append([target])
    lbg, ubg = np.concatenate(lbg), np.concatenate(ubg)
    mask = np.zeros(lbg.shape[0], bool)
    mask[:n_minors] = True
    return lbg, ubg, mask


def component_terms(theta, layout: Layout, floor: float, margin, delta: float, vec_P=None):
    """Packed per-component quantities ``terms`` and stability constraint values ``g``.

    Parameters
    ----------
    theta : casadi.SX, shape (layout.size, 1)
    floor, delta : float
        Covariance floor and minor floor (scaled units).
    margin : casadi.SX or float
        Stability margin in scaled units (a parameter of the NLP).
    vec_P : casadi.SX, shape (n_dims^2, 1), optional
        ``vec P`` for a ``"fixed"`` layout (a parameter of the NLP).

    Returns
    -------
    terms : casadi.SX, shape (packed_size(layout), 1)
    g : casadi.SX
        Leading principal minors of ``-(P_m A_k + A_k^T P_m) - margin P_m`` (``P_m`` the
        Lyapunov metric), component-major, for encoding ``"minors"``; then the metric's trace
        for a ``"joint"`` layout.  Bounds from :func:`constraint_bounds`.
    """
    K, d = layout.n_components, layout.n_dims
    w = ca.vertcat(theta[:K - 1], 0) if K > 1 else ca.SX(1, 1)
    log_pi = w - ca.logsumexp(w) if K > 1 else ca.SX.zeros(1, 1)
    eye = ca.SX.eye(d)
    Pm = symbolic_metric(theta, layout, vec_P)
    parts, cons = [], []
    for k in range(K):
        sl = layout.component_slices(k)
        Lx = lower_from_vec(theta[sl["lx"]], d, ca.SX.zeros)
        Cx = _chol(Lx @ Lx.T + floor * eye, d)
        logdet_x = 2 * sum(ca.log(Cx[i, i]) for i in range(d))
        A = a_matrix(theta[sl["a"]], d, layout.encoding, margin, delta, ca.SX.zeros, Pm)
        parts += [log_pi[k] - 0.5 * logdet_x - 0.5 * d * _LOG2PI, theta[sl["mu"]],
                  ca.vec(_tri_inv(Cx, d)), ca.vec(A)]
        if layout.has_residual:
            Lr = lower_from_vec(theta[sl["lr"]], d, ca.SX.zeros)
            Cr = _chol(Lr @ Lr.T + floor * eye, d)
            logdet_r = 2 * sum(ca.log(Cr[i, i]) for i in range(d))
            parts += [-0.5 * logdet_r - 0.5 * d * _LOG2PI, ca.vec(_tri_inv(Cr, d))]
        if layout.encoding == "minors":
            cons += minors_constraints(A, Pm, margin, d)
    if layout.p_role == "joint":
        cons.append(metric_trace(theta[layout.metric_slice]))
    g = ca.vertcat(*cons) if cons else ca.SX(0, 1)
    return ca.vertcat(*parts), g


def unpack_terms(terms, layout: Layout) -> list:
    """``terms`` as one dict per component: ``cx`` (log weight and normalising constant),
    ``mu``, ``cxinv``, ``A``, and for the likelihood ``cr``, ``crinv``."""
    d = layout.n_dims
    pos = 0

    def take(n):
        nonlocal pos
        out = terms[pos:pos + n]
        pos += n
        return out

    comps = []
    for _ in range(layout.n_components):
        c = {"cx": take(1), "mu": take(d), "cxinv": ca.reshape(take(d * d), d, d),
             "A": ca.reshape(take(d * d), d, d)}
        if layout.has_residual:
            c["cr"] = take(1)
            c["crinv"] = ca.reshape(take(d * d), d, d)
        comps.append(c)
    return comps


def _gmr_velocity(comps: list, x, xs):
    """Symbolic GMR velocity with (a) eliminated: the shared one with ``b_k = -A_k xi*``,
    i.e. zero offsets in the frame of ``xi*`` (so the graph has no ``A_k xi*`` terms)."""
    zero = ca.DM.zeros(x.shape[0], 1)
    return gmr_expression(x, [c["cx"] for c in comps], [c["mu"] for c in comps],
                          [c["cxinv"] for c in comps], [c["A"] for c in comps],
                          [zero] * len(comps), origin=xs)


def _log_gating_density(comps: list, x):
    """``log sum_k pi_k N(x; mu_k, Sigma_x,k)`` from the packed terms."""
    logs = [c["cx"] - 0.5 * ca.sumsqr(c["cxinv"] @ (x - c["mu"])) for c in comps]
    return ca.logsumexp(ca.vertcat(*logs)) if len(logs) > 1 else logs[0]


def sample_function(layout: Layout, objective: str, density_weight: float = 0.0) -> ca.Function:
    """One sample's loss ``(x (d), xd (d), xs (d), terms) -> loss`` as an SX Function.

    ``density_weight`` (MSE only) adds ``-density_weight log sum_k pi_k N(x; mu_k, Sigma_x,k)``.

    Parameters
    ----------
    layout : Layout
    objective : str
    density_weight : float
        MSE only.
    """
    if objective not in OBJECTIVES:
        raise InputError(f"Expected objective in {OBJECTIVES}, got {objective!r}")
    density_weight = check_density_weight(objective, density_weight)
    d = layout.n_dims
    x, xd, xs = ca.SX.sym("x", d), ca.SX.sym("xd", d), ca.SX.sym("xs", d)
    terms = ca.SX.sym("terms", packed_size(layout))
    comps = unpack_terms(terms, layout)
    ex = x - xs
    if objective == "likelihood":
        logs = []
        for c in comps:
            z = c["cxinv"] @ (x - c["mu"])
            y = c["crinv"] @ (xd - c["A"] @ ex)
            logs.append(c["cx"] + c["cr"] - 0.5 * (ca.dot(z, z) + ca.dot(y, y)))
        loss = -ca.logsumexp(ca.vertcat(*logs)) if len(logs) > 1 else -logs[0]
    else:
        f = _gmr_velocity(comps, x, xs)
        if objective == "mse":
            loss = 0.5 * ca.dot(f - xd, f - xd)
            if density_weight > 0:
                loss = loss - density_weight * _log_gating_density(comps, x)
        else:
            u = xd / ca.sqrt(ca.dot(xd, xd) + DIRECTION_EPS**2)
            loss = 1.0 - ca.dot(f, u) / ca.sqrt(ca.dot(f, f) + DIRECTION_EPS**2)
    return ca.Function(f"{objective}_sample", [x, xd, xs, terms], [loss],
                       ["x", "xd", "xs", "terms"], ["loss"])


def sample_derivatives_function(layout: Layout, objective: str,
                                density_weight: float = 0.0) -> ca.Function:
    """One sample's loss gradient and Hessian in the packed ``terms``.

    ``(x, xd, xs, terms) -> (grad (n_terms, 1), hess (n_terms, n_terms))``; mapped and summed
    over the samples they give the exact objective Hessian by the chain rule through ``terms(theta)``.

    Parameters
    ----------
    layout : Layout
    objective : str
    density_weight : float
        MSE only.
    """
    d = layout.n_dims
    x, xd, xs = ca.SX.sym("x", d), ca.SX.sym("xd", d), ca.SX.sym("xs", d)
    terms = ca.SX.sym("terms", packed_size(layout))
    loss = sample_function(layout, objective, density_weight)(x, xd, xs, terms)
    hess, grad = ca.hessian(loss, terms)
    return ca.Function(f"{objective}_sample_derivatives", [x, xd, xs, terms], [grad, hess],
                       ["x", "xd", "xs", "terms"], ["grad", "hess"])


# ------------------------------------------------------------------ numpy reference
def numpy_gating_density(model: GMM, X) -> float:
    """Mean negative log density of positions ``X`` (n_samples, n_dims) under the gating
    mixture ``sum_k pi_k N(x; mu_x,k, Sigma_x,k)``: the MSE's density term, in ``X``'s units."""
    X = as_array("X", X, 2, f"(n_samples, {model.n_dims})")
    d = model.n_dims
    logs = np.empty((X.shape[0], model.n_components))
    for k in range(model.n_components):
        S = model.covariances[k, :d, :d]
        C = np.linalg.cholesky(S)
        z = np.linalg.solve(C, (X - model.means[k, :d]).T)
        logs[:, k] = (np.log(model.priors[k]) - np.sum(np.log(np.diag(C)))
                      - 0.5 * d * _LOG2PI - 0.5 * np.sum(z**2, axis=0))
    top = logs.max(axis=1, keepdims=True)
    return -float(np.mean(top[:, 0] + np.log(np.sum(np.exp(logs - top), axis=1))))


def numpy_objective(model: GMM, X, Xd, objective: str) -> float:
    """Objective of ``model`` on data ``(X, Xd)`` in the units they are given in.

    The solver optimises in scaled units (:class:`seds_casadi.nlp.scaling.Scaling`).  The
    likelihood there differs from the user-unit one by the constant ``d log(pos vel)`` and
    the MSE by the factor ``vel^2``; the direction objective is scale-free (up to
    ``DIRECTION_EPS``).  Comparisons between models are therefore the same in either unit.

    Parameters
    ----------
    model : GMM
    X, Xd : array_like, shape (n_samples, n_dims)
    objective : {"likelihood", "mse", "direction"}

    Returns
    -------
    float
        Mean negative log-likelihood, ``(1/2T) sum |f - xd|^2`` (eq. 21; the NLP adds
        ``density_weight`` times :func:`numpy_gating_density`), or ``1 - mean cosine``.
    """
    if objective not in OBJECTIVES:
        raise InputError(f"Expected objective in {OBJECTIVES}, got {objective!r}")
    Xd = as_array("Xd", Xd, 2, f"(n_samples, {model.n_dims})")
    if objective == "likelihood":
        return -float(np.mean(model.log_likelihood(X, Xd)))
    F = model.velocity(X)
    if F.shape != Xd.shape:
        raise InputError(f"Expected Xd with shape {F.shape} like X, got {Xd.shape}")
    if objective == "mse":
        return 0.5 * float(np.mean(np.sum((F - Xd) ** 2, axis=1)))
    U = Xd / np.sqrt(np.sum(Xd**2, axis=1, keepdims=True) + DIRECTION_EPS**2)
    cos = np.sum(F * U, axis=1) / np.sqrt(np.sum(F**2, axis=1) + DIRECTION_EPS**2)
    return float(np.mean(1.0 - cos))
