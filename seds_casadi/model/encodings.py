"""The stability condition encoded for the solver, LMI-free, and the decision-variable form of ``P``.

Per component, :mod:`seds_casadi.model.lyapunov`'s condition
``-(P A_k + A_k^T P) - margin P >= 0`` is written in one of two ways:

- ``"minors"``: Sylvester's leading minors of ``-(P A_k + A_k^T P) - margin P``, each ``>= delta``;
- ``"cholesky"``: ``A_k = P^-1 (-L_k L_k^T - (margin / 2) P - c I + S_k - S_k^T)`` with
  ``c = delta / 2``, so ``P A_k + A_k^T P = -2 L_k L_k^T - margin P - 2 c I``: stable by
  construction.

Everything works on numpy arrays and on CasADi SX (``zeros`` is ``np_zeros`` or
``casadi.SX.zeros``).  Here, and only here, ``P = None`` means the identity left out of the
expressions (an NLP whose ``P`` is the paper's ``I`` has lower-degree polynomials and no ``P``
in its graph); a given or learned ``P`` is a matrix or a symbol.
"""

from __future__ import annotations

import numpy as np

from ..core.exceptions import InputError
from .linalg import (
    cholesky,
    leading_minors,
    lower_from_vec,
    lower_inverse,
    np_zeros,
    ntri,
    skew_from_vec,
    strict_tril_index,
    tril_index,
)
from .lyapunov import metric_floor, normalize_metric

ENCODINGS = ("minors", "cholesky")
ENCODING_CHOICES = ("auto", *ENCODINGS)
"""What a user may ask for: ``"auto"`` (the default) is :func:`resolve_encoding`'s choice."""


def _sqrt(zeros):
    if zeros is np_zeros:
        return np.sqrt
    import casadi as ca

    return ca.sqrt


def metric_from_vec(v, d: int, zeros):
    """Decision-variable form ``P = tau I + L L^T`` (``L`` lower, ``d (d + 1) / 2`` entries).

    Paired with the constraint :func:`metric_trace` ``= d (1 - tau)`` this is ``trace P = d``
    with ``cond P <= METRIC_COND_BOUND``.
    """
    L = lower_from_vec(v, d, zeros)
    P = L @ L.T
    tau = metric_floor(d)
    for i in range(d):
        P[i, i] = P[i, i] + tau
    return P


def metric_trace(v):
    """``trace(L L^T)`` of :func:`metric_from_vec`: the sum of squares of its entries."""
    return sum(v[i] * v[i] for i in range(v.shape[0]))


def metric_to_vec(P: np.ndarray) -> np.ndarray:
    """Inverse of :func:`metric_from_vec` after normalising ``P`` (eigenvalues clipped to tau)."""
    P = normalize_metric(P)
    d = P.shape[0]
    tau = metric_floor(d)
    w, V = np.linalg.eigh(P - tau * np.eye(d))
    w = np.maximum(w, 1e-9)
    R = (V * w) @ V.T
    R *= d * (1 - tau) / np.trace(R)
    L = np.linalg.cholesky(R)
    return np.array([L[i, j] for i, j in tril_index(d)])


# ----------------------------------------------------------------- encodings (numpy or SX)
def minors_constraints(A, P, margin, d: int) -> list:
    """Leading minors of ``-(P A + A^T P) - margin P`` (``P = None``: identity), each to be
    ``>= delta``; polynomials of degree ``j`` in ``A`` (``2j`` with ``P`` a variable)."""
    if P is None:
        M = -(A + A.T)
        for i in range(d):
            M[i, i] = M[i, i] - margin
    else:
        PA = P @ A
        M = -(PA + PA.T) - margin * P
    return leading_minors(M, d)


def resolve_encoding(encoding: str, d: int) -> str:
    """The encoding used for ``encoding`` in ``d`` dimensions.

    ``"auto"`` is ``"cholesky"`` in every dimension.  The minors are polynomials of degree
    ``j`` in ``A_k`` whose gradients vanish where ``-(A_k + A_k^T) - margin I`` nears 0, which
    is where an optimum that pushes against stability lies: with the minors, LASA
    SEDS-Likelihood fits ended at the iteration limit, Infeasible_Problem_Detected or
    Restoration_Failed on 20 of 300 shape x K cases (3-D / 4-D: 7 of 26), and the same 20
    ended "optimal" with the Cholesky encoding (docs/benchmarks.md, convergence matrix).
    ``"minors"`` stays available: it is the paper's encoding.
    """
    if encoding == "auto":
        return "cholesky"
    if encoding not in ENCODINGS:
        raise InputError(f"Expected encoding in {ENCODING_CHOICES}, got {encoding!r}")
    return encoding


def a_matrix(v, d: int, encoding: str, margin, delta, zeros, P=None):
    """``A_k`` from its block of ``theta`` (numpy or CasADi); ``P = None`` is the identity.

    Parameters
    ----------
    v : array or SX
        The block of ``theta``.
    d : int
    encoding : {"minors", "cholesky"}
    margin, delta : float or SX
        Scaled units.
    zeros : callable
        ``np_zeros`` or ``casadi.SX.zeros``.
    P : matrix or SX, optional
        ``None``: the identity, kept out of the expression.
    """
    if encoding == "minors":
        A = zeros(d, d)
        for i in range(d):
            for j in range(d):
                A[i, j] = v[i * d + j]
        return A
    n = ntri(d)
    La = lower_from_vec(v[:n], d, zeros)
    W = skew_from_vec(v[n:], d, zeros)
    if P is None:
        A = -(La @ La.T) + W
        for i in range(d):
            A[i, i] = A[i, i] - 0.5 * (margin + delta)
        return A
    M = -(La @ La.T) - 0.5 * margin * P + W
    for i in range(d):
        M[i, i] = M[i, i] - 0.5 * delta
    Rinv = lower_inverse(cholesky(P, d, zeros, _sqrt(zeros)), d, zeros)
    return Rinv.T @ (Rinv @ M)  # P^-1 M by a Cholesky solve


def a_to_vec(A: np.ndarray, encoding: str, margin: float, delta: float,
             P: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
    """Inverse of :func:`a_matrix` (numpy); ``clipped`` if the symmetric part had to be moved
    inside the margin.

    Parameters
    ----------
    A : ndarray, shape (d, d)
    encoding : {"minors", "cholesky"}
    margin, delta : float
        Scaled units.
    P : ndarray, shape (d, d), optional
        ``None``: the identity, as in :func:`a_matrix`.
    """
    d = A.shape[0]
    if encoding == "minors":
        return A.ravel().copy(), False
    M = A if P is None else P @ A
    if P is None:
        G = -0.5 * (M + M.T) - 0.5 * (margin + delta) * np.eye(d)
    else:
        G = -0.5 * (M + M.T) - 0.5 * margin * P - 0.5 * delta * np.eye(d)
    G = 0.5 * (G + G.T)
    clipped = False
    try:
        La = np.linalg.cholesky(G)
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh(G)
        La = np.linalg.cholesky((V * np.maximum(w, 1e-3 * max(delta, 1e-12))) @ V.T)
        clipped = True
    W = 0.5 * (M - M.T)
    vec = [La[i, j] for i, j in tril_index(d)] + [W[i, j] for i, j in strict_tril_index(d)]
    return np.array(vec), clipped
