"""Objective graphs with structured gradients and exact Hessians of the Lagrangian (CasADi MX).

Each builder returns an :class:`ObjectiveGraph`: the objective and constraints, the gradient
handed to Ipopt, and the Ipopt form (upper triangle) and full symmetric form (for sqpmethod)
of ``lam_f * Hess f + Hess (lam_g . g)``; docs/theory.md section 4 derives them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca

from .jit import compiled
from .layout import Layout
from .natural import (
    gram_scatter,
    likelihood_sample_weights,
    mse_natural_parameters,
    mse_sample_gradient,
    mse_sample_loss,
    mse_sample_weights,
    mse_scatter,
    n_features,
    n_gating_features,
    natural_parameters,
)
from .objectives import sample_derivatives_function


def stability_symbols(layout: Layout) -> tuple:
    """SX symbols ``(margin, vec P)``: the NLP parameters the per-component terms depend on."""
    return ca.SX.sym("margin"), ca.SX.sym("metric", layout.n_dims ** 2)


@dataclass
class ObjectiveGraph:
    """What a graph builder hands to :func:`seds_casadi.nlp.problem.build_problem`.

    Attributes
    ----------
    f, g : casadi.MX
        Objective and constraints in ``(theta, p)``.
    grad_f : casadi.Function or None
        ``(x, p) -> (f, grad_f)`` from the structure, for Ipopt (None: CasADi's AD).
    hessians : (casadi.Function, casadi.Function)
        Upper-triangle (Ipopt) and full (sqpmethod) Hessian of the Lagrangian.
    gauss_newton : callable or None
        Builds the Gauss-Newton pair (MSE only).
    f_solver : casadi.MX or None
        ``f`` as the solver evaluates it, with compiled kernels and no derivatives (None: ``f``).
    """

    f: ca.MX
    g: ca.MX
    grad_f: ca.Function | None
    hessians: tuple
    gauss_newton: Callable | None = None
    f_solver: ca.MX | None = None


def _grad_f_function(theta, p, f, grad) -> ca.Function:
    return ca.Function("nlp_grad_f", [theta, p], [f, grad], ["x", "p"], ["f", "grad_f_x"])


SAMPLE_BLOCK = 1000
"""Samples per block of the likelihood's sums over the data.  CasADi's products of
``(n, T)`` matrices grew faster than ``T``: one Hessian at T = 1e5 took 2.6 s against 6.7 ms at
1e3; summed per block of 1000 samples the cost stays linear (docs/benchmarks.md, scaling).  Up to
one block (LASA's ~700 samples) the graph is the unblocked one, number for number."""


BLAS_MIN_DIMS = 3
"""From this dimension on, the Hessians' products over the samples (moments times per-sample
weights) run on the BLAS CasADi was built with (``mtimes(.., "classic")``): the likelihood's
Gram product at d = 4 (495 moments, K = 7) took 3.5 ms against CasADi's reference kernel's
19.5 ms on 700 samples.  In 2-D the products are small and keep the reference kernel, whose
numbers the LASA tables hold (docs/benchmarks.md, scaling)."""


def sample_product(A, B, n_dims: int):
    """``A B^T`` over the samples (the columns of both): BLAS from :data:`BLAS_MIN_DIMS` on."""
    if n_dims >= BLAS_MIN_DIMS:
        try:
            return ca.mtimes(A, B.T, "classic")
        except (TypeError, NotImplementedError):  # CasADi before 3.8 has no BLAS product:
            pass  # the reference product below gives the same sums
    return A @ B.T


def _sample_sums(vr, psi, psi4, n_dims: int, K: int, T: int,
                 kernel: ca.Function | None = None) -> tuple:
    """Over ``T`` samples: ``sum_t logsumexp(eta_t)``, ``psi h^T`` (n_f, K) and the Gram matrix
    ``psi4 pairs(h)^T`` of the likelihood, with ``eta = R^T psi`` and ``h = softmax(eta)``.

    ``psi``, ``psi4`` are the data features (:func:`seds_casadi.nlp.natural.data_features`);
    ``kernel`` the per-sample ``eta -> (h, w)`` (default: interpreted).
    """
    kernel = likelihood_sample_weights(K) if kernel is None else kernel
    eta = ca.SX.sym("eta", K)
    lse = ca.Function("lse", [eta], [ca.logsumexp(eta)]).map("lse", "serial", T, [], [0])
    eta_t = ca.reshape(vr, n_features(n_dims), K).T @ psi  # (K, T)
    h_t, w_t = kernel.map("likelihood_samples", "serial", T, [], [])(eta_t)
    return lse(eta_t), psi @ h_t.T, sample_product(psi4, w_t, n_dims)


def blocked_sample_sums(vr, psi, psi4, n_dims: int, K: int, T: int, block: int | None = None,
                        kernel: ca.Function | None = None) -> tuple:
    """:func:`_sample_sums` summed over blocks of ``block`` samples and the remainder; one
    block when ``T <= block``.

    Parameters
    ----------
    vr : casadi.MX, shape (n_f K, 1)
        ``vec R``, the natural parameters.
    psi, psi4 : casadi.MX, shape (n_f, T) and (n_q, T)
        The data features.
    n_dims, K, T : int
    block : int, optional
        Samples per block (default :data:`SAMPLE_BLOCK`).
    kernel : casadi.Function, optional
        The per-sample ``eta -> (h, w)`` (:func:`_sample_sums`).

    Returns
    -------
    tuple of casadi.MX
        ``sum_t logsumexp(eta_t)`` (1, 1), ``psi h^T`` (n_f, K), the Gram matrix
        (quartic moments, K (K + 1) / 2).
    """
    block = SAMPLE_BLOCK if block is None else block
    if T <= block:
        return _sample_sums(vr, psi, psi4, n_dims, K, T, kernel)
    n_blocks, rest = divmod(T, block)
    ins = [ca.MX.sym("vr", vr.shape[0]), ca.MX.sym("psi", psi.shape[0], block),
           ca.MX.sym("psi4", psi4.shape[0], block)]
    parts = _sample_sums(*ins, n_dims, K, block, kernel)
    full = n_blocks * block
    heads = (psi, psi4) if not rest else (psi[:, :full], psi4[:, :full])  # sliced once: large
    # one map per sum, each taking only the features it uses: the objective's and the
    # gradient's graphs neither form the Gram matrix nor copy psi4
    sums = [ca.Function(f"likelihood_block_{i}", ins[:2 + (i == 2)], [part]).map(
        f"likelihood_blocks_{i}", "serial", n_blocks, [0], [0])(vr, *heads[:1 + (i == 2)])
        for i, part in enumerate(parts)]
    if rest:
        tail = _sample_sums(vr, psi[:, full:], psi4[:, full:], n_dims, K, rest, kernel)
        sums = [a + b for a, b in zip(sums, tail, strict=True)]
    return tuple(sums)


def likelihood_graph(layout: Layout, T: int, theta, p, xs, psi, psi4, floor: float,
                     delta: float, stab_mx: tuple) -> ObjectiveGraph:
    """Objective, constraints, gradient and a structured exact Hessian of the Lagrangian (MX).

    ``xs`` (the attractor), the data features ``psi``, ``psi4`` and ``stab_mx`` ``(margin,
    vec P)`` are taken from ``p``.  The gradient and the Hessian evaluate the per-sample
    weights with a compiled kernel (:mod:`seds_casadi.nlp.jit`).
    """
    K = layout.n_components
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
    vjp = ca.Function("natural_vjp", [*inputs, a_sx], [ca.gradient(ca.dot(a_sx, vec_r), th)])
    scatter = gram_scatter(2 * layout.n_dims + 1, K)

    vr, g_mx = r_fun(theta, xs, *stab_mx)
    lse_sum, psi_h, gram = blocked_sample_sums(vr, psi, psi4, layout.n_dims, K, T,
                                               kernel=compiled(likelihood_sample_weights(K)))
    f = -lse_sum / T

    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
    grad_r = -psi_h / T
    n = n_features(layout.n_dims) * K
    h_rr = -ca.reshape(ca.mtimes(scatter, ca.vec(gram)), n, n) / T
    jac = j_fun(theta, xs, *stab_mx)
    hess = lam_f * (jac.T @ h_rr @ jac) + h2_fun(theta, xs, *stab_mx, lam_f * ca.vec(grad_r), lam_g)
    grad = vjp(theta, xs, *stab_mx, ca.vec(grad_r))
    return ObjectiveGraph(f, g_mx, _grad_f_function(theta, p, f, grad),
                          _lagrangian_functions(theta, p, lam_f, lam_g, hess))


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


def mse_graph(layout: Layout, T: int, theta, p, X, Xd, xs, phi, phi4, floor: float,
              delta: float, stab_mx: tuple, density_weight: float) -> ObjectiveGraph:
    """Objective, constraints, gradient and exact Hessian of the MSE Lagrangian through the natural
    parameters ``N = [vec S; vec A]`` (:func:`seds_casadi.nlp.natural.mse_natural_parameters`).

    The objective is the mapped :func:`~seds_casadi.nlp.natural.mse_sample_loss` of the logits
    ``S^T phi`` (``phi``, ``phi4``: the data features, from ``p``), the solver's the same
    kernel compiled (:mod:`seds_casadi.nlp.jit`); its gradient ``J_N^T dJ/dN`` comes from
    :func:`~seds_casadi.nlp.natural.mse_sample_gradient`.  The Hessian is
    ``H = J_N^T H_NN J_N + d2/dtheta2 [a . N(theta) + lam_g . g(theta)]`` with ``H_NN`` the
    objective's Hessian in ``N`` from three matrix products over the samples
    (:func:`~seds_casadi.nlp.natural.mse_scatter`) and ``a = lam_f dJ/dN``.

    Returns
    -------
    ObjectiveGraph
        Its ``gauss_newton`` builds the Hessian pair with the residual's curvature dropped
        (``J^T J`` plus the density term's exact Hessian).
    """
    K, d = layout.n_components, layout.n_dims
    n_g = n_gating_features(d)
    n_s, n = n_g * K, n_g * K + d * d * K
    th, xs_sx = ca.SX.sym("theta", layout.size), ca.SX.sym("xs", d)
    mg, pm = stability_symbols(layout)
    N_sx, g_sx = mse_natural_parameters(th, xs_sx, layout, floor, mg, delta, pm)
    inputs = [th, xs_sx, mg, pm]
    N, g_mx = ca.Function("mse_natural", inputs, [N_sx, g_sx])(theta, xs, *stab_mx)
    logits = ca.reshape(N[:n_s], n_g, K).T @ phi  # (K, T)
    loss = mse_sample_loss(layout, density_weight)
    f = loss.map("mse_samples", "serial", T, [2, 4], [0])(X, Xd, xs, logits, N[n_s:]) / T
    f_solver = compiled(loss).map("mse_samples", "serial", T, [2, 4], [0])(
        X, Xd, xs, logits, N[n_s:]) / T
    jac = ca.Function("mse_natural_jac", inputs, [ca.jacobian(N_sx, th)])(theta, xs, *stab_mx)
    a_sx, lam_sx = ca.SX.sym("a", n), ca.SX.sym("lam_g", g_sx.shape[0])
    curvature = ca.Function("mse_natural_hess", [*inputs, a_sx, lam_sx],
                            [ca.hessian(ca.dot(a_sx, N_sx) + ca.dot(lam_sx, g_sx), th)[0]])
    scatter = mse_scatter(d, K)
    vjp = ca.Function("mse_natural_vjp", [*inputs, a_sx], [ca.gradient(ca.dot(a_sx, N_sx), th)])
    gradient = compiled(mse_sample_gradient(layout, density_weight)).map(
        "mse_gradient", "serial", T, [2, 4], [0, 2])

    def in_n(g_s, g_a):  # a gradient in N from the per-sample weights of phi and vec A
        return ca.vertcat(ca.vec(phi @ g_s.T), g_a) / T

    loss_sum, g_s, g_a = gradient(X, Xd, xs, logits, N[n_s:])
    grad = vjp(theta, xs, *stab_mx, in_n(g_s, g_a))

    def hessians(gauss_newton: bool) -> tuple:
        weights = compiled(mse_sample_weights(layout, density_weight, gauss_newton)).map(
            "mse_weights", "serial", T, [2, 4], [4])
        c, w_sa, hh, g_s, g_a = weights(X, Xd, xs, logits, N[n_s:])
        G = ca.vertcat(*(ca.vec(sample_product(a, b, d)) for a, b in ((phi4, c), (phi, w_sa),
                                                                      (phi, hh))))
        h_nn = ca.reshape(ca.mtimes(scatter, G), n, n) / T
        grad_n = in_n(g_s, g_a)
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g_sx.shape[0])
        hess = lam_f * (jac.T @ h_nn @ jac) + curvature(theta, xs, *stab_mx, lam_f * grad_n, lam_g)
        return _lagrangian_functions(theta, p, lam_f, lam_g, hess)

    return ObjectiveGraph(f, g_mx, _grad_f_function(theta, p, loss_sum / T, grad), hessians(False),
                          lambda: hessians(True), f_solver=f_solver)


def structured_hessian(layout: Layout, T: int, theta, p, X, Xd, xs, theta_sx, stab_sx, stab_mx,
                       terms, g, density_weight: float = 0.0):
    """Exact Hessian of the Lagrangian through the packed terms ``terms(theta)``.

    ``H = Jc^T (sum_t d2l_t/dterms2) Jc / T + d2/dtheta2 [a . terms(theta) + lam_g . g(theta)]``
    with ``Jc = d terms/dtheta`` and ``a = lam_f sum_t dl_t/dterms / T``.  CasADi's automatic Hessian of the
    mapped objective costs ~0.5 s per evaluation at T = 700 (MSE on LASA: 140 s a solve);
    this one needs one mapped per-sample SX Hessian of size ``n_terms``.  The NLP uses it for
    the direction objective; for MSE (``density_weight`` its density term) it is the form the
    natural parameters replaced, kept as a reference (benchmarks/bench_jit.py).

    Parameters
    ----------
    density_weight : float
        MSE's density term (0 for the direction objective).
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
