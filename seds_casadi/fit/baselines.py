"""Baselines without a stability certificate: Gaussian process regression (the paper's GPR).

:class:`GPRBaseline` fits one scikit-learn ``GaussianProcessRegressor`` per output dimension
on the pooled ``(xi, xidot)`` pairs and is itself a velocity field ``f(X) -> Xd``, so the
metrics, the rollouts and :func:`seds_casadi.verification.verify.verify` take it like a GMM. It has no
Theorem 1 certificate: the verification module reports only its sampled evidence (``f(xi*)``,
``Vdot`` samples, rollouts, spurious equilibria) and never says "certified".

The prior mean is zero (scikit-learn's default, the standard GPR): far from the data the
predicted velocity decays to zero, which is where GPR's spurious attractors come from (the
paper's Fig. 3c). LWPR and the paper's BM have no maintained Python package and are not
reimplemented here (docs/examples.md).
"""

from __future__ import annotations

import warnings

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.exceptions import ConvergenceWarning

from ..core.checks import as_array, check_positive_int
from ..core.exceptions import InputError, NotFittedError
from ..data.demos import Demos

DEFAULT_MAX_POINTS = 1000  # GPR costs O(n^3) per hyperparameter step; more points are subsampled
PREDICT_CHUNK = 4096  # rows per kernel evaluation: bounds the (chunk, n_train) matrix in memory
LENGTH_SCALE_REL = 0.1  # initial RBF length scale, relative to the data extent
NOISE_REL = 1e-2  # initial noise level, relative to the mean squared velocity


class GPRBaseline(BaseEstimator, RegressorMixin):
    """GPR velocity field: one ``GaussianProcessRegressor`` per output dimension.

    Kernel per dimension: ``C * RBF(l) + White(s)`` (isotropic RBF: the positions share one
    unit), hyperparameters by maximum marginal likelihood from data-relative initial values.

    Parameters
    ----------
    max_points : int
        At most this many training points; more are subsampled evenly along the pooled data
        (``n_train_`` says how many were used).
    n_restarts_optimizer : int
        Extra random restarts of the hyperparameter optimizer, per dimension.
    random_state : int

    Attributes
    ----------
    regressors_ : list of GaussianProcessRegressor, length n_dims
    n_features_in_ : int
        ``n_dims``.
    n_train_ : int
        Training points actually used.
    attractor_ : ndarray, shape (n_dims,) or None
        The target given to :meth:`fit` (``Demos.target`` for demos); GPR does not use it.
    fit_notes_ : list of str
        The hyperparameter optimizer's convergence warnings (e.g. a noise level at its lower
        bound on noise-free data), kept here instead of printed.
    """

    def __init__(self, max_points: int = DEFAULT_MAX_POINTS, n_restarts_optimizer: int = 0,
                 random_state: int = 0):
        self.max_points = max_points
        self.n_restarts_optimizer = n_restarts_optimizer
        self.random_state = random_state

    def fit(self, X, Xd=None, attractor=None) -> GPRBaseline:
        """Fit the regressors.

        Parameters
        ----------
        X : Demos or array_like, shape (n_samples, n_dims)
        Xd : array_like, shape (n_samples, n_dims), optional
            Required unless ``X`` is a ``Demos``.
        attractor : array_like, shape (n_dims,), optional
            Kept as ``attractor_`` for the caller (verification, plots); not used by the fit.

        Returns
        -------
        self
        """
        X, Xd, attractor = _inputs(X, Xd, attractor)
        max_points = check_positive_int("max_points", self.max_points, 2)
        restarts = check_positive_int("n_restarts_optimizer", self.n_restarts_optimizer, 0)
        seed = check_positive_int("random_state", self.random_state, 0)
        idx = _even_subsample(X.shape[0], max_points)
        Xt, Yt = X[idx], Xd[idx]
        fits = [_fit_one(Xt, Yt[:, j], restarts, seed) for j in range(X.shape[1])]
        self.regressors_ = [reg for reg, _ in fits]
        self.fit_notes_ = [f"output {j}: {note}" for j, (_, notes) in enumerate(fits) for note in notes]
        self.n_features_in_ = X.shape[1]
        self.n_train_ = len(idx)
        self.attractor_ = attractor
        return self

    @property
    def n_dims(self) -> int:
        """State dimension (the plotting helpers read it)."""
        self._check_fitted()
        return self.n_features_in_

    def _check_fitted(self) -> None:
        if not hasattr(self, "regressors_"):
            raise NotFittedError("This GPRBaseline instance is not fitted yet; call fit first")

    def predict(self, X) -> np.ndarray:
        """Velocity at ``X``.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_dims)

        Returns
        -------
        Xd : ndarray, shape (n_samples, n_dims)
        """
        self._check_fitted()
        X = as_array("X", X, 2, "(n_samples, n_dims)")
        if X.shape[1] != self.n_features_in_:
            raise InputError(f"Expected X with shape (n_samples, {self.n_features_in_}), got {X.shape}")
        return self._velocity(X)

    def __call__(self, X) -> np.ndarray:
        """``predict`` without input checks, for rollouts (which may step to inf or NaN)."""
        self._check_fitted()
        X = np.asarray(X, dtype=float)
        bad = ~np.all(np.isfinite(X), axis=1)
        if not bad.any():
            return self._velocity(X)
        out = np.full(X.shape, np.nan)
        out[~bad] = self._velocity(X[~bad])
        return out

    def _velocity(self, X: np.ndarray) -> np.ndarray:
        # The posterior mean k(X, X_train) alpha (zero prior mean, normalize_y=False), without
        # GaussianProcessRegressor.predict's per-call checks: rollouts call this thousands of
        # times on a few points each (tests check it equals predict).
        out = np.empty((X.shape[0], self.n_features_in_))
        for s in range(0, X.shape[0], PREDICT_CHUNK):
            rows = slice(s, s + PREDICT_CHUNK)
            for j, reg in enumerate(self.regressors_):
                out[rows, j] = reg.kernel_(X[rows], reg.X_train_) @ reg.alpha_
        return out

    @property
    def parameter_count(self) -> int:
        """Stored numbers needed to predict: the kernel hyperparameters plus the training
        inputs and one weight per point and output (the paper's Table II note)."""
        self._check_fitted()
        d = self.n_features_in_
        return sum(len(reg.kernel_.theta) for reg in self.regressors_) + self.n_train_ * 2 * d


def _inputs(X, Xd, attractor) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Validated ``(X, Xd, attractor)`` from a Demos or arrays."""
    if isinstance(X, Demos):
        if Xd is not None:
            raise InputError("Expected Xd=None when X is a Demos container")
        demos = X
        X, Xd = demos.X, demos.Xd
        attractor = demos.target if attractor is None else attractor
    elif Xd is None:
        raise InputError("Expected Xd (velocities) with X, or a Demos container")
    X = as_array("X", X, 2, "(n_samples, n_dims)")
    Xd = as_array("Xd", Xd, 2, f"({X.shape[0]}, {X.shape[1]})")
    if Xd.shape != X.shape:
        raise InputError(f"Expected Xd with shape {X.shape} like X, got {Xd.shape}")
    if X.shape[0] < 2:
        raise InputError(f"Expected at least 2 samples, got {X.shape[0]}")
    if attractor is not None:
        attractor = as_array("attractor", attractor, 1, f"({X.shape[1]},)")
        if attractor.shape != (X.shape[1],):
            raise InputError(f"Expected attractor with shape ({X.shape[1]},), got {attractor.shape}")
    return X, Xd, attractor


def _even_subsample(n: int, max_points: int) -> np.ndarray:
    """Indices of at most ``max_points`` samples spread evenly over ``0..n-1``."""
    if n <= max_points:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, max_points).round().astype(int))


def _fit_one(X: np.ndarray, y: np.ndarray, restarts: int, seed: int):
    """One ``GaussianProcessRegressor`` with data-relative initial values and bounds."""
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    extent = float(np.max(np.ptp(X, axis=0)))
    extent = extent if extent > 0 else 1.0
    power = float(np.mean(y ** 2))
    power = power if power > 0 else 1.0
    kernel = (ConstantKernel(power, (1e-3 * power, 1e3 * power))
              * RBF(LENGTH_SCALE_REL * extent, (1e-3 * extent, 10 * extent))
              + WhiteKernel(NOISE_REL * power, (1e-10 * power, power)))
    reg = GaussianProcessRegressor(kernel, normalize_y=False, n_restarts_optimizer=restarts,
                                   random_state=seed, copy_X_train=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ConvergenceWarning)
        reg.fit(X, y)
    notes = [str(w.message).split("\n")[0] for w in caught if issubclass(w.category, ConvergenceWarning)]
    return reg, notes
