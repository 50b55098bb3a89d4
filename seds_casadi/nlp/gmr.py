"""The one symbolic GMR velocity field, shared by the NLP objectives and the exported Functions.

:func:`gmr_expression` is ``f(x; theta) = sum_k h_k(x) (A_k x + b_k)`` (paper eq. 9) in
CasADi SX, with the weights ``h_k`` in log space (log-sum-exp), so ``f`` stays finite far
from the data where every ``N(x; mu_k, Sigma_k)`` underflows.  ``b_k`` is an input: the
NLP objectives pass ``b_k = -A_k xi*`` (condition (a) eliminated), a fixed model's Function
(:mod:`seds_casadi.io.functions`) passes its own ``b_k = mu_xd - A_k mu_x``, which need not
meet (a) (EM models).
"""

from __future__ import annotations

import casadi as ca

from ..core.exceptions import InputError


def gmr_expression(x, log_c, mu, Linv, A, b, origin=None):
    """Symbolic GMR velocity ``sum_k h_k(x) (A_k (x - o) + b_k)`` with log-sum-exp weights.

    ``log h_k = l_k - logsumexp(l)`` with ``l_k = log_c_k - |Linv_k (x - mu_k)|^2 / 2``.
    With ``origin`` ``o`` unset (zero) this is eq. 9, ``sum_k h_k (A_k x + b_k)``; a model's
    offsets relative to a point ``o`` are ``b_k + A_k o`` (zero at ``o = xi*`` under (a)).

    Parameters
    ----------
    x : casadi.SX, shape (n_dims, 1)
    log_c : sequence of K scalars (SX or float)
        ``log pi_k - log det(2 pi Sigma_x^k) / 2``.
    mu : sequence of K (n_dims, 1) vectors
        Position means ``mu_x^k``.
    Linv : sequence of K (n_dims, n_dims) matrices
        Inverse Cholesky factors of ``Sigma_x^k`` (``Linv^T Linv = Sigma_x^-1``).
    A : sequence of K (n_dims, n_dims) matrices
    b : sequence of K (n_dims, 1) vectors
        Offsets of the affine parts in the frame of ``origin``.
    origin : casadi.SX, shape (n_dims, 1), optional
        ``o``; ``None`` is the origin of ``x``.

    Returns
    -------
    casadi.SX, shape (n_dims, 1)
    """
    K = len(A)
    if not (len(log_c) == len(mu) == len(Linv) == len(b) == K) or K < 1:
        raise InputError(f"Expected K >= 1 entries in each of log_c, mu, Linv, A, b, got "
                         f"{[len(v) for v in (log_c, mu, Linv, A, b)]}")
    e = x if origin is None else x - origin
    if K == 1:
        return A[0] @ e + b[0]
    logw = []
    for k in range(K):
        z = Linv[k] @ (x - mu[k])
        logw.append(log_c[k] - 0.5 * ca.dot(z, z))
    lw = ca.vertcat(*logw)
    h = ca.exp(lw - ca.logsumexp(lw))
    return sum(h[k] * (A[k] @ e + b[k]) for k in range(K))
