"""Model selection criteria: the one BIC of the package (paper eq. 22)."""

from __future__ import annotations

import numpy as np

from ..data.demos import check_samples
from ..model.gmm import GMM, parameter_count


def bic(model: GMM, X, Xd, form: str = "em") -> float:
    """Bayesian information criterion, eq. 22: ``T J + (n_p / 2) log T``.

    ``J`` is the mean negative log-likelihood of the samples and ``n_p`` the free parameters
    of ``form``: ``"em"`` for an unconstrained GMM, ``"likelihood"`` for a SEDS model
    (:func:`~seds_casadi.model.gmm.parameter_count`).

    Parameters
    ----------
    model : GMM
    X, Xd : array_like, shape (n_samples, n_dims)
    form : {"em", "likelihood", "mse", "direction"}

    Returns
    -------
    float
    """
    X, Xd, _ = check_samples(X, Xd)
    T = X.shape[0]
    J = -float(np.mean(model.log_likelihood(X, Xd)))
    return T * J + 0.5 * parameter_count(model.n_components, model.n_dims, form) * np.log(T)
