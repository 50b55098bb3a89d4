"""A velocity field as rollouts and checks use it: a GMM without input checks, or any callable."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..core.exceptions import InputError
from ..model.gmm import GMM

FD_REL_STEP = 1e-6  # finite-difference step for rate estimates, relative to the scale


class GMRField:
    """A GMM as a plain velocity field for hot loops: ``GMM.velocity`` without input checks.

    Rollouts may step to inf or NaN (divergence); the field must return them rather than
    raise, which is why the checks are skipped.

    Parameters
    ----------
    gmm : GMM
    """

    def __init__(self, gmm: GMM):
        self.gmm = gmm
        self.n_dims = gmm.n_dims
        self.attractor = np.array(gmm.attractor)
        self.A, self.b = gmm.linear_systems()

    def __call__(self, X) -> np.ndarray:
        """Velocity, shape (n_samples, n_dims), for ``X`` of shape (n_samples, n_dims)."""
        return self.gmm.velocity(np.asarray(X, dtype=float), validate=False)

    def jacobian(self, X) -> np.ndarray:
        """Jacobian ``df/dxi``, shape (n_samples, n_dims, n_dims)."""
        return self.gmm.jacobian(np.asarray(X, dtype=float), validate=False)


def as_field(model_or_field) -> Callable[[np.ndarray], np.ndarray]:
    """A callable ``(n, d) -> (n, d)``: a :class:`GMRField` for a GMM, else the callable itself."""
    if isinstance(model_or_field, GMM):
        return GMRField(model_or_field)
    if isinstance(model_or_field, GMRField) or callable(model_or_field):
        return model_or_field
    raise InputError(
        f"Expected a GMM or a callable f(X: (n, d)) -> (n, d), got {type(model_or_field).__name__}"
    )


def numerical_jacobian(field, X: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """Central-difference Jacobian of ``field`` at ``X`` (n, d), shape (n, d, d).

    Parameters
    ----------
    field : callable
    X : ndarray, shape (n, d)
    scale : float
        The length the step is relative to.
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    n, d = X.shape
    h = FD_REL_STEP * max(scale, np.finfo(float).tiny)
    J = np.empty((n, d, d))
    for j in range(d):
        e = np.zeros(d)
        e[j] = h
        J[:, :, j] = (np.asarray(field(X + e)) - np.asarray(field(X - e))) / (2 * h)
    return J
