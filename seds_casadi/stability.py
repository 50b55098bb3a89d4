"""The Lyapunov function of a SEDS model and the stability condition it asks of each component.

``V(xi) = e^T P e`` with ``e = xi - xi*`` and ``P`` symmetric positive definite; the paper's
Theorem 1 is ``P = I``.  If (a) ``b_k = -A_k xi*`` and, for every component,

    ``-(P A_k + A_k^T P) - margin P`` is positive semidefinite,

then ``Vdot = sum_k h_k(xi) e^T (P A_k + A_k^T P) e <= -margin V`` (the ``h_k`` are positive
and sum to 1), so ``xi*`` is globally asymptotically stable (docs/theory.md section 2).  The
per-component condition is checked as the largest generalised eigenvalue of
``(P A_k + A_k^T P, P)`` and encoded for the solver in two LMI-free ways:

- ``"minors"``: Sylvester's leading minors of ``-(P A_k + A_k^T P) - margin P``, each ``>= delta``;
- ``"cholesky"``: ``A_k = P^-1 (-L_k L_k^T - (margin / 2) P - c I + S_k - S_k^T)`` with
  ``c = delta / 2``, so ``P A_k + A_k^T P = -2 L_k L_k^T - margin P - 2 c I``: stable by
  construction.

Everything here works on numpy arrays; the encodings also take CasADi SX (``zeros`` is
``np_zeros`` or ``casadi.SX.zeros``).  Every other module asks this one.
"""

from __future__ import annotations

import numpy as np

from ._linalg import (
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
from .exceptions import InputError

ENCODINGS = ("minors", "cholesky")
ENCODING_CHOICES = ("auto", *ENCODINGS)
"""What a user may ask for: ``"auto"`` (the default) is :func:`resolve_encoding`'s choice."""
METRICS = ("identity", "fixed", "joint")
"""How ``P`` enters an NLP: ``"identity"`` (the paper's, no ``P`` in the graph), ``"fixed"``
(an NLP parameter: given, or computed from the data first) or ``"joint"`` (decision variables)."""
LYAPUNOV_CHOICES = ("identity", "learned")

METRIC_COND_BOUND = 1e3
"""Largest condition number of a learned ``P``.

A metric this anisotropic already turns ``V``'s level sets into ellipses 30 times longer
than wide, enough for every certifying metric seen in the tests (``cond ~ 100``) and on the
LASA shapes; beyond it the guarantee ``Vdot <= -margin V`` says little about Euclidean
progress and the NLP's stability constraints become badly scaled.
"""
METRIC_SYMMETRY_TOL = 1e-10  # relative, as for the model's covariances
METRIC_PD_TOL = 1e-12  # lambda_min(P) > tol * lambda_max(P)


def _sqrt(zeros):
    if zeros is np_zeros:
        return np.sqrt
    import casadi as ca

    return ca.sqrt


# ------------------------------------------------------------------------- the metric P
def check_metric(P, d: int, name: str = "P") -> np.ndarray:
    """``P`` as a symmetric positive definite ``(d, d)`` float array, or :class:`InputError`."""
    try:
        arr = np.asarray(P, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"Expected {name} as a numeric ({d}, {d}) matrix, got {P!r:.80}") from None
    if arr.shape != (d, d):
        raise InputError(f"Expected {name} with shape ({d}, {d}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"Expected finite values in {name}, got NaN or inf")
    scale = max(float(np.abs(arr).max()), np.finfo(float).tiny)
    if np.abs(arr - arr.T).max() > METRIC_SYMMETRY_TOL * scale:
        raise InputError(f"Expected {name} symmetric, got max |P - P^T| = "
                         f"{np.abs(arr - arr.T).max():.3g}")
    arr = 0.5 * (arr + arr.T)
    eig = np.linalg.eigvalsh(arr)
    if eig[0] <= METRIC_PD_TOL * abs(eig[-1]):
        raise InputError(f"Expected {name} positive definite, got eigenvalues "
                         f"{np.array2string(eig, precision=4)}")
    return arr


def normalize_metric(P: np.ndarray) -> np.ndarray:
    """``P`` scaled to ``trace P = d`` (``V`` and its conditions are invariant to the scale)."""
    P = np.asarray(P, float)
    return P * (P.shape[0] / np.trace(P))


def metric_floor(d: int, cond_bound: float = METRIC_COND_BOUND) -> float:
    """``tau`` such that ``trace P = d`` and ``lambda_min(P) >= tau`` give ``cond P <= cond_bound``.

    Then ``lambda_max <= d - (d - 1) tau``, so ``tau = d / (cond_bound + d - 1)``.
    """
    return d / (cond_bound + d - 1)


def condition_number(P: np.ndarray) -> float:
    eig = np.linalg.eigvalsh(P)
    return float(eig[-1] / eig[0])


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


def clip_metric(P: np.ndarray, cond_bound: float = METRIC_COND_BOUND) -> np.ndarray:
    """Nearest normalised metric (eigenvalues raised) with ``cond P <= cond_bound``."""
    P = normalize_metric(check_metric(P, np.asarray(P).shape[0]))
    d = P.shape[0]
    w, V = np.linalg.eigh(P)
    tau = metric_floor(d, cond_bound)
    for _ in range(50):  # raising the small eigenvalues lowers the others after normalising
        if w[0] >= tau * (1 - 1e-12):
            break
        w = np.maximum(w, tau)
        w *= d / w.sum()
    return normalize_metric((V * w) @ V.T)


# ------------------------------------------------------------------- V and its derivative
def lyapunov_value(E: np.ndarray, P: np.ndarray | None = None) -> np.ndarray:
    """``V = e^T P e`` per row of ``E`` (n, d); ``P = None`` is the identity."""
    return np.einsum("ni,ni->n", E, E if P is None else E @ P)


def lyapunov_rate(E: np.ndarray, F: np.ndarray, P: np.ndarray | None = None) -> np.ndarray:
    """``Vdot = 2 e^T P f`` per row of ``E`` and ``F`` (n, d)."""
    return 2.0 * np.einsum("ni,ni->n", E if P is None else E @ P, F)


def fraction_away(E: np.ndarray, F: np.ndarray, P: np.ndarray | None = None) -> float:
    """Fraction of samples with ``e^T P xidot > 0``: motion no model certified by ``V`` can follow."""
    keep = (np.linalg.norm(E, axis=1) > 0) & (np.linalg.norm(F, axis=1) > 0)
    if not keep.any():
        return 0.0
    return float(np.mean(lyapunov_rate(E[keep], F[keep], P) > 0))


def describe(P: np.ndarray | None) -> str:
    """``"V = |xi - xi*|^2"`` or ``"V = (xi - xi*)^T P (xi - xi*)"``, for reports."""
    return "V = |xi - xi*|^2 (P = I)" if P is None else \
        f"V = (xi - xi*)^T P (xi - xi*), P learned (cond {condition_number(P):.3g})"


# ----------------------------------------------------------- per-component condition (numpy)
def condition_matrices(A: np.ndarray, P: np.ndarray | None = None) -> np.ndarray:
    """``P A_k + A_k^T P`` for ``A`` of shape (K, d, d)."""
    PA = A if P is None else P[None] @ A
    return PA + np.transpose(PA, (0, 2, 1))


def _whitener(P: np.ndarray) -> np.ndarray:
    """``C = R^-1`` with ``P = R R^T``: ``C S C^T`` has the generalised eigenvalues of ``(S, P)``."""
    return np.linalg.inv(np.linalg.cholesky(P))


def rate_bounds(A: np.ndarray, P: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Largest generalised eigenvalue of ``(P A_k + A_k^T P, P)`` per component, and the
    spectral norm of the whitened matrix (for relative tolerances).

    ``e^T (P A_k + A_k^T P) e <= lambda e^T P e``: component ``k`` alone gives
    ``Vdot <= lambda_k V``.  With ``P = I`` this is ``lambda_max(A_k + A_k^T)``.

    Returns
    -------
    lam, norm : ndarray, shape (K,)
    """
    S = condition_matrices(A, P)
    if P is not None:
        C = _whitener(P)
        S = C[None] @ S @ C.T[None]
        S = 0.5 * (S + np.transpose(S, (0, 2, 1)))
    eig = np.linalg.eigvalsh(S)
    return eig[:, -1], np.abs(eig).max(axis=1)


def project_component(A: np.ndarray, P: np.ndarray | None, rate: float) -> np.ndarray:
    """Nearest ``A_k`` (in the ``P``-weighted Frobenius norm) with generalised rate ``<= -rate``.

    In whitened coordinates ``B = R^T A R^-T`` (``P = R R^T``) the condition is
    ``B + B^T <= -rate I``: clip the eigenvalues of the symmetric part, keep the skew part.

    Parameters
    ----------
    A : ndarray, shape (d, d)
    rate : float
        Required ``-lambda_max`` (>= 0).
    """
    d = A.shape[0]
    R = np.eye(d) if P is None else np.linalg.cholesky(P)
    B = R.T @ A @ np.linalg.inv(R.T)
    sym, skew = 0.5 * (B + B.T), 0.5 * (B - B.T)
    w, V = np.linalg.eigh(sym)
    sym = (V * np.minimum(w, -0.5 * rate)) @ V.T
    return np.linalg.solve(R.T, (sym + skew) @ R.T)


def start_headroom(delta: float, d: int, P: np.ndarray | None = None) -> float:
    """Extra rate (scaled units) that puts every leading minor of ``-(P A + A^T P) - m P`` at
    ``>= 2 delta`` when the condition holds with margin ``m + headroom``.

    Then the matrix is ``>= h P >= h lambda_min(P) I``, so its ``j``-th minor is at least
    ``(h lambda_min(P))^j``; ``h = max_j (2 delta)^(1/j) / lambda_min(P)``.
    """
    lam = 1.0 if P is None else float(np.linalg.eigvalsh(normalize_metric(P))[0])
    return max((2.0 * delta) ** (1.0 / j) for j in range(1, d + 1)) / lam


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


def encoded_size(encoding: str, d: int) -> int:
    """Entries of ``theta`` per ``A_k``: ``d^2`` for both encodings."""
    if encoding not in ENCODINGS:
        raise InputError(f"Expected encoding in {ENCODINGS}, got {encoding!r}")
    return d * d


def a_matrix(v, d: int, encoding: str, margin, delta, zeros, P=None):
    """``A_k`` from its block of ``theta`` (numpy or CasADi); ``P = None`` is the identity."""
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
    inside the margin."""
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
