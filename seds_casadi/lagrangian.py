"""Objective graphs with structured exact Hessians of the Lagrangian (CasADi MX).

Each builder returns the Ipopt form (upper triangle) and the full symmetric form (for
sqpmethod) of ``lam_f * Hess f + Hess (lam_g . g)``; docs/theory.md section 4 derives them.
"""

from __future__ import annotations

import casadi as ca

from .jit import compiled
from .objectives import (
    feature_function,
    gram_scatter,
    n_features,
    natural_parameters,
    pair_weights,
    residual_jacobian_function,
    sample_derivatives_function,
)
from .parametrize import Layout


def stability_symbols(layout: Layout) -> tuple:
    """SX symbols ``(margin, vec P)``: the NLP parameters the per-component terms depend on."""
    return ca.SX.sym("margin"), ca.SX.sym("metric", layout.n_dims ** 2)


def likelihood_graph(layout: Layout, T: int, theta, p, X, Xd, xs, floor: float, delta: float,
                     stab_mx: tuple):
    """Objective, constraints and a structured exact Hessian of the Lagrangian (MX).

    ``stab_mx`` is ``(margin, vec P)`` taken from ``p``.
    """
    K = layout.n_components
    n_f = n_features(layout.n_dims)
    th, xs_sx = ca.SX.sym("theta", layout.size), ca.SX.sym("xs", layout.n_dims)
    mg, pm = stability_symbols(layout)
    R_sx, g_sx = natural_parameters(th, xs_sx, layout, floor, mg, delta, pm)
    vec_r = ca.vec(R_sx)
    ng = g_sx.shape[0]
    a_sx, lam_sx = ca.SX.sym("a", vec_r.shape[0]), ca.SX.sym("lam_g", ng)
    inputs = [th, xs_sx, mg, pm]
    r_fun = ca.Function("natural", inputs, [vec_r, g_sx])
    j_fun = ca.Function("natural_jac", inputs, [ca.jacobian(vec_r, th)])
    h2_fun = ca.Function("natural_hess", [*inputs, a_sx, lam_sx],
                         [ca.hessian(ca.dot(a_sx, vec_r) + ca.dot(lam_sx, g_sx), th)[0]])
    feats = feature_function(layout.n_dims).map("features", "serial", T, [2], [])
    eta = ca.SX.sym("eta", K)
    lse = ca.Function("lse", [eta], [ca.logsumexp(eta)]).map("lse", "serial", T, [], [0])
    soft = ca.Function("softmax", [eta], [ca.exp(eta - ca.logsumexp(eta))]).map(T)
    pairs = pair_weights(K).map(T)
    scatter = gram_scatter(n_f, K)

    psi, psi2 = feats(X, Xd, xs)
    vr, g_mx = r_fun(theta, xs, *stab_mx)
    eta_t = ca.reshape(vr, n_f, K).T @ psi  # (K, T)
    f = -lse(eta_t) / T

    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
    h_t = soft(eta_t)
    grad_r = -(psi @ h_t.T) / T
    gram = psi2 @ pairs(h_t).T
    n = n_f * K
    h_rr = -ca.reshape(ca.mtimes(scatter, ca.vec(gram)), n, n) / T
    jac = j_fun(theta, xs, *stab_mx)
    hess = lam_f * (jac.T @ h_rr @ jac) + h2_fun(theta, xs, *stab_mx, lam_f * ca.vec(grad_r), lam_g)
    hess_lag = ca.Function("nlp_hess_l", [theta, p, lam_f, lam_g], [ca.triu(hess)],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    hess_full = ca.Function("nlp_hess_l", [theta, p, lam_f, lam_g], [hess],
                            ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    return f, g_mx, (hess_lag, hess_full)


def _lagrangian_functions(theta, p, lam_f, lam_g, hess) -> tuple:
    names = ["x", "p", "lam_f", "lam_g"]
    return (ca.Function("nlp_hess_l", [theta, p, lam_f, lam_g], [ca.triu(hess)], names,
                        ["triu_hess_gamma_x_x"]),
            ca.Function("nlp_hess_l", [theta, p, lam_f, lam_g], [hess], names,
                        ["hess_gamma_x_x"]))


def _terms_curvature(theta_sx, stab_sx, terms, g) -> ca.Function:
    """``(theta, margin, metric, a, lam_g) -> d2/dtheta2 [a . terms(theta) + lam_g . g(theta)]``."""
    lam_sx, a_sx = ca.SX.sym("lam_g", g.shape[0]), ca.SX.sym("a", terms.shape[0])
    return ca.Function("components_hess", [theta_sx, *stab_sx, a_sx, lam_sx],
                       [ca.hessian(ca.dot(a_sx, terms) + ca.dot(lam_sx, g), theta_sx)[0]])


def gauss_newton_hessian(layout: Layout, T: int, theta, p, X, Xd, xs, theta_sx, stab_sx, stab_mx,
                         terms, g, density_weight: float = 0.0):
    """Gauss-Newton Hessian of the MSE Lagrangian: ``Jc^T (sum_t J_t^T J_t) Jc / T`` plus the
    exact Hessians of the density term (weight ``density_weight``) and of the constraints,
    ``Jc = d terms/dtheta`` and ``J_t`` the residual Jacobian in ``terms``.

    Positive semidefinite in the residual part, ~15 ms per evaluation at T = 700, K = 6.
    """
    jac_r = compiled(residual_jacobian_function(layout)).map("residual_jac", "serial", T, [2, 3], [])
    jac_fun = ca.Function("components_jac", [theta_sx, *stab_sx], [ca.jacobian(terms, theta_sx)])
    terms_mx = ca.Function("components_terms", [theta_sx, *stab_sx], [terms])(theta, *stab_mx)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.shape[0])
    jac = jac_fun(theta, *stab_mx)
    # [J_1 | ... | J_T] (d x n_terms T) rearranged to B (n_terms x T d), B B^T = sum_t J_t^T J_t:
    # one dense product instead of T small ones
    B = ca.reshape(jac_r(X, Xd, xs, terms_mx).T, terms.shape[0], T * layout.n_dims)
    inner = B @ B.T
    if density_weight > 0:  # the density term's exact Hessian, through terms(theta)
        dens = compiled(sample_derivatives_function(layout, "density")).map(
            "density_derivatives", "serial", T, [2, 3], [0, 1])
        grad_d, hess_d = dens(X, Xd, xs, terms_mx)
        inner = inner + density_weight * hess_d
        curvature = _terms_curvature(theta_sx, stab_sx, terms, g)(
            theta, *stab_mx, lam_f * density_weight * grad_d / T, lam_g)
    else:  # eq. 21 alone: only the constraints' curvature
        lam_sx = ca.SX.sym("lam_g", g.shape[0])
        curvature = ca.Function("minors_hess", [theta_sx, *stab_sx, lam_sx],
                                [ca.hessian(ca.dot(lam_sx, g), theta_sx)[0]])(theta, *stab_mx, lam_g)
    hess = lam_f * (jac.T @ inner @ jac) / T + curvature
    return _lagrangian_functions(theta, p, lam_f, lam_g, hess)


def structured_hessian(layout: Layout, T: int, theta, p, X, Xd, xs, theta_sx, stab_sx, stab_mx,
                       terms, g, density_weight: float = 0.0):
    """Exact Hessian of the Lagrangian through the packed terms ``terms(theta)``.

    ``H = Jc^T (sum_t d2l_t/dterms2) Jc / T + d2/dtheta2 [a . terms(theta) + lam_g . g(theta)]``
    with ``Jc = d terms/dtheta`` and ``a = lam_f sum_t dl_t/dterms / T``.  CasADi's automatic Hessian of the
    mapped objective costs ~0.5 s per evaluation at T = 700 (MSE on LASA: 140 s a solve);
    this one needs one mapped per-sample SX Hessian of size ``n_terms``.
    """
    derivs = compiled(sample_derivatives_function(layout, layout.objective, density_weight)).map(
        "sample_derivatives", "serial", T, [2, 3], [0, 1])
    jac_fun = ca.Function("components_jac", [theta_sx, *stab_sx], [ca.jacobian(terms, theta_sx)])
    h2_fun = _terms_curvature(theta_sx, stab_sx, terms, g)
    terms_mx = ca.Function("components_terms", [theta_sx, *stab_sx], [terms])(theta, *stab_mx)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.shape[0])
    grad_terms, hess_terms = derivs(X, Xd, xs, terms_mx)
    jac = jac_fun(theta, *stab_mx)
    hess = lam_f * (jac.T @ hess_terms @ jac) / T + h2_fun(theta, *stab_mx, lam_f * grad_terms / T,
                                                           lam_g)
    return _lagrangian_functions(theta, p, lam_f, lam_g, hess)
