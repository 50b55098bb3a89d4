"""Built-in models with known answers, for tests, examples and benchmarks."""

from __future__ import annotations

import numpy as np

from ..core.checks import check_positive_int
from ..core.exceptions import InputError
from .gmm import GMM

# Paper eq. 11-12 (docs/design.md): Sigma_x = 3 I and these cross-covariances give
# A^1 = [[-1, -10], [1, -1]] and A^2 = [[-1, 1], [-10, -1]].
COUNTEREXAMPLE_SIGMA_X = 3.0
COUNTEREXAMPLE_SIGMA_XD_X = (
    ((-3.0, -30.0), (3.0, -3.0)),
    ((-3.0, 3.0), (-30.0, -3.0)),
)


def counterexample() -> GMM:
    """The paper's counterexample (eq. 11-12, Fig. 5): Hurwitz components, unstable mixture.

    Two components with equal priors, ``mu = 0``, ``Sigma_x = 3 I``, the paper's
    ``Sigma_xd,x`` and ``Sigma_xd = Sigma_xd,x Sigma_x^-1 Sigma_x,xd + I`` (so each
    joint covariance is positive definite with Schur complement ``I``).  The
    responsibilities are constant (1/2 each), so ``f(xi) = [[-1, -4.5], [-4.5, -1]] xi``:
    a saddle with eigenvalue +3.5 along ``[1, -1]`` and -5.5 along ``[1, 1]``.

    Returns
    -------
    GMM
        ``n_dims = 2``, ``n_components = 2``, attractor at the origin.

    Examples
    --------
    >>> A, b = counterexample().linear_systems()
    >>> A[0].round(12).tolist(), A[1].round(12).tolist()
    ([[-1.0, -10.0], [1.0, -1.0]], [[-1.0, 1.0], [-10.0, -1.0]])
    """
    sx = COUNTEREXAMPLE_SIGMA_X * np.eye(2)
    covs = []
    for sdx in COUNTEREXAMPLE_SIGMA_XD_X:
        sdx = np.array(sdx)
        sd = sdx @ np.linalg.solve(sx, sdx.T) + np.eye(2)
        covs.append(np.block([[sx, sdx.T], [sdx, sd]]))
    return GMM(priors=np.array([0.5, 0.5]), means=np.zeros((2, 4)), covariances=np.array(covs),
               attractor=np.zeros(2), meta={"name": "counterexample", "source": "paper eq. 11-12"})


def random_certified(n_components: int, n_dims: int, *, rate=(0.5, 3.0), spread: float = 5.0,
                     attractor=None, seed: int | None = 0) -> GMM:
    """A random model that meets Theorem 1 by construction.

    ``A_k = -(P P^T + r I) + (S - S^T)`` with ``r`` drawn from ``rate`` (so
    ``A_k + A_k^T <= -2 r I``), ``Sigma_x`` random SPD, ``Sigma_xd,x = A_k Sigma_x``,
    ``Sigma_xd = A_k Sigma_x A_k^T + I`` and ``mu_xd = A_k (mu_x - xi*)``.

    Parameters
    ----------
    n_components, n_dims : int
    rate : (float, float)
        Range of ``r``; ``lambda_max(A_k + A_k^T) <= -2 r``.
    spread : float
        Scale of the component means and position covariances.
    attractor : array_like, shape (n_dims,), optional
        Defaults to the origin.
    seed : int, optional

    Returns
    -------
    GMM
    """
    K = check_positive_int("n_components", n_components)
    d = check_positive_int("n_dims", n_dims)
    lo, hi = rate
    if not (0 < lo <= hi):
        raise InputError(f"Expected rate as (low, high) with 0 < low <= high, got {rate!r}")
    rng = np.random.default_rng(seed)
    target = np.zeros(d) if attractor is None else np.asarray(attractor, float)
    priors = rng.uniform(0.5, 1.5, K)
    priors /= priors.sum()
    means, covs = [], []
    for _ in range(K):
        P = rng.standard_normal((d, d))
        S = rng.standard_normal((d, d))
        A = -(0.3 * P @ P.T + rng.uniform(lo, hi) * np.eye(d)) + (S - S.T)
        Q = rng.standard_normal((d, d))
        sx = spread**2 * (0.05 * Q @ Q.T / d + 0.05 * np.eye(d))
        mu_x = target + spread * rng.standard_normal(d)
        sdx = A @ sx
        sd = A @ sx @ A.T + np.eye(d)
        cov = np.block([[sx, sdx.T], [sdx, sd]])
        covs.append(0.5 * (cov + cov.T))
        means.append(np.concatenate([mu_x, A @ (mu_x - target)]))
    return GMM(priors, np.array(means), np.array(covs), target,
               meta={"name": "random_certified", "seed": seed})
