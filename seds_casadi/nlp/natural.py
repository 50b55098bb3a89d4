"""Objectives in natural parameters: their Hessians as matrix products over the samples.

A component's log weight is a quadratic form in the data, ``psi(u) . r_k`` with ``psi`` the
quadratic monomials of ``u``:

- likelihood: ``u = [x - xi*; xd; 1]`` and ``log(pi_k N(x) N(xd | x)) = psi(u) . r_k``, so the
  objective is ``-(1/T) sum_t logsumexp_k (Psi R)_tk``, a multinomial-logistic form whose
  Hessian in ``R`` is a weighted Gram matrix of ``Psi``;
- mse: ``u = [x - xi*; 1]`` and the gating logit is ``l_k = phi(u) . s_k``; with the ``A_k``
  these are the MSE's natural parameters ``N = [vec S; vec A_1; ...; vec A_K]``, in which each
  sample's Hessian is a sum of rank-one pieces ``phi phi^T``, ``phi (e (x) z)^T`` and
  ``e e^T (x) I`` with per-sample weights, so the sums over samples are products of the data's
  features with weight columns.

The Hessian in ``theta`` follows by the chain rule through the small map ``theta -> N``
(:mod:`seds_casadi.nlp.lagrangian`; derivation in docs/theory.md section 4).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..core.exceptions import InputError
from .layout import Layout
from .objectives import component_terms, unpack_terms


def _pairs(n: int) -> dict:
    """``(a, b) -> index`` over ``a <= b < n``, ``a`` outer."""
    return {(a, b): i for i, (a, b) in enumerate((a, b) for a in range(n) for b in range(a, n))}


def _pair(index: dict, a: int, b: int) -> int:
    return index[(min(a, b), max(a, b))]


def _monomials(u) -> ca.SX:
    n = u.shape[0]
    return ca.vertcat(*[u[a] * u[b] for a in range(n) for b in range(a, n)])


def _quartic_index(n_u: int) -> tuple[list, dict]:
    """The distinct products ``psi_a psi_b`` of the quadratic monomials of ``u`` (n_u entries).

    Returns one representative ``(a, b)`` per distinct quartic monomial, and the index of the
    product for every ``a <= b`` (``(u0 u1)(u2 u3) = (u0 u2)(u1 u3)``: 70 instead of 120 rows
    for the 2-D likelihood).
    """
    quad = [(i, j) for i in range(n_u) for j in range(i, n_u)]
    reps, index, seen = [], {}, {}
    for a in range(len(quad)):
        for b in range(a, len(quad)):
            key = tuple(sorted(quad[a] + quad[b]))
            if key not in seen:
                seen[key] = len(reps)
                reps.append((a, b))
            index[(a, b)] = seen[key]
    return reps, index


def _feature_functions(name: str, inputs: list, u) -> tuple[ca.Function, ca.Function]:
    """Per-sample ``psi`` (quadratic monomials of ``u``) and ``psi4`` (their distinct products):
    two Functions, so that an objective mapping ``psi`` does not pay for ``psi4``."""
    psi = _monomials(u)
    reps, _ = _quartic_index(u.shape[0])
    psi4 = ca.vertcat(*[psi[a] * psi[b] for a, b in reps])
    names = [str(v) for v in inputs]
    return (ca.Function(name, inputs, [psi], names, ["psi"]),
            ca.Function(name + "_moments", inputs, [psi4], names, ["psi4"]))


def _feature_rows(U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Numeric ``(psi, psi4)`` of :func:`_feature_functions` for the columns of ``U``
    (n_u, T): the same products of the same numbers, so the same values to the last bit."""
    n = U.shape[0]
    psi = [U[a] * U[b] for a in range(n) for b in range(a, n)]
    return np.array(psi), np.array([psi[a] * psi[b] for a, b in _quartic_index(n)[0]])


def data_feature_rows(objective: str, n_dims: int) -> tuple[int, ...]:
    """Rows of the blocks of :func:`data_features` (none for the direction objective)."""
    n_u = {"likelihood": 2 * n_dims + 1, "mse": n_dims + 1}.get(objective)
    if n_u is None:
        return ()
    return n_u * (n_u + 1) // 2, len(_quartic_index(n_u)[0])


def data_features(objective: str, Xs: np.ndarray, Xds: np.ndarray, xs: np.ndarray) -> tuple:
    """The objective's per-sample features of the data, computed once per data set.

    They depend on the data only, so the NLP takes them as parameters instead of forming them
    at every evaluation.  Likelihood: ``(psi, psi4)`` of ``u = [x - xs; xd; 1]``
    (:func:`feature_functions`); MSE: ``(phi, phi4)`` of ``u = [x - xs; 1]``
    (:func:`gating_feature_functions`); direction: none.

    Parameters
    ----------
    objective : str
    Xs, Xds : ndarray, shape (T, n_dims)
        Scaled positions and velocities.
    xs : ndarray, shape (n_dims,)
        Scaled attractor.

    Returns
    -------
    tuple of ndarray
        Shapes ``(rows, T)``, rows from :func:`data_feature_rows`.
    """
    E = (Xs - xs).T
    ones = np.ones((1, Xs.shape[0]))
    if objective == "likelihood":
        return _feature_rows(np.vstack([E, Xds.T, ones]))
    if objective == "mse":
        return _feature_rows(np.vstack([E, ones]))
    return ()


def _quadratic_coefficients(Q, const) -> ca.SX:
    """``r`` with ``const - u^T Q u / 2 = monomials(u) . r`` (``u``'s last entry is 1)."""
    n_u = Q.shape[0]
    r = []
    for a in range(n_u):
        for b in range(a, n_u):
            if a == b:
                r.append(-0.5 * Q[a, a] + (const if a == n_u - 1 else 0))
            else:
                r.append(-Q[a, b])
    return ca.vertcat(*r)


# ------------------------------------------------------------------------ likelihood
def n_features(n_dims: int) -> int:
    """Quadratic monomials of ``u = [e; xd; 1]``: ``(2d + 1)(2d + 2) / 2``."""
    n_u = 2 * n_dims + 1
    return n_u * (n_u + 1) // 2


def feature_functions(n_dims: int) -> tuple[ca.Function, ca.Function]:
    """Per-sample ``(x, xd, xs) -> psi (n_f)`` and ``(x, xd, xs) -> psi4``, the distinct
    products ``psi_a psi_b`` (:func:`gram_scatter` knows their order)."""
    d = n_dims
    x, xd, xs = ca.SX.sym("x", d), ca.SX.sym("xd", d), ca.SX.sym("xs", d)
    return _feature_functions("features", [x, xd, xs], ca.vertcat(x - xs, xd, 1))


def natural_parameters(theta, xs, layout: Layout, floor: float, margin, delta: float, vec_P=None):
    """``R`` (n_f x K) with ``log(pi_k N_k(x, xd)) = psi(u) . R[:, k]``, and the minors ``g``.

    Parameters
    ----------
    theta : casadi.SX, shape (layout.size, 1)
    xs : casadi.SX, shape (n_dims, 1)
        Attractor (scaled units).
    layout : Layout
    floor, delta : float
        Covariance floor and minor floor (scaled units).
    margin : SX or float
        Scaled margin.
    vec_P : SX, shape (n_dims^2, 1), optional
        The parameter ``P`` of a ``"fixed"`` layout.
    """
    if not layout.has_residual:
        raise InputError("natural_parameters needs the likelihood layout (Sigma_r in theta)")
    d = layout.n_dims
    terms, g = component_terms(theta, layout, floor, margin, delta, vec_P)
    cols = []
    for c in unpack_terms(terms, layout):
        Mx = ca.horzcat(c["cxinv"], ca.SX.zeros(d, d), -c["cxinv"] @ (c["mu"] - xs))
        Mr = ca.horzcat(-c["crinv"] @ c["A"], c["crinv"], ca.SX.zeros(d, 1))
        cols.append(_quadratic_coefficients(Mx.T @ Mx + Mr.T @ Mr, c["cx"] + c["cr"]))
    return ca.horzcat(*cols), g


def _scatter(n: int, n_g: int, entries) -> ca.DM:
    """Constant ``E`` (n^2 x n_g) with ``vec(H) = E G`` from ``(row, col, index in G)``."""
    rows, cols = [], []
    for i, j, k in entries:
        rows.append(i + n * j)
        cols.append(k)
    return ca.DM(ca.Sparsity.triplet(n * n, n_g, rows, cols), 1.0)


def _gram_entries(n_u: int, n_components: int, offset: int = 0):
    """``(row, col, index)`` of ``H[a + n_f k, b + n_f j] = S[q(a, b), (k, j)]``: ``S`` holds
    ``sum_t w_kj psi4_q`` (rows the distinct products ``q``, columns the pairs ``k <= j``)."""
    K = n_components
    reps, quartic = _quartic_index(n_u)
    n_f = n_u * (n_u + 1) // 2
    pkj = _pairs(K)
    for k in range(K):
        for j in range(K):
            col = offset + len(reps) * _pair(pkj, k, j)
            for a in range(n_f):
                for b in range(n_f):
                    yield a + n_f * k, b + n_f * j, col + _pair(quartic, a, b)


def gram_scatter(n_u: int, n_components: int) -> ca.DM:
    """Constant ``E`` with ``vec(H_RR) = E vec(S)``, ``S = psi4 w^T`` (:func:`pair_weights`).

    ``H_RR`` is the ``(n_f K) x (n_f K)`` Hessian in ``vec(R)`` (column-major: index
    ``a + n_f k``, ``n_f = n_u (n_u + 1) / 2``, ``n_u`` the length of ``u``).
    """
    K = n_components
    n_f = n_u * (n_u + 1) // 2
    n_q = len(_quartic_index(n_u)[0])
    return _scatter(n_f * K, n_q * K * (K + 1) // 2, _gram_entries(n_u, K))


def likelihood_sample_weights(n_components: int) -> ca.Function:
    """Per-sample ``eta (K) -> (h = softmax(eta), w)``, ``w`` the pair weights of
    :func:`pair_weights`: the likelihood's gradient and Hessian in one kernel."""
    eta = ca.SX.sym("eta", n_components)
    h = ca.exp(eta - ca.logsumexp(eta))
    return ca.Function("likelihood_weights", [eta], [h, pair_weights(n_components)(h)],
                       ["eta"], ["h", "w"])


def pair_weights(n_components: int) -> ca.Function:
    """Per-sample ``h (K) -> w (K(K+1)/2)``, ``w_kj = delta_kj h_k - h_k h_j`` (``k <= j``)."""
    h = ca.SX.sym("h", n_components)
    w = [(h[k] if k == j else 0) - h[k] * h[j] for k in range(n_components)
         for j in range(k, n_components)]
    return ca.Function("pair_weights", [h], [ca.vertcat(*w)], ["h"], ["w"])


# ------------------------------------------------------------------------------- MSE
def n_gating_features(n_dims: int) -> int:
    """Quadratic monomials of ``u = [e; 1]``: ``(d + 1)(d + 2) / 2``."""
    return (n_dims + 1) * (n_dims + 2) // 2


def gating_feature_functions(n_dims: int) -> tuple[ca.Function, ca.Function]:
    """Per-sample ``(x, xs) -> phi (n_g)`` and ``(x, xs) -> phi4`` (distinct products
    ``phi_a phi_b``), ``u = [x - xs; 1]``."""
    x, xs = ca.SX.sym("x", n_dims), ca.SX.sym("xs", n_dims)
    return _feature_functions("gating_features", [x, xs], ca.vertcat(x - xs, 1))


def mse_natural_parameters(theta, xs, layout: Layout, floor: float, margin, delta: float,
                           vec_P=None):
    """``N = [vec S; vec A_1; ...; vec A_K]`` and the constraints ``g``.

    ``S`` (n_g x K): the gating logit ``log(pi_k N(x; mu_k, Sigma_x,k)) = phi(u) . S[:, k]``.

    Parameters
    ----------
    theta : SX, shape (layout.size, 1)
    xs : SX, shape (n_dims, 1)
        Attractor (scaled units).
    layout : Layout
    floor, delta : float
    margin : SX or float
    vec_P : SX, shape (n_dims^2, 1), optional
        The parameter ``P`` of a ``"fixed"`` layout.

    Returns
    -------
    N : casadi.SX, shape (n_g K + n_dims^2 K, 1)
    g : casadi.SX
        As :func:`seds_casadi.nlp.objectives.component_terms`.
    """
    terms, g = component_terms(theta, layout, floor, margin, delta, vec_P)
    comps = unpack_terms(terms, layout)
    gating = []
    for c in comps:
        M = ca.horzcat(c["cxinv"], -c["cxinv"] @ (c["mu"] - xs))
        gating.append(_quadratic_coefficients(M.T @ M, c["cx"]))
    return ca.vertcat(*gating, *[ca.vec(c["A"]) for c in comps]), g


def _mse_sample_symbols(layout: Layout) -> tuple:
    """Per-sample inputs ``(x, xd, xs, l, a)`` and the GMR pieces ``(e, h, [A_k e], f)``."""
    K, d = layout.n_components, layout.n_dims
    x, xd, xs = ca.SX.sym("x", d), ca.SX.sym("xd", d), ca.SX.sym("xs", d)
    logits, a = ca.SX.sym("l", K), ca.SX.sym("a", d * d * K)
    e = x - xs
    h = ca.exp(logits - ca.logsumexp(logits)) if K > 1 else ca.SX.ones(1, 1)
    Ae = [ca.reshape(a[d * d * k:d * d * (k + 1)], d, d) @ e for k in range(K)]
    f = sum((h[k] * Ae[k] for k in range(1, K)), h[0] * Ae[0])
    return (x, xd, xs, logits, a), (e, h, Ae, f)


def _mse_loss(inputs, f, density_weight: float):
    loss = 0.5 * ca.dot(f - inputs[1], f - inputs[1])
    return loss - density_weight * ca.logsumexp(inputs[3]) if density_weight > 0 else loss


def mse_sample_loss(layout: Layout, density_weight: float) -> ca.Function:
    """One sample's MSE loss from its gating logits:
    ``(x, xd, xs, l (K), a (d^2 K)) -> |f - xd|^2 / 2 - density_weight logsumexp(l)``.

    ``f = sum_k softmax(l)_k A_k (x - xs)`` is the GMR velocity of eq. 21 (``a`` stacks the
    ``vec A_k``); ``logsumexp(l)`` is the log gating density of :mod:`seds_casadi.nlp.objectives`.
    """
    inputs, (_, _, _, f) = _mse_sample_symbols(layout)
    return ca.Function("mse_sample_loss", list(inputs), [_mse_loss(inputs, f, density_weight)],
                       ["x", "xd", "xs", "l", "a"], ["loss"])


def _mse_gradient(layout: Layout, inputs, pieces, density_weight: float) -> tuple:
    """``r``, ``v_k``, ``q_k`` and the gradient in ``N``: ``g_s (K)``, ``g_a (d^2 K)``."""
    K = layout.n_components
    e, h, Ae, f = pieces
    r = f - inputs[1]
    v = [Ae[k] - f for k in range(K)]
    q = [ca.dot(r, v[k]) for k in range(K)]
    g_s = ca.vertcat(*[h[m] * (q[m] - density_weight) for m in range(K)])
    g_a = ca.vertcat(*[ca.vec(h[m] * r @ e.T) for m in range(K)])
    return r, v, q, g_s, g_a


def mse_sample_gradient(layout: Layout, density_weight: float) -> ca.Function:
    """One sample's loss and its gradient in ``N``:
    ``(x, xd, xs, l, a) -> (loss, g_s (K), g_a (d^2 K))``, with ``dloss/ds_m = g_s,m phi``
    and ``dloss/dvec A = g_a`` (:func:`mse_sample_weights` gives the formulas)."""
    inputs, pieces = _mse_sample_symbols(layout)
    _, _, _, g_s, g_a = _mse_gradient(layout, inputs, pieces, density_weight)
    return ca.Function("mse_sample_gradient", list(inputs),
                       [_mse_loss(inputs, pieces[3], density_weight), g_s, g_a],
                       ["x", "xd", "xs", "l", "a"], ["loss", "g_s", "g_a"])


def mse_sample_weights(layout: Layout, density_weight: float, gauss_newton: bool = False):
    """One sample's weights of the rank-one pieces of the MSE Hessian in ``N``.

    With ``e = x - xs``, ``h = softmax(l)``, ``f = sum_k h_k A_k e``, ``r = f - xd``,
    ``v_k = A_k e - f``, ``q_k = r . v_k`` and ``w = density_weight``, the sample's loss
    ``|r|^2 / 2 - w logsumexp(l)`` has

    - ``d2/ds_m ds_n = c_mn phi phi^T``,
      ``c_mn = h_m h_n (v_m . v_n - q_m - q_n + w) + delta_mn h_m (q_m - w)``;
    - ``d2/ds_m dA_n = phi vec(z_mn e^T)^T``, ``z_mn = h_m h_n (v_m - r) + delta_mn h_m r``;
    - ``d2/dA_m dA_n = h_m h_n (e e^T (x) I)``;

    and gradient ``h_m (q_m - w) phi`` in ``s_m``, ``vec(h_m r e^T)`` in ``A_m``.
    ``gauss_newton`` keeps the residual's ``J^T J`` and the density term's exact Hessian:
    ``c_mn = h_m h_n (v_m . v_n + w) - delta_mn h_m w``, ``z_mn = h_m h_n v_m``, and the
    gradient passed on to the chain rule is the density term's, ``-w h_m phi`` and 0.

    Parameters
    ----------
    layout : Layout
    density_weight : float
    gauss_newton : bool
        Drop the residual's curvature (see above).

    Returns
    -------
    casadi.Function
        ``(x (d), xd (d), xs (d), l (K), a (d^2 K)) -> (c (K(K+1)/2), w_sa (d^2 K^2),
        hh (K(K+1)/2), g_s (K), g_a (d^2 K))``: ``c`` and ``hh = h_m h_n`` over ``m <= n``,
        ``w_sa`` the entries ``z_mn,i e_j`` at ``(i + d j) + d^2 (n + K m)``.
    """
    K, d = layout.n_components, layout.n_dims
    w = float(density_weight)
    inputs, pieces = _mse_sample_symbols(layout)
    e, h = pieces[0], pieces[1]
    r, v, q, g_s, g_a = _mse_gradient(layout, inputs, pieces, w)
    c, hh = [], []
    for m in range(K):
        for n in range(m, K):
            hmn = h[m] * h[n]
            if gauss_newton:
                c.append(hmn * (ca.dot(v[m], v[n]) + w) - (h[m] * w if m == n else 0))
            else:
                c.append(hmn * (ca.dot(v[m], v[n]) - q[m] - q[n] + w)
                         + (h[m] * (q[m] - w) if m == n else 0))
            hh.append(hmn)
    w_sa = []
    for m in range(K):
        for n in range(K):
            z = h[m] * h[n] * (v[m] if gauss_newton else v[m] - r)
            if m == n and not gauss_newton:
                z = z + h[m] * r
            w_sa.append(ca.vec(z @ e.T))
    if gauss_newton:  # only the density term's gradient meets the curvature of N(theta)
        g_s = ca.vertcat(*[-w * h[m] for m in range(K)])
        g_a = ca.SX.zeros(d * d * K, 1)
    name = "mse_gauss_newton_weights" if gauss_newton else "mse_hessian_weights"
    return ca.Function(name, list(inputs),
                       [ca.vertcat(*c), ca.vertcat(*w_sa), ca.vertcat(*hh), g_s, g_a],
                       ["x", "xd", "xs", "l", "a"], ["c", "w_sa", "hh", "g_s", "g_a"])


def mse_scatter(n_dims: int, n_components: int) -> ca.DM:
    """Constant ``E`` with ``vec(H_NN) = E [vec G_ss; vec G_sa; vec G_aa]``.

    ``G_ss = phi4 c^T`` (distinct products ``phi_p phi_p'`` x pairs ``m <= n``), ``G_sa = phi w_sa^T``
    (n_g x d^2 K^2) and ``G_aa = phi hh^T`` (n_g x pairs ``m <= n``; its rows ``e_j e_j'``
    are among the monomials ``phi``), as sums over the samples of
    :func:`mse_sample_weights`' outputs.
    """
    d, K = n_dims, n_components
    n_g = n_gating_features(d)
    n_s = n_g * K
    n = n_s + d * d * K
    pk, pu = _pairs(K), _pairs(d + 1)
    off_sa = len(_quartic_index(d + 1)[0]) * len(pk)
    off_aa = off_sa + n_g * d * d * K * K

    def entries():
        yield from _gram_entries(d + 1, K)
        for m in range(K):
            for nn in range(K):
                for p in range(n_g):
                    for qq in range(d * d):
                        col = off_sa + p + n_g * (qq + d * d * (nn + K * m))
                        yield p + n_g * m, n_s + qq + d * d * nn, col
                        yield n_s + qq + d * d * nn, p + n_g * m, col
                for i in range(d):
                    for j in range(d):
                        for j2 in range(d):
                            yield (n_s + i + d * j + d * d * m, n_s + i + d * j2 + d * d * nn,
                                   off_aa + _pair(pu, j, j2) + n_g * _pair(pk, m, nn))

    return _scatter(n, off_aa + n_g * len(pk), entries())
