"""Small dense linear algebra written once for numpy arrays and CasADi SX/MX alike.

``zeros`` is ``np_zeros`` for numpy and ``casadi.SX.zeros`` for symbols; every routine is
plain loops over a small ``d`` so that the symbolic versions stay polynomial or rational.
"""

from __future__ import annotations

from functools import cache

import numpy as np


def ntri(d: int) -> int:
    """Entries of a ``d x d`` lower triangle: ``d (d + 1) / 2``."""
    return d * (d + 1) // 2


@cache
def tril_index(d: int) -> tuple[tuple[int, int], ...]:
    """Row-major ``(i, j)``, ``j <= i``."""
    return tuple((i, j) for i in range(d) for j in range(i + 1))


@cache
def strict_tril_index(d: int) -> tuple[tuple[int, int], ...]:
    """Row-major ``(i, j)``, ``j < i``."""
    return tuple((i, j) for i in range(d) for j in range(i))


def np_zeros(n: int, m: int) -> np.ndarray:
    """``numpy.zeros((n, m))`` with CasADi's ``zeros(n, m)`` signature."""
    return np.zeros((n, m))


def lower_from_vec(v, d: int, zeros):
    """Lower-triangular ``d x d`` matrix from its row-major entries (numpy or CasADi)."""
    L = zeros(d, d)
    for idx, (i, j) in enumerate(tril_index(d)):
        L[i, j] = v[idx]
    return L


def skew_from_vec(v, d: int, zeros):
    """``S - S^T`` with ``S`` strictly lower triangular from its row-major entries."""
    S = zeros(d, d)
    for idx, (i, j) in enumerate(strict_tril_index(d)):
        S[i, j] = v[idx]
    return S - S.T


def leading_minors(M, d: int) -> list:
    """Leading principal minors ``det M[:j, :j]``, ``j = 1..d``, as polynomials.

    Laplace expansion along the first row with memoisation over column subsets, so the
    minors stay polynomial (smooth everywhere, unlike pivot ratios) at ``O(d 2^d)`` terms.
    """
    memo: dict = {}

    def det(row: int, cols: tuple[int, ...]):
        if len(cols) == 1:
            return M[row, cols[0]]
        key = (row, cols)
        if key not in memo:
            total = 0
            for pos, c in enumerate(cols):
                term = M[row, c] * det(row + 1, cols[:pos] + cols[pos + 1:])
                total = total + term if pos % 2 == 0 else total - term
            memo[key] = total
        return memo[key]

    return [det(0, tuple(range(j))) for j in range(1, d + 1)]


def cholesky(S, d: int, zeros, sqrt):
    """Lower Cholesky factor of an SPD matrix (plain loops; ``sqrt`` of the backend)."""
    L = zeros(d, d)
    for j in range(d):
        s = S[j, j]
        for k in range(j):
            s = s - L[j, k] ** 2
        L[j, j] = sqrt(s)
        for i in range(j + 1, d):
            s = S[i, j]
            for k in range(j):
                s = s - L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return L


def lower_inverse(L, d: int, zeros):
    """Inverse of a lower-triangular matrix by forward substitution."""
    M = zeros(d, d)
    for i in range(d):
        M[i, i] = 1.0 / L[i, i]
        for j in range(i):
            s = 0
            for k in range(j, i):
                s = s + L[i, k] * M[k, j]
            M[i, j] = -s / L[i, i]
    return M
