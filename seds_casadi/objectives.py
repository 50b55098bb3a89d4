"""SEDS objectives as CasADi per-sample functions, and their numpy references.

The symbolic side has two stages:

1. :func:`component_terms` maps ``theta`` to a packed vector ``terms`` of per-component
   quantities (log weights with normalising constants, ``mu_x``, inverse Cholesky factors,
   ``A_k``), computed once per evaluation, and to the stability constraints ``g``.
2. :func:`sample_function` is one sample's loss given ``terms``; the problem maps it over the
   data with ``Function.map`` (``terms`` broadcast, outputs summed), so the expression graph
   does not grow with the number of samples.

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

from ._checks import as_array
from ._linalg import cholesky, lower_from_vec, lower_inverse
from .exceptions import InputError
from .export import gmr_expression
from .model import GMM
from .parametrize import OBJECTIVES, Layout
from .stability import a_matrix, metric_floor, metric_from_vec, metric_trace, minors_constraints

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


def layout_metric(theta, layout: Layout, metric):
    """The symbolic ``P`` a layout uses: None (identity), the parameter ``metric`` (vec, d^2)
    or ``theta``'s own block."""
    d = layout.n_dims
    if layout.metric == "identity":
        return None
    if layout.metric == "fixed":
        return ca.reshape(metric, d, d)
    return metric_from_vec(theta[layout.metric_slice], d, ca.SX.zeros)


def constraint_bounds(layout: Layout, delta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``lbg``, ``ubg`` and the mask of stability-minor rows of :func:`component_terms`'s ``g``.

    Minors are ``>= delta``; a jointly learned metric adds ``trace(L_P L_P^T) = d (1 - tau)``.
    """
    K, d = layout.n_components, layout.n_dims
    n_minors = K * d if layout.encoding == "minors" else 0
    lbg, ubg = [np.full(n_minors, float(delta))], [np.full(n_minors, np.inf)]
    if layout.metric == "joint":
        target = d * (1.0 - metric_floor(d))
        lbg.append([target])
        ubg.append([target])
    lbg, ubg = np.concatenate(lbg), np.concatenate(ubg)
    mask = np.zeros(lbg.shape[0], bool)
    mask[:n_minors] = True
    return lbg, ubg, mask


def component_terms(theta, layout: Layout, floor: float, margin, delta: float, metric=None):
    """Packed per-component quantities ``terms`` and stability constraint values ``g``.

    Parameters
    ----------
    theta : casadi.SX, shape (layout.size, 1)
    floor, delta : float
        Covariance floor and minor floor (scaled units).
    margin : casadi.SX or float
        Stability margin in scaled units (a parameter of the NLP).
    metric : casadi.SX, shape (n_dims^2, 1), optional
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
    Pm = layout_metric(theta, layout, metric)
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
    if layout.metric == "joint":
        cons.append(metric_trace(theta[layout.metric_slice]))
    g = ca.vertcat(*cons) if cons else ca.SX(0, 1)
    return ca.vertcat(*parts), g


def _unpack(terms, layout: Layout):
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


def check_density_weight(objective: str, density_weight: float) -> float:
    """``density_weight`` as a float ``>= 0``; only the MSE objective takes a positive one."""
    try:
        w = float(density_weight)
    except (TypeError, ValueError):
        raise InputError(f"Expected density_weight as a number >= 0, got {density_weight!r}") from None
    if not (np.isfinite(w) and w >= 0):
        raise InputError(f"Expected density_weight >= 0, got {density_weight!r}")
    if w > 0 and objective != "mse":
        raise InputError(f"Expected density_weight = 0 for objective {objective!r} (the density "
                         f"term belongs to 'mse'), got {w}")
    return w


def density_sample_function(layout: Layout) -> ca.Function:
    """One sample's negative log gating density ``(x, xd, xs, terms) -> loss`` (SX)."""
    d = layout.n_dims
    x, xd, xs = ca.SX.sym("x", d), ca.SX.sym("xd", d), ca.SX.sym("xs", d)
    terms = ca.SX.sym("terms", packed_size(layout))
    loss = -_log_gating_density(_unpack(terms, layout), x)
    return ca.Function("density_sample", [x, xd, xs, terms], [loss],
                       ["x", "xd", "xs", "terms"], ["loss"])


def sample_function(layout: Layout, objective: str, density_weight: float = 0.0) -> ca.Function:
    """One sample's loss ``(x (d), xd (d), xs (d), terms) -> loss`` as an SX Function.

    ``density_weight`` (MSE only) adds ``-density_weight log sum_k pi_k N(x; mu_k, Sigma_x,k)``.
    """
    if objective not in OBJECTIVES:
        raise InputError(f"Expected objective in {OBJECTIVES}, got {objective!r}")
    density_weight = check_density_weight(objective, density_weight)
    d = layout.n_dims
    x, xd, xs = ca.SX.sym("x", d), ca.SX.sym("xd", d), ca.SX.sym("xs", d)
    terms = ca.SX.sym("terms", packed_size(layout))
    comps = _unpack(terms, layout)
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


def residual_jacobian_function(layout: Layout) -> ca.Function:
    """One sample's MSE residual Jacobian ``J = d(f(x) - xd)/d terms``,
    ``(x, xd, xs, terms) -> (d, n_terms)``.

    Summing ``J^T J`` over the samples gives the Gauss-Newton Hessian of the MSE in ``terms``
    (the residual-curvature term dropped, as in CasADi's sysid example).
    """
    d = layout.n_dims
    x, xd, xs = ca.SX.sym("x", d), ca.SX.sym("xd", d), ca.SX.sym("xs", d)
    terms = ca.SX.sym("terms", packed_size(layout))
    r = _gmr_velocity(_unpack(terms, layout), x, xs) - xd
    return ca.Function("mse_residual_jac", [x, xd, xs, terms], [ca.jacobian(r, terms)],
                       ["x", "xd", "xs", "terms"], ["J"])


def sample_derivatives_function(layout: Layout, objective: str,
                                density_weight: float = 0.0) -> ca.Function:
    """One sample's loss gradient and Hessian in the packed ``terms``.

    ``(x, xd, xs, terms) -> (grad (n_terms, 1), hess (n_terms, n_terms))``; mapped and summed
    over the samples they give the exact objective Hessian by the chain rule through ``terms(theta)``.
    ``objective = "density"`` differentiates :func:`density_sample_function`.
    """
    d = layout.n_dims
    x, xd, xs = ca.SX.sym("x", d), ca.SX.sym("xd", d), ca.SX.sym("xs", d)
    terms = ca.SX.sym("terms", packed_size(layout))
    sample = (density_sample_function(layout) if objective == "density"
              else sample_function(layout, objective, density_weight))
    loss = sample(x, xd, xs, terms)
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

    The solver optimises in scaled units (:class:`seds_casadi.parametrize.Scaling`).  The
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


# ------------------------------------------------- likelihood in natural parameters
# log(pi_k N(x) N(xd | x)) = psi(u) . r_k with u = [x - xi*; xd; 1] and psi the quadratic
# monomials of u: the negative log-likelihood is -(1/T) sum_t logsumexp_k (Psi R)_tk, a
# multinomial-logistic form whose Hessian in R is a weighted Gram matrix of Psi (matrix
# products instead of per-sample AD; see docs/theory.md section 4).
def n_features(n_dims: int) -> int:
    """Quadratic monomials of ``u = [e; xd; 1]``: ``(2d + 1)(2d + 2) / 2``."""
    n_u = 2 * n_dims + 1
    return n_u * (n_u + 1) // 2


def feature_function(n_dims: int) -> ca.Function:
    """Per-sample ``(x, xd, xs) -> (psi (n_f), psi2 (n_f (n_f + 1) / 2))``."""
    d = n_dims
    x, xd, xs = ca.SX.sym("x", d), ca.SX.sym("xd", d), ca.SX.sym("xs", d)
    u = ca.vertcat(x - xs, xd, 1)
    n_u = 2 * d + 1
    psi = ca.vertcat(*[u[a] * u[b] for a in range(n_u) for b in range(a, n_u)])
    n_f = psi.shape[0]
    psi2 = ca.vertcat(*[psi[a] * psi[b] for a in range(n_f) for b in range(a, n_f)])
    return ca.Function("features", [x, xd, xs], [psi, psi2], ["x", "xd", "xs"],
                       ["psi", "psi2"])


def natural_parameters(theta, xs, layout: Layout, floor: float, margin, delta: float, metric=None):
    """``R`` (n_f x K) with ``log(pi_k N_k(x, xd)) = psi(u) . R[:, k]``, and the minors ``g``.

    Parameters
    ----------
    theta : casadi.SX, shape (layout.size, 1)
    xs : casadi.SX, shape (n_dims, 1)
        Attractor (scaled units).
    """
    if not layout.has_residual:
        raise InputError("natural_parameters needs the likelihood layout (Sigma_r in theta)")
    d = layout.n_dims
    terms, g = component_terms(theta, layout, floor, margin, delta, metric)
    comps = _unpack(terms, layout)
    n_u = 2 * d + 1
    cols = []
    for c in comps:
        Mx = ca.horzcat(c["cxinv"], ca.SX.zeros(d, d), -c["cxinv"] @ (c["mu"] - xs))
        Mr = ca.horzcat(-c["crinv"] @ c["A"], c["crinv"], ca.SX.zeros(d, 1))
        Q = Mx.T @ Mx + Mr.T @ Mr
        const = c["cx"] + c["cr"]
        r = []
        for a in range(n_u):
            for b in range(a, n_u):
                if a == b:
                    r.append(-0.5 * Q[a, a] + (const if a == n_u - 1 else 0))
                else:
                    r.append(-Q[a, b])
        cols.append(ca.vertcat(*r))
    return ca.horzcat(*cols), g


def gram_scatter(n_f: int, n_components: int) -> ca.DM:
    """Constant ``E`` with ``vec(H_RR) = E vec(S)``, ``S[(a,b), (k,j)] = sum_t w_kj psi_a psi_b``.

    ``H_RR`` is the ``(n_f K) x (n_f K)`` Hessian in ``vec(R)`` (column-major: index
    ``a + n_f k``); ``S`` rows run over ``a <= b`` and columns over ``k <= j``.
    """
    K = n_components
    pair_ab = {}
    for a in range(n_f):
        for b in range(a, n_f):
            pair_ab[(a, b)] = len(pair_ab)
    pair_kj = {}
    for k in range(K):
        for j in range(k, K):
            pair_kj[(k, j)] = len(pair_kj)
    n_rows_s = len(pair_ab)
    n = n_f * K
    rows, cols = [], []
    for k in range(K):
        for j in range(K):
            pk = pair_kj[(min(k, j), max(k, j))]
            for a in range(n_f):
                for b in range(n_f):
                    i_h, j_h = a + n_f * k, b + n_f * j
                    rows.append(i_h + n * j_h)
                    cols.append(pair_ab[(min(a, b), max(a, b))] + n_rows_s * pk)
    sp = ca.Sparsity.triplet(n * n, n_rows_s * len(pair_kj), rows, cols)
    return ca.DM(sp, 1.0)


def pair_weights(n_components: int) -> ca.Function:
    """Per-sample ``h (K) -> w (K(K+1)/2)``, ``w_kj = delta_kj h_k - h_k h_j`` (``k <= j``)."""
    h = ca.SX.sym("h", n_components)
    w = [(h[k] if k == j else 0) - h[k] * h[j] for k in range(n_components)
         for j in range(k, n_components)]
    return ca.Function("pair_weights", [h], [ca.vertcat(*w)], ["h"], ["w"])
