"""The NLP's option names and defaults, without casadi: what a problem file, the estimator and
:class:`~seds_casadi.fit.config.FitConfig` validate against before any NLP is built."""

from __future__ import annotations

import numpy as np

from ..core.exceptions import InputError

SOLVERS = ("ipopt", "ipopt-lbfgs", "sqp")
HESSIANS = ("exact", "gauss-newton")
"""Solver option ``hessian``: ``"exact"`` (default) or, for MSE, ``"gauss-newton"``: PSD in
the residual part and no cheaper per iteration (both come from the same natural-parameter
products), it ends at "acceptable" accuracy on small synthetic problems and reached worse
local minima on LASA CShape and Sine (docs/theory.md section 5)."""
DEFAULT_MARGIN = 1e-3
"""Default stability margin ``m`` of ``Vdot <= -m V`` per component, relative to the data's own
rate (RMS speed over RMS distance to the target, :func:`data_rate`): the margin in user units
(1/time) is ``DEFAULT_MARGIN * data_rate``; with ``P = I``, ``-lambda_max(A_k + A_k^T)``.

Small on purpose: it only has to keep certificates away from the boundary where
round-off decides (LASA rates are ~0.1-10 times the data rate); a larger margin trades accuracy
for speed.  Relative, so that the same motion in other units gets the same model: an absolute
1e-3 1/h is nothing in mm/s and dominates a motion recorded in micrometres and hours.
"""


def data_rate(X: np.ndarray, Xd: np.ndarray, attractor: np.ndarray) -> float:
    """The data's own rate (1/time): RMS speed over RMS distance to the target, per axis.

    Parameters
    ----------
    X, Xd : ndarray, shape (n_samples, n_dims)
    attractor : ndarray, shape (n_dims,)
    """
    from .scaling import Scaling

    return 1.0 / Scaling.from_data(np.asarray(X, float), np.asarray(Xd, float),
                                   np.asarray(attractor, float)).rate
RATE_BOUND = 50.0
"""Bound on the rates of ``A_k`` in scaled units, i.e. relative to the data's own rate (RMS
speed over RMS distance to the target).

Without a bound the likelihood is unbounded: a component on a few nearly deterministic samples
drives ``|A_k|`` (hence ``Sigma_xd = A Sigma_x A^T + Sigma_r``) to ~1e6 and the joint
covariance loses numerical definiteness (measured on LASA Angle, K = 6).  With the earlier
bound of 1e3 on the entries, SEDS-MSE fits with a learned ``P`` put components of prior 0.002
at rates of ~4e3 (LASA Khamesh, JShape): peak speeds of 100-1000x the demos' in the data box
and fields no fixed-step controller integrates.  SEDS-Likelihood K = 6 fits of the 26 LASA
single shapes use at most 20 (largest ``|A_k|_2`` per shape 2.3-19.6, median 5.8).
With the Cholesky encoding the bound is on ``|A_k|``'s symmetric and skew parts (through the
entries of their factors); with minors it is on the entries of ``A_k``.
"""
DEFAULT_DELTA = 1e-8
"""Floor of the Sylvester minors of ``-(P A + A^T P) - margin P``, scaled units (rate^j)."""
DEFAULT_COV_FLOOR = 1e-4
"""Covariance floor added to ``L L^T`` (scaled units, i.e. relative to the data variance).

A standard deviation of 1% of the RMS distance or speed.  With 1e-6 the joint covariances
of LASA fits reached condition numbers of 1e13 (Angle, CShape, Sine at K = 4..10), which
makes a model file nearly useless as a density; the likelihood is unbounded without a floor.
"""
DEFAULT_DENSITY_WEIGHT = 1e-3
"""Weight of the MSE objective's density term (scaled units, where both terms are ~1).

Eq. 21 alone often has no minimum inside the parameter space: sharper gating keeps lowering
it, so the covariances shrink toward the floor and the means drift while the objective falls
ever more slowly (LASA Sine, K = 6: the smallest covariance eigenvalue went 1.37, 0.86, 0.72,
0.62 at 250, 500, 1000, 2000 iterations, never "optimal").  A weak density term of the
positions gives the NLP an attained minimum; 0 is the paper's eq. 21 alone.
"""


def check_density_weight(objective: str, density_weight: float) -> float:
    """``density_weight`` as a float ``>= 0``; only the MSE objective takes a positive one."""
    try:
        w = float(density_weight)
    except (TypeError, ValueError):
        raise InputError(f"Expected density_weight as a number >= 0, got {density_weight!r}") from None
    if not (np.isfinite(w) and w >= 0):
        raise InputError(f"Expected density_weight >= 0, got {density_weight!r}")
    if w > 0 and objective != "mse":
        raise InputError(f"Expected density_weight = 0 for objective {objective!r} (the density "
                         f"term belongs to 'mse'), got {w}")
    return w
