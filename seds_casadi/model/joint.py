"""Joint covariances rebuilt from ``Sigma_x``, ``A_k`` and a conditional covariance.

``Sigma = [[Sigma_x, Sigma_x A^T], [A Sigma_x, A Sigma_x A^T + S]]`` has regression matrix
``A`` and Schur complement ``S``: it is positive definite iff ``Sigma_x`` and ``S`` are, and
the GMR velocity depends on ``Sigma_x`` and ``A`` only, so changing ``S`` leaves ``f`` alone.
"""

from __future__ import annotations

import numpy as np

VELOCITY_BLOCK_EPS_REL = 1e-6
"""``S = eps I`` with ``eps`` this fraction of the model's velocity variance scale."""


def is_positive_definite(S: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(S)
    except np.linalg.LinAlgError:
        return False
    return True


def schur_complement(cov: np.ndarray, d: int) -> np.ndarray:
    """``Sigma_xd - Sigma_xd,x Sigma_x^-1 Sigma_x,xd`` of one ``(2d, 2d)`` covariance, symmetrised."""
    sx, sdx = cov[:d, :d], cov[d:, :d]
    S = cov[d:, d:] - sdx @ np.linalg.solve(sx, sdx.T)
    return 0.5 * (S + S.T)


def velocity_epsilon(A: np.ndarray, sx: np.ndarray, mu_xd: np.ndarray) -> float:
    """``eps`` for ``S = eps I``: ``VELOCITY_BLOCK_EPS_REL`` times the largest per-axis variance
    ``trace(A_k Sigma_x A_k^T) / d`` (or, if every ``A_k`` is zero, mean square ``mu_xd``).

    Parameters
    ----------
    A, sx : ndarray, shape (K, d, d)
    mu_xd : ndarray, shape (K, d)
    """
    d = A.shape[1]
    scale = max(float(np.max(np.einsum("kij,kjl,kil->k", A, sx, A))) / d,
                float(np.mean(mu_xd**2)))
    return VELOCITY_BLOCK_EPS_REL * (scale if scale > 0 else 1.0)


def joint_covariance(sx: np.ndarray, A: np.ndarray, S: np.ndarray) -> np.ndarray:
    """The symmetric ``(2d, 2d)`` covariance with blocks ``Sigma_x``, ``A`` and ``S`` (see module)."""
    sdx = A @ sx
    sd = sdx @ A.T + S
    return np.block([[sx, sdx.T], [sdx, 0.5 * (sd + sd.T)]])
