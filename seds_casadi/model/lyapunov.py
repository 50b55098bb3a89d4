"""The Lyapunov function of a SEDS model and the stability condition it asks of each component.

``V(xi) = e^T P e`` with ``e = xi - xi*`` and ``P`` (the metric) symmetric positive definite;
the paper's Theorem 1 is ``P = I``.  If (a) ``b_k = -A_k xi*`` and, for every component,

    ``-(P A_k + A_k^T P) - margin P`` is positive semidefinite,

then ``Vdot = sum_k h_k(xi) e^T (P A_k + A_k^T P) e <= -margin V`` (the ``h_k`` are positive
and sum to 1), so ``xi*`` is globally asymptotically stable (docs/theory.md section 2).  The
per-component condition is checked as the largest generalised eigenvalue of
``(P A_k + A_k^T P, P)``; its encodings for the solver are :mod:`seds_casadi.model.encodings`.

``P`` is always a matrix here: the identity is resolved once, where a user's choice enters
(:class:`~seds_casadi.model.gmm.GMM`, the fit's configuration).  Every other module asks this one.
"""

from __future__ import annotations

import numpy as np

from ..core.exceptions import InputError

METRIC_COND_BOUND = 1e3
"""Largest condition number of a learned ``P``.

A metric this anisotropic already turns ``V``'s level sets into ellipses 30 times longer
than wide, enough for every certifying metric seen in the tests (``cond ~ 100``) and on the
LASA shapes; beyond it the guarantee ``Vdot <= -margin V`` says little about Euclidean
progress and the NLP's stability constraints become badly scaled.
"""
METRIC_SYMMETRY_TOL = 1e-10  # relative, as for the model's covariances
METRIC_PD_TOL = 1e-12  # lambda_min(P) > tol * lambda_max(P)


# ------------------------------------------------------------------------- the metric P
def check_metric(P, d: int, name: str = "P") -> np.ndarray:
    """``P`` as a symmetric positive definite ``(d, d)`` float array, or :class:`InputError`.

    Parameters
    ----------
    P : array_like
    d : int
    name : str
        The option's name, for the message.
    """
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


def is_identity(P: np.ndarray) -> bool:
    """Whether the metric ``P`` is exactly the identity (the paper's ``P = I``)."""
    return bool(np.array_equal(P, np.eye(np.shape(P)[0])))


def normalize_metric(P: np.ndarray) -> np.ndarray:
    """``P`` scaled to ``trace P = d`` (``V`` and its conditions are invariant to the scale)."""
    P = np.asarray(P, float)
    return P * (P.shape[0] / np.trace(P))


def metric_floor(d: int, cond_bound: float = METRIC_COND_BOUND) -> float:
    """``tau`` such that ``trace P = d`` and ``lambda_min(P) >= tau`` give ``cond P <= cond_bound``.

    Then ``lambda_max <= d - (d - 1) tau``, so ``tau = d / (cond_bound + d - 1)``.

    Parameters
    ----------
    d : int
    cond_bound : float
        The largest condition number.
    """
    return d / (cond_bound + d - 1)


def condition_number(P: np.ndarray) -> float:
    eig = np.linalg.eigvalsh(P)
    return float(eig[-1] / eig[0])


def clip_metric(P: np.ndarray, cond_bound: float = METRIC_COND_BOUND) -> np.ndarray:
    """Nearest normalised metric (eigenvalues raised) with ``cond P <= cond_bound``.

    Parameters
    ----------
    P : array_like, shape (d, d)
    cond_bound : float
        The largest condition number.
    """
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
def lyapunov_value(E: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``V = e^T P e`` per row of ``E`` (n, d)."""
    return np.einsum("ni,ni->n", E, E @ P)


def lyapunov_rate(E: np.ndarray, F: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``Vdot = 2 e^T P f`` per row of ``E`` and ``F`` (n, d)."""
    return 2.0 * np.einsum("ni,ni->n", E @ P, F)


def fraction_away(E: np.ndarray, F: np.ndarray, P: np.ndarray) -> float:
    """Fraction of samples with ``e^T P xidot > 0``: motion no model certified by ``V`` can follow."""
    keep = (np.linalg.norm(E, axis=1) > 0) & (np.linalg.norm(F, axis=1) > 0)
    if not keep.any():
        return 0.0
    return float(np.mean(lyapunov_rate(E[keep], F[keep], P) > 0))


def describe(P: np.ndarray) -> str:
    """``"V = |xi - xi*|^2"`` or ``"V = (xi - xi*)^T P (xi - xi*)"``, for reports."""
    return "V = |xi - xi*|^2 (P = I)" if is_identity(P) else \
        f"V = (xi - xi*)^T P (xi - xi*), P learned (cond {condition_number(P):.3g})"


# ----------------------------------------------------------- per-component condition (numpy)
def condition_matrices(A: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``P A_k + A_k^T P`` for ``A`` of shape (K, d, d)."""
    PA = P[None] @ A
    return PA + np.transpose(PA, (0, 2, 1))


def _whitener(P: np.ndarray) -> np.ndarray:
    """``C = R^-1`` with ``P = R R^T``: ``C S C^T`` has the generalised eigenvalues of ``(S, P)``."""
    return np.linalg.inv(np.linalg.cholesky(P))


def rate_bounds(A: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest generalised eigenvalue of ``(P A_k + A_k^T P, P)`` per component, and the
    spectral norm of the whitened matrix (for relative tolerances).

    ``e^T (P A_k + A_k^T P) e <= lambda e^T P e``: component ``k`` alone gives
    ``Vdot <= lambda_k V``.  With ``P = I`` this is ``lambda_max(A_k + A_k^T)``.

    Returns
    -------
    lam, norm : ndarray, shape (K,)
    """
    C = _whitener(P)
    S = C[None] @ condition_matrices(A, P) @ C.T[None]
    S = 0.5 * (S + np.transpose(S, (0, 2, 1)))
    eig = np.linalg.eigvalsh(S)
    return eig[:, -1], np.abs(eig).max(axis=1)


def project_component(A: np.ndarray, P: np.ndarray, rate: float) -> np.ndarray:
    """Nearest ``A_k`` (in the ``P``-weighted Frobenius norm) with generalised rate ``<= -rate``.

    In whitened coordinates ``B = R^T A R^-T`` (``P = R R^T``) the condition is
    ``B + B^T <= -rate I``: clip the eigenvalues of the symmetric part, keep the skew part.

    Parameters
    ----------
    A : ndarray, shape (d, d)
    rate : float
        Required ``-lambda_max`` (>= 0).
    """
    R = np.linalg.cholesky(P)
    B = R.T @ A @ np.linalg.inv(R.T)
    sym, skew = 0.5 * (B + B.T), 0.5 * (B - B.T)
    w, V = np.linalg.eigh(sym)
    sym = (V * np.minimum(w, -0.5 * rate)) @ V.T
    return np.linalg.solve(R.T, (sym + skew) @ R.T)


def start_headroom(delta: float, P: np.ndarray) -> float:
    """Extra rate (scaled units) that puts every leading minor of ``-(P A + A^T P) - m P`` at
    ``>= 2 delta`` when the condition holds with margin ``m + headroom``.

    Then the matrix is ``>= h P >= h lambda_min(P) I``, so its ``j``-th minor is at least
    ``(h lambda_min(P))^j``; ``h = max_j (2 delta)^(1/j) / lambda_min(P)``.
    """
    d = P.shape[0]
    lam = float(np.linalg.eigvalsh(normalize_metric(P))[0])
    return max((2.0 * delta) ** (1.0 / j) for j in range(1, d + 1)) / lam
