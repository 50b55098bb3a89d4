"""``SEDS``: a scikit-learn style estimator of globally stable dynamical systems.

>>> from seds_casadi.fit.estimator import SEDS
>>> SEDS(n_components=3)._check_params().objective  # None: the recommended for the order
'rollout'
>>> SEDS()._check_params(n_demos=0).objective  # pooled arrays: nothing to roll out
'likelihood'
>>> SEDS(order=2)._check_params().objective
'mse'
"""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np

from ..core.exceptions import InputError, NotCertifiedError, NotFittedError
from ..core.log import progress, quiet
from ..core.params import Boolean, Integer, IntegerRange, Nothing, Options, validate
from ..core.types import ArrayLike
from ..data.demos import Demos, check_samples, origin_attractor
from ..data.states import state_inputs
from ..nlp.settings import RATE_BOUND
from ..verification.verify import verify
from .config import (
    BIC_K_RANGE,
    CONSTRAINTS,
    SEED_MAX,
    VALIDATION_K_RANGE,
    VELOCITY_SCALES,
    FitConfig,
    fill_recommended,
    recommended,
    seeds_in_range,
)
from .initial import DEFAULT_REG_COVAR
from .learn import learn


class SEDS:
    """Stable Estimator of Dynamical Systems (paper Sections IV-V).

    Parameters
    ----------
    n_components : int, "auto" or "bic", optional
        ``K``; ``"auto"`` chooses it over ``k_range`` as ``select`` says; ``"bic"`` by BIC
        (eq. 22) whatever ``select`` is.  None: the recommended for the motion order and the
        data (:func:`~seds_casadi.fit.config.fill_recommended`): ``K = 6``.
    objective : {"likelihood", "mse", "direction", "rollout"}, optional
        None: the recommended (at order 1 the SEDS-Likelihood fit refined by its rollouts,
        SEDS-Likelihood alone for pooled arrays; SEDS-MSE at order 2).
    k_range : tuple of int, optional
        Inclusive ``(k_min, k_max)`` that ``"auto"`` and ``"bic"`` choose ``K`` over (None:
        4 to 8 for a choice by validation, 1 to 10 for BIC).
    n_starts : int
        EM seeds tried; the best certified result is kept.
    margin : float, optional
        Required ``Vdot <= -margin V`` per component, in 1/time of the data
        (``-lambda_max(A_k + A_k^T)`` for ``P = I``); None:
        :data:`~seds_casadi.nlp.settings.DEFAULT_MARGIN` times the data's own rate, so that
        the same motion in other units gets the same model.
    encoding : {"auto", "minors", "cholesky"}
        Stability constraint encoding (docs/theory.md); ``"auto"``: Cholesky
        (:func:`~seds_casadi.model.encodings.resolve_encoding`); ``"minors"`` is the paper's.
    lyapunov : {"identity", "learned", "auto"} or array_like, shape (n_dims, n_dims), optional
        The metric ``P`` of ``V = (xi - xi*)^T P (xi - xi*)``: the paper's identity, learned
        from the data with the model, chosen by validation, or a given symmetric positive
        definite matrix.  None: the recommended (at order 1 chosen by validation between the
        identity and learned where it selects, learned otherwise; the identity in the scaled
        state at order 2, :func:`~seds_casadi.fit.config.fill_recommended`).
    lyapunov_solve : {"joint", "two-stage"}
        For ``"learned"``: ``P`` learned jointly with the model, or fixed from the data first.
    solver : {"ipopt", "ipopt-lbfgs", "sqp"}
    solver_options : dict, optional
        Passed to the solver plugin.
    random_state : int
        First EM seed.
    require_certified : bool
        Raise :class:`~seds_casadi.core.exceptions.NotCertifiedError` if verification refuses the model.
    verbose : bool
        Progress lines on stderr.
    n_jobs : int
        Worker processes for the K sweep or the starts (default 1: serial); results equal
        the serial ones.
    warm_start : bool
        scikit-learn's convention: when True and the estimator is fitted, the next ``fit``
        starts from ``model_`` (one solve at its ``K``; ``n_components``, ``k_range``,
        ``n_starts`` and ``random_state`` are then not used).  Pass every demo, old and new:
        the model holds no data and is only the starting point.  What the start needed is in
        ``solve_result_.info["warm_start"]``.
    initial_guess : {"regression", "algorithm1"}
        How each EM fit becomes a feasible start: a constrained regression of each ``A_k``
        (default), or the paper's Algorithm 1 (:data:`~seds_casadi.fit.initial.INITIAL_GUESSES`).
    order : {1, 2}
        Motion order.  2 learns a second-order SEDS (paper Section V.C): the state is
        ``[x; v]``, the data ``[v; a]``, the target ``[x*; 0]``, learned as a ``2 d``
        dimensional SEDS in per-block scaled units (:mod:`seds_casadi.data.states`);
        ``fit`` then takes position demos, state demos or pooled states, and ``predict``
        states ``(n, 2 d)``.  A matrix ``lyapunov`` is in user units.
    density_weight : float, optional
        ``objective="mse"`` only: weight of the density term that gives eq. 21 a minimum
        (None: :data:`~seds_casadi.nlp.settings.DEFAULT_DENSITY_WEIGHT`; 0: eq. 21 alone).
    reg_covar : float
        EM's covariance floor, relative to the data variance.
    select : {"bic", "validation"}, optional
        With ``n_components="auto"``: ``K`` by BIC, or ``K`` (and with ``lyapunov="auto"`` the
        metric) by the rollouts on demos left out of the fit (needs ``Demos``).  None: the
        recommended (validation where there is ``K`` or ``P`` to choose and two or more demos).
    rate_bound : float
        The components' rates at most this times the data's own rate (RMS speed over RMS
        distance to the target; :data:`~seds_casadi.nlp.settings.RATE_BOUND`).
    control_period : float, optional
        The step (time units of the data) the controller integrates the model with: rates are
        bounded so that explicit Euler at that step stays stable, and the verification checks
        it (default: the demos' median sample interval is checked, and not enforced).
    velocity_scales : tuple of float
        Order 2: the velocity block's scalars (over the RMS speed), one candidate fit each,
        the one whose rollouts reproduce the demos best kept
        (:data:`~seds_casadi.fit.config.VELOCITY_SCALES`).

    Attributes
    ----------
    model_ : GMM
    solve_result_ : SolveResult
    fit_outcome_ : FitOutcome
        Starts, BIC curve, build times.
    verification_ : VerificationReport
    n_components_ : int
    """

    def __init__(self, n_components: int | str | None = None,
                 objective: str | None = None, *, k_range: tuple[int, int] | None = None,
                 n_starts: int = 1, margin: float | None = None, encoding: str = "auto",
                 lyapunov: str | ArrayLike | None = None, lyapunov_solve: str = "joint",
                 solver: str = "ipopt", solver_options: dict | None = None, random_state: int = 0,
                 reg_covar: float = DEFAULT_REG_COVAR, require_certified: bool = True,
                 verbose: bool = False, n_jobs: int = 1, warm_start: bool = False,
                 initial_guess: str = "regression", order: int = 1,
                 density_weight: float | None = None, control_period: float | None = None,
                 select: str | None = None, rate_bound: float = RATE_BOUND,
                 velocity_scales: tuple[float, ...] = VELOCITY_SCALES):
        self.n_components = n_components
        self.objective = objective
        self.k_range = k_range
        self.n_starts = n_starts
        self.margin = margin
        self.encoding = encoding
        self.lyapunov = lyapunov
        self.lyapunov_solve = lyapunov_solve
        self.solver = solver
        self.solver_options = solver_options
        self.random_state = random_state
        self.reg_covar = reg_covar
        self.require_certified = require_certified
        self.verbose = verbose
        self.n_jobs = n_jobs
        self.warm_start = warm_start
        self.initial_guess = initial_guess
        self.order = order
        self.density_weight = density_weight
        self.control_period = control_period
        self.select = select
        self.rate_bound = rate_bound
        self.velocity_scales = velocity_scales

    # scikit-learn's parameter protocol, without depending on BaseEstimator
    @classmethod
    def _param_names(cls) -> list[str]:
        return [p for p in inspect.signature(cls.__init__).parameters if p != "self"]

    def get_params(self, deep: bool = True) -> dict:
        """Get params.

        Parameters
        ----------
        deep : bool
            scikit-learn's flag; this estimator holds no sub-estimators.
        """
        return {name: getattr(self, name) for name in self._param_names()}

    def set_params(self, **params) -> SEDS:
        for name, value in params.items():
            if name not in self._param_names():
                raise InputError(f"Unknown parameter {name!r} for SEDS; expected one of "
                                 f"{', '.join(self._param_names())}")
            setattr(self, name, value)
        return self

    def __repr__(self) -> str:
        defaults = {p.name: p.default for p in inspect.signature(type(self).__init__).parameters.values()}
        changed = [f"{k}={v!r}" for k, v in self.get_params().items() if _differs(defaults.get(k), v)]
        return f"SEDS({', '.join(changed)})"

    def _check_params(self, n_demos: int | None = None) -> FitConfig:
        """Validate every constructor parameter and return the fit's :class:`FitConfig`, the
        options left None filled for ``n_demos`` demos (0: pooled arrays; None: two or more,
        :func:`~seds_casadi.fit.config.fill_recommended`); each problem is one
        :class:`InputError`."""
        validate(self.get_params(), _ESTIMATOR_CONSTRAINTS)
        if isinstance(self.n_starts, int) and not seeds_in_range(self.random_state, self.n_starts):
            raise InputError(f"Expected random_state + n_starts - 1 <= {SEED_MAX} (2**32 - 1; start s "
                             f"uses random_state + s), got random_state {self.random_state} with "
                             f"n_starts {self.n_starts}")
        if self.order == 2 and self.warm_start:
            raise InputError("Expected warm_start=False with order=2: a warm start from a "
                             "second-order model is not supported")
        filled = fill_recommended(
            self.order, n_demos, **_k_options(self.n_components, self.k_range, self.select,
                                              recommended(self.order, n_demos)),
            objective=self.objective, lyapunov=self.lyapunov)
        return FitConfig(
            **filled, n_starts=self.n_starts, seed=self.random_state, margin=self.margin,
            encoding=self.encoding, lyapunov_solve=self.lyapunov_solve,
            solver=self.solver, solver_options=self.solver_options, reg_covar=self.reg_covar,
            initial_guess=self.initial_guess, density_weight=self.density_weight,
            n_jobs=self.n_jobs, order=self.order, control_period=self.control_period,
            rate_bound=self.rate_bound, velocity_scales=self.velocity_scales)

    def fit(self, X: Demos | ArrayLike, Xd: ArrayLike | None = None,
            attractor: ArrayLike | None = None) -> SEDS:
        """Learn the model.

        Parameters
        ----------
        X : Demos or array_like, shape (n_samples, n_dims)
            Demonstrations, or pooled positions.
        Xd : array_like, shape (n_samples, n_dims), optional
            Pooled velocities (required unless ``X`` is a ``Demos``).
        attractor : array_like, shape (n_dims,), optional
            The target; defaults to ``Demos.target`` or the origin, with a
            :class:`~seds_casadi.core.exceptions.DataWarning` when the data do not end there.

        Returns
        -------
        self
        """
        self._check_params()  # bad parameters before the data are looked at
        X, Xd, attractor, demos = _fit_inputs(X, Xd, attractor, self.order)
        init_model = getattr(self, "model_", None) if self.warm_start else None
        # a warm start has its K and leaves no demo out: the recommendation without validation
        n_demos = 0 if demos is None else 1 if init_model is not None else len(demos.demos)
        config = self._check_params(n_demos=n_demos)
        outcome = learn(X, Xd, attractor, config, log=progress if self.verbose else quiet,
                        init_model=init_model, demos=demos)
        report = verify(outcome.result.model, demos, margin=outcome.result.margin,
                        control_period=self.control_period)
        if self.require_certified and not report.certified:
            raise NotCertifiedError(f"verification refused the learned model: {report.statement}")
        report.warn()
        self.fit_outcome_ = outcome
        self.solve_result_ = outcome.result
        self.verification_ = report
        self.n_components_ = outcome.n_components
        self.model_ = dataclasses.replace(
            outcome.result.model, meta=dict(outcome.result.model.meta, verification=report.statement))
        return self

    def predict(self, X: ArrayLike) -> np.ndarray:
        """Velocity ``f(xi)`` of the learned model.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_dims)

        Returns
        -------
        Xd : ndarray, shape (n_samples, n_dims)
        """
        if not hasattr(self, "model_"):
            raise NotFittedError("This SEDS instance is not fitted yet; call fit first")
        return self.model_.velocity(X)


def _differs(default, value) -> bool:
    """``value != default`` for parameters that may be arrays (a matrix ``lyapunov``)."""
    try:
        return bool(default != value)
    except (TypeError, ValueError):
        return True


def _k_options(n_components, k_range, select, rec: dict) -> dict:
    """``n_components``, ``k_range`` and ``select`` for :func:`fill_recommended` from the
    estimator's: ``"bic"`` sweeps ``k_range`` (default :data:`BIC_K_RANGE`) by BIC; ``"auto"``
    chooses over ``k_range`` (default :data:`VALIDATION_K_RANGE`, or :data:`BIC_K_RANGE` for
    BIC) as ``select`` (default the recommendation's) says; None leaves ``K`` to the
    recommendation unless ``k_range`` is given.

    >>> _k_options("bic", None, None, {})
    {'n_components': None, 'k_range': (1, 10), 'select': 'bic'}
    """
    if n_components == "bic":
        return {"n_components": None, "k_range": tuple(k_range or BIC_K_RANGE), "select": "bic"}
    if n_components == "auto":
        select = select or rec.get("select", "bic")
        default = VALIDATION_K_RANGE if select == "validation" else BIC_K_RANGE
        return {"n_components": None, "k_range": tuple(k_range or default), "select": select}
    return {"n_components": None if n_components is None else int(n_components),
            "k_range": None if k_range is None or n_components is not None else tuple(k_range),
            "select": select}


_ESTIMATOR_CONSTRAINTS = {
    "n_components": (Integer(1), Options(("auto", "bic")), Nothing()),
    "k_range": (IntegerRange(1), Nothing()),
    "random_state": CONSTRAINTS["seed"],
    "require_certified": Boolean(),
    "verbose": Boolean(),
    "warm_start": Boolean(),
}
"""The estimator's own options; the fit's are :data:`seds_casadi.fit.config.CONSTRAINTS`."""


def _fit_inputs(X, Xd, attractor, order: int):
    """``(X, Xd, attractor, demos)`` from what ``fit`` was given: demos, or pooled arrays."""
    demos = X if isinstance(X, Demos) else None
    if order == 2:
        X, Xd, attractor, demos = state_inputs(X, Xd, attractor)
    elif demos is not None:
        if demos.meta.get("order") == 2:
            raise InputError("Expected position demos for order=1, got second-order state demos "
                             "([x; v]); use SEDS(order=2)")
        if Xd is not None:
            raise InputError("Expected Xd=None when X is a Demos container")
        X, Xd = demos.X, demos.Xd
        attractor = demos.target if attractor is None else attractor
    if Xd is None:
        raise InputError("Expected Xd (velocities; [v; a] for order 2) with X, or a Demos "
                         "container")
    if attractor is None:
        X, Xd, _ = check_samples(X, Xd)
        attractor = origin_attractor(X, stacklevel=3)  # SEDS.fit's caller
    X, Xd, attractor = check_samples(X, Xd, attractor)
    return X, Xd, attractor, demos
