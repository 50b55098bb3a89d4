"""Initial guesses: EM on ``[xi; xidot]``, and the ways an EM fit (or a previous model) becomes a
feasible start for the solver: the paper's Algorithm 1, a constrained regression of each
``A_k`` for any ``P``, and a previous model projected onto the new problem's condition."""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import warnings

import numpy as np

from ..core.checks import as_array, check_positive_int
from ..core.exceptions import InputError
from ..core.params import Options, Real, check
from ..core.threads import run_threads
from ..core.timing import timed
from ..data.demos import check_samples, degenerate_problem
from ..model.gmm import GMM
from ..model.lyapunov import (
    check_metric,
    is_identity,
    normalize_metric,
    project_component,
    rate_bounds,
    start_headroom,
)
from ..nlp.scaling import Scaling
from ..nlp.settings import DEFAULT_DELTA
from .criteria import bic

DEFAULT_REG_COVAR = 1e-6  # relative to the data variance, see fit_em


INITIAL_GUESSES = ("regression", "algorithm1")
"""How an EM fit becomes a feasible start: ``"regression"`` (default), a constrained
regression of each ``A_k`` through the target (:func:`project`), or the paper's Algorithm 1
(:func:`stabilize`, ``P = I`` only).  Measured on the
30 LASA shapes at K = 6 (SEDS-Likelihood, one run): median 34 iterations against 136, a lower
eq. 23 on 27 of 30 shapes, "optimal" on 28 of 30 against 30 of 30 (docs/benchmarks.md,
convergence sections).  Algorithm 1 stays available to reproduce the paper."""


@timed("em")
def fit_em(X, Xd, n_components: int, attractor=None, random_state: int | None = 0,
           reg_covar: float = DEFAULT_REG_COVAR, n_init: int = 1, max_iter: int = 500) -> GMM:
    """Unconstrained GMM on ``[xi; xidot]`` by EM (full covariances, k-means init).

    Parameters
    ----------
    X, Xd : array_like, shape (n_samples, n_dims)
    n_components : int
    attractor : array_like, shape (n_dims,), optional
        Stored in the model; EM ignores it.  Defaults to the origin.
    reg_covar : float
        Covariance floor relative to the largest per-column data variance: it keeps
        the likelihood bounded on nearly deterministic data.
    random_state : int, optional
        EM's seed.
    n_init : int
        EM restarts.
    max_iter : int
        EM's iteration limit.

    Returns
    -------
    GMM
        The same fit for the same arguments: the last few fits are kept, since every start
        metric of a seed asks for it (EM is deterministic for an integer seed).
    """
    X, Xd, _ = check_samples(X, Xd)
    n_components = check_positive_int("n_components", n_components)
    n, d = X.shape
    if n_components > n:
        raise InputError(f"Expected n_components <= n_samples ({n}), got {n_components}")
    if n < 2:
        raise InputError(f"Expected at least 2 samples, got {n}")
    problem = degenerate_problem(X, Xd, n_components)
    if problem is not None:
        raise InputError(problem)
    target = np.zeros(d) if attractor is None else as_array("attractor", attractor, 1, f"({d},)")
    if not isinstance(random_state, int | np.integer):  # no seed: a new draw each time
        return _fit_em(X, Xd, n_components, target, random_state, reg_covar, n_init, max_iter)
    key = (hashlib.sha1(np.ascontiguousarray(np.hstack([X, Xd]))).hexdigest(), n_components,
           target.tobytes(), int(random_state), float(reg_covar), n_init, max_iter)
    if key not in _EM_FITS:
        _EM_FITS[key] = _fit_em(X, Xd, n_components, target, random_state, reg_covar, n_init,
                                max_iter)
        while len(_EM_FITS) > _EM_FITS_KEPT:
            _EM_FITS.popitem(last=False)
    fit = _EM_FITS[key]
    return dataclasses.replace(fit, meta=dict(fit.meta))


_EM_FITS: collections.OrderedDict = collections.OrderedDict()
_EM_FITS_KEPT = 8


def _fit_em(X, Xd, n_components, target, random_state, reg_covar, n_init, max_iter) -> GMM:
    """scikit-learn's EM on the column-scaled ``[X, Xd]`` (:func:`fit_em`), on one thread
    (:mod:`seds_casadi.core.threads`; its OpenMP library loads with it, so it is limited here)."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.mixture import GaussianMixture

    Z = np.hstack([X, Xd])
    # Scale columns to unit variance for EM's numerics, then map back.
    scale = Z.std(axis=0)
    scale[scale == 0] = 1.0
    gm = GaussianMixture(n_components=n_components, covariance_type="full", init_params="kmeans",
                         reg_covar=reg_covar, random_state=random_state, n_init=n_init,
                         max_iter=max_iter)
    with warnings.catch_warnings(), run_threads():
        warnings.simplefilter("ignore", ConvergenceWarning)
        gm.fit(Z / scale)
    cov = gm.covariances_ * np.outer(scale, scale)[None]
    cov = 0.5 * (cov + np.transpose(cov, (0, 2, 1)))
    return GMM(priors=gm.weights_ / gm.weights_.sum(), means=gm.means_ * scale, covariances=cov,
               attractor=target, meta={"objective": "em", "n_iter": int(gm.n_iter_),
                                       "converged": bool(gm.converged_)})


def stabilize(gmm: GMM, attractor=None, margin: float = 0.0, headroom: float = 0.0) -> GMM:
    """Algorithm 1: turn an EM fit into a model that meets Theorem 1 with ``margin``.

    Keeps ``pi`` and ``mu_x``; replaces ``Sigma_x`` and ``Sigma_xd`` by the
    diagonals of their absolute values and ``Sigma_x,xd`` by minus the diagonal of
    its absolute values, so ``A_k = -D2 D1^-1`` is diagonal.  Diagonal entries of
    ``D2`` are floored so that ``A_k + A_k^T <= -margin I`` (the paper's transform
    leaves ``A_ii ~ 0`` where the EM cross-covariance is ~0), ``Sigma_xd`` is raised
    where needed to keep each 2x2 block positive definite, and
    ``mu_xd = A_k (mu_x - xi*)`` enforces condition (a).

    Parameters
    ----------
    gmm : GMM
    attractor : array_like, shape (n_dims,), optional
        Defaults to ``gmm.attractor``.
    margin : float
        Required ``-lambda_max(A_k + A_k^T)``, in the model's units (1/time).
    headroom : float
        Extra rate (1/time) for every floored ``A_ii``: ``-(A_k + A_k^T) - margin I`` is then
        diagonal with entries ``>= headroom``, so its ``j``-th leading minor is
        ``>= headroom^j`` (the solver's minor floor, :func:`seds_casadi.model.lyapunov.start_headroom`).

    Returns
    -------
    GMM
    """
    d = gmm.n_dims
    target = gmm.attractor if attractor is None else as_array("attractor", attractor, 1, f"({d},)")
    if target.shape != (d,):
        raise InputError(f"Expected attractor with shape ({d},), got {target.shape}")
    _check_rates(margin, headroom)
    K = gmm.n_components
    cov = gmm.covariances
    idx = np.arange(d)
    d1 = np.abs(cov[:, idx, idx])  # Sigma_x diagonal
    d2 = np.abs(cov[:, d + idx, idx])  # |Sigma_xd,x| diagonal
    d3 = np.abs(cov[:, d + idx, d + idx])  # Sigma_xd diagonal
    tiny = 1e-12 * max(d1.max(), 1.0)
    d1 = np.maximum(d1, tiny)
    # A_ii = -d2/d1 and A + A^T = diag(-2 d2/d1): need 2 d2/d1 >= margin, with headroom
    # so that the guess is strictly feasible for the solver's minors.
    rate_floor = max(0.5 * margin * 1.01, 0.5 * (margin + headroom), 1e-8)
    d2 = np.maximum(d2, rate_floor * d1)
    # PD of [[d1, -d2], [-d2, d3]]  <=>  d1 d3 > d2^2
    d3 = np.maximum(d3, 1.01 * d2**2 / d1 + tiny)
    new_cov = np.zeros_like(cov)
    new_cov[:, idx, idx] = d1
    new_cov[:, d + idx, d + idx] = d3
    new_cov[:, d + idx, idx] = -d2
    new_cov[:, idx, d + idx] = -d2
    A = -d2 / d1  # (K, d) diagonal of A_k
    mu_x = gmm.means[:, :d]
    means = np.hstack([mu_x, A * (mu_x - target)])
    meta = dict(gmm.meta, initial_guess="algorithm1", margin=float(margin))
    return GMM(gmm.priors, means, new_cov.reshape(K, 2 * d, 2 * d), target, meta)


def project(gmm: GMM, X, Xd, attractor=None, margin: float = 0.0, P=None,
            headroom: float = 0.0) -> GMM:
    """Algorithm 1 generalised to a Lyapunov metric ``P``: a constrained fit of each ``A_k``.

    Keeps ``pi``, ``mu_x`` and ``Sigma_x`` of the EM fit.  Each ``A_k`` is the
    responsibility-weighted least-squares fit of ``xidot = A_k (xi - xi*)`` (a regression
    through the target, so condition (a) costs nothing at the data) among the matrices with
    ``Vdot <= -(margin + headroom) V`` (:func:`constrained_regression`; a convex problem whose
    steps are the projection :func:`seds_casadi.model.lyapunov.project_component`).  Projecting the
    unconstrained fit instead is no good start: on thin components the fit is ill-determined
    across the motion, and with ``P != I`` its projection can turn that into large velocities
    on the data (measured on LASA Angle).  The EM fit's own ``A_k`` is not used:
    its offset ``b_k`` is free, and forcing ``b_k = -A_k xi*`` on it moves the velocity at
    the component's mean by ``A_k (mu_x - xi*) - mu_xd``, which is large on thin components.
    The conditional covariance is the weighted residual covariance (floored), so the joint
    covariance is positive definite, and ``mu_xd = A_k (mu_x - xi*)``.

    Parameters
    ----------
    gmm : GMM
        The EM fit.
    X, Xd : array_like, shape (n_samples, n_dims)
        The data it was fitted to.
    attractor : array_like, shape (n_dims,), optional
        Defaults to ``gmm.attractor``.
    margin, headroom : float
        Required rate and extra rate (1/time, the model's units): the headroom keeps the
        solver's minors above their floor at the start.
    P : array_like, shape (n_dims, n_dims), optional
        The Lyapunov metric; ``None`` is the identity.

    Returns
    -------
    GMM
        With ``metric`` the normalised ``P``.
    """
    X, Xd, target = check_samples(X, Xd, gmm.attractor if attractor is None else attractor)
    d = gmm.n_dims
    if X.shape[1] != d:
        raise InputError(f"Expected X with shape (n_samples, {d}) like the model, got {X.shape}")
    _check_rates(margin, headroom)
    P = _start_metric(P, d)
    H = gmm.responsibilities(X)
    E = X - target
    floor = 1e-6 * max(float(np.mean(np.sum(Xd**2, axis=1)) / d), np.finfo(float).tiny)
    cov = gmm.covariances
    new_cov = np.empty_like(cov)
    means = np.empty_like(gmm.means)
    for k in range(gmm.n_components):
        w = H[:, k]
        A = constrained_regression((E.T * w) @ E, (Xd.T * w) @ E, P, margin + headroom)
        R = Xd - E @ A.T
        residual = (R.T * w) @ R / max(w.sum(), 1e-300) + floor * np.eye(d)
        sx = cov[k, :d, :d]
        sdx = A @ sx
        new_cov[k, :d, :d] = sx
        new_cov[k, d:, :d] = sdx
        new_cov[k, :d, d:] = sdx.T
        sdd = sdx @ A.T + 0.5 * (residual + residual.T)
        new_cov[k, d:, d:] = 0.5 * (sdd + sdd.T)
        means[k, :d] = gmm.means[k, :d]
        means[k, d:] = A @ (gmm.means[k, :d] - target)
    meta = dict(gmm.meta, initial_guess="projection", margin=float(margin))
    return GMM(gmm.priors, means, new_cov, target, meta, P)


REGRESSION_ITERATIONS = 500


def constrained_regression(Sxx: np.ndarray, Sdx: np.ndarray, P: np.ndarray, rate: float,
                           n_iter: int = REGRESSION_ITERATIONS) -> np.ndarray:
    """``argmin_A tr(A Sxx A^T) - 2 tr(A Sdx^T)`` subject to ``lambda_max(PA + A^T P, P) <= -rate``.

    That is the weighted least squares ``sum_t w_t |A e_t - xd_t|^2`` with ``Sxx = sum w e e^T``
    and ``Sdx = sum w xd e^T``.  Accelerated projected gradient in whitened coordinates
    ``B = R^T A R^-T`` (``P = R R^T``), where the constraint is ``B + B^T <= -rate I`` and its
    Euclidean projection clips the symmetric part's eigenvalues.  Started from the projection of
    ``-rate I``, so directions the data do not determine stay small.

    Parameters
    ----------
    Sxx, Sdx : ndarray, shape (d, d)
    P : ndarray, shape (d, d)
    rate : float
    n_iter : int
        Projected-gradient iterations.

    Returns
    -------
    A : ndarray, shape (d, d)
    """
    d = Sxx.shape[0]
    R = np.linalg.cholesky(P)
    Rinv = np.linalg.inv(R)

    def to_a(B):
        return Rinv.T @ B @ R.T

    def grad_b(B):  # d/dB of the objective through A = R^-T B R^T
        return Rinv @ (2.0 * (to_a(B) @ Sxx - Sdx)) @ R

    def proj(B):
        return R.T @ project_component(to_a(B), P, rate) @ Rinv.T

    lipschitz = 2.0 * np.linalg.eigvalsh(Sxx)[-1] * (np.linalg.norm(R, 2) * np.linalg.norm(Rinv, 2)) ** 2
    if not lipschitz > 0:
        return project_component(-rate * np.eye(d), P, rate)
    B = proj(-rate * np.eye(d))
    Y, t = B.copy(), 1.0
    for _ in range(n_iter):
        B_next = proj(Y - grad_b(Y) / lipschitz)
        t_next = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
        Y = B_next + ((t - 1.0) / t_next) * (B_next - B)
        B, t = B_next, t_next
    return to_a(B)


def select_k_bic(X, Xd, k_range=range(1, 11), attractor=None, random_state: int | None = 0,
                 reg_covar: float = DEFAULT_REG_COVAR) -> tuple[int, dict[int, float], dict[int, GMM]]:
    """EM for every ``K`` in ``k_range``; return the ``K`` of lowest BIC, the BIC curve and the fits.

    ``K`` larger than the number of samples is skipped.

    Parameters
    ----------
    X, Xd : array_like, shape (n_samples, n_dims)
    k_range : iterable of int
        The ``K`` tried.
    attractor : array_like, shape (n_dims,), optional
        Stored in the fits.
    random_state : int, optional
        EM's seed.
    reg_covar : float
        EM's covariance floor.
    """
    X, Xd, _ = check_samples(X, Xd)
    curve, fits = {}, {}
    for k in k_range:
        k = check_positive_int("K", k)
        if k > X.shape[0]:
            continue
        fits[k] = fit_em(X, Xd, k, attractor=attractor, random_state=random_state, reg_covar=reg_covar)
        curve[k] = bic(fits[k], X, Xd, "em")
    if not curve:
        raise InputError(f"No K in {list(k_range)} fits {X.shape[0]} samples")
    best = min(curve, key=curve.get)
    return best, curve, fits


def from_model(model: GMM, attractor, margin: float = 0.0, headroom: float = 0.0,
               P=None) -> tuple[GMM, dict]:
    """A previous model as the initial guess of a new fit (warm start, incremental retraining).

    The previous model was certified for its own problem; the new problem's margin, metric or
    scaling (the headroom is in the new data's units) may still refuse it.  Each component whose
    rate misses ``margin + headroom`` is moved to the nearest ``A_k`` that meets it
    (:func:`seds_casadi.model.lyapunov.project_component`, as :func:`project` does), keeping
    ``pi``, ``mu_x``, ``Sigma_x`` and the conditional covariance; ``mu_xd = A_k (mu_x - xi*)``
    enforces condition (a) exactly.

    Parameters
    ----------
    model : GMM
        The previous model (its ``K`` is the new fit's).
    attractor : array_like, shape (n_dims,)
        The new data's target; it must be the model's attractor.
    margin, headroom : float
        Required rate and the extra rate that keeps the solver's minors above their floor.
    P : array_like, shape (n_dims, n_dims), optional
        The new fit's metric (``None``: identity); a model metric other than that is dropped.

    Returns
    -------
    initial : GMM
    note : dict
        ``used_as_is`` (bool), ``projected_components`` (list of int), ``rates_before``
        (per component, the generalised rate ``lambda_max``), ``required_rate``, ``message``.
    """
    d = model.n_dims
    target = as_array("attractor", attractor, 1, f"({d},)")
    if target.shape != (d,):
        raise InputError(f"Expected the data's target with the initial model's {d} dimensions, "
                         f"got shape {target.shape}")
    scale = 1.0 + float(np.abs(target).max())
    if np.abs(model.attractor - target).max() > 1e-9 * scale:
        raise InputError(f"Expected the initial model's attractor {model.attractor.tolist()} to be "
                         f"the data's target, got target {target.tolist()}")
    P = _start_metric(P, d)
    rate = float(margin) + float(headroom)
    A_all, _ = model.linear_systems()
    lam, _ = rate_bounds(A_all, P)
    bad = [int(k) for k in np.flatnonzero(lam > -rate)]
    cov, means = model.covariances.copy(), model.means.copy()
    for k in range(model.n_components):
        A_old, sx = A_all[k], cov[k, :d, :d]
        A = project_component(A_old, P, rate) if k in bad else A_old
        residual = cov[k, d:, d:] - A_old @ sx @ A_old.T
        residual = 0.5 * (residual + residual.T)
        w, V = np.linalg.eigh(residual)
        residual = (V * np.maximum(w, 1e-9 * max(float(w.max()), np.finfo(float).tiny))) @ V.T
        cov[k, d:, :d] = A @ sx
        cov[k, :d, d:] = (A @ sx).T
        cov[k, d:, d:] = A @ sx @ A.T + residual
        means[k, d:] = A @ (means[k, :d] - target)
    dropped = not model.metric_is_identity and not np.allclose(model.metric, P)
    message = ("the previous model is the start, as it is" if not bad else
               f"components {bad} of the previous model missed the required rate {rate:.3g} "
               "(margin + solver headroom) and were projected onto it")
    if dropped:
        message += "; its Lyapunov metric was replaced by this fit's"
    note = {"used_as_is": not bad and not dropped, "projected_components": bad,
            "rates_before": lam.tolist(), "required_rate": rate, "message": message}
    meta = dict(model.meta, initial_guess="model", margin=float(margin))
    return GMM(model.priors, means, cov, target, meta, P), note


def start_headroom_for(X, Xd, attractor, P: np.ndarray, delta: float = DEFAULT_DELTA) -> float:
    """The headroom (1/time, user units) that keeps a start's minors at least twice the solver's
    floor ``delta``: :func:`~seds_casadi.model.lyapunov.start_headroom` over the data's rate.

    Parameters
    ----------
    X, Xd : ndarray, shape (n_samples, n_dims)
    attractor : ndarray, shape (n_dims,)
    P : ndarray, shape (n_dims, n_dims)
    delta : float
        The solver's minor floor (scaled units).
    """
    return start_headroom(delta, P) / Scaling.from_data(X, Xd, attractor).rate


def feasible_start(em: GMM, X, Xd, attractor, margin: float, P: np.ndarray, headroom: float,
                   method: str = "regression") -> GMM:
    """The start of one solve from an EM fit (:data:`INITIAL_GUESSES`); every method leaves the
    solver's minors at least twice its floor by ``headroom`` (1/time).  Algorithm 1 serves
    ``P = I`` only; for another ``P`` the regression is used.

    Parameters
    ----------
    em : GMM
        The EM fit.
    X, Xd : ndarray, shape (n_samples, n_dims)
    attractor : ndarray, shape (n_dims,)
    margin, headroom : float
        Required rate and extra rate (1/time).
    P : ndarray, shape (n_dims, n_dims)
        The start's metric.
    method : {"regression", "algorithm1"}
    """
    if check("initial_guess", method, Options(INITIAL_GUESSES)) == "algorithm1" and is_identity(P):
        return stabilize(em, attractor, margin=margin, headroom=headroom)
    return project(em, X, Xd, attractor, margin=margin, P=P, headroom=headroom)


def _start_metric(P, d: int) -> np.ndarray:
    """``P`` normalised (``trace P = d``), the identity for ``None``."""
    return np.eye(d) if P is None else normalize_metric(check_metric(P, d, "P"))


def _check_rates(margin: float, headroom: float) -> None:
    for name, value in (("margin", margin), ("headroom", headroom)):
        check(name, value, Real(0))
