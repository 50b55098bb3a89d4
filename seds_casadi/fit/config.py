"""What a SEDS fit is asked to do, held and validated once: :class:`FitConfig`.

The estimator (:class:`~seds_casadi.fit.estimator.SEDS`), the problem file
(:mod:`seds_casadi.io.problem_file`) and the command line all build one ``FitConfig`` and pass
it down; its options are declared in :data:`CONSTRAINTS` (as scikit-learn's
``_parameter_constraints``) and checked by :func:`seds_casadi.core.params.check`.

>>> FitConfig(n_components=3, objective="mse").objective
'mse'
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..core.exceptions import InputError
from ..core.params import (
    Integer,
    IntegerRange,
    Nothing,
    Options,
    PositiveVector,
    Real,
    SquareMatrix,
    Table,
    check,
)
from ..model.encodings import ENCODING_CHOICES
from ..model.gmm import ORDER_RULE
from ..nlp.layout import OBJECTIVES
from ..nlp.settings import DEFAULT_MARGIN, RATE_BOUND, SOLVERS, check_density_weight, data_rate
from ..verification.stiffness import euler_rate_limit
from .initial import DEFAULT_REG_COVAR, INITIAL_GUESSES

SEED_MAX = 2**32 - 1
"""numpy's and scikit-learn's ``random_state`` range: start ``s`` uses seed ``seed + s``."""
LYAPUNOV_CHOICES = ("identity", "learned", "auto")
"""The metric ``P`` of ``V``: the paper's ``I``, learned from the data with the model, or
``"auto"``: chosen between the two by validation (the identity when ``select = "bic"``); or a
given matrix."""
ROLLOUT = "rollout"
"""The objective that refines a fit by its rollouts (:mod:`seds_casadi.fit.rollout_fit`; at
order 2 :mod:`seds_casadi.fit.state_rollout`), from the optimum of :func:`rollout_start` with
the same ``K`` and metric."""
ROLLOUT_START = "likelihood"
ROLLOUT_START_ORDER_2 = "mse"
"""At order 2 the refinement starts from the SEDS-MSE candidates' best
(:func:`~seds_casadi.fit.state_candidates.fit_state_demos`): the likelihood's fits crawl there."""
FIT_OBJECTIVES = (*OBJECTIVES, ROLLOUT)
"""What ``objective`` accepts: the NLP objectives and the rollout refinement."""
SELECTIONS = ("bic", "validation")
"""How ``K`` (and with ``lyapunov = "auto"`` the metric) is chosen over ``k_range``: BIC
(eq. 22), or rollouts on demos left out of the fit (:mod:`seds_casadi.fit.validation`)."""
LYAPUNOV_SOLVES = ("joint", "two-stage")
"""How a learned ``P`` is solved for: jointly with the model (bilinear minors, degree ``2j``),
or fixed at its start, which makes condition (b) linear in ``A_k`` (as LPV-DS does)."""

RECOMMENDED = {"n_components": 6, "select": "validation", "objective": ROLLOUT, "lyapunov": "auto"}
"""What ``SEDS()`` with no arguments and a problem file that names only its data get at order 1
from two or more demos: ``K = 6``, the metric ``P`` (the identity or learned) chosen by the
rollouts on demos left out of the fit, and that SEDS-Likelihood fit refined by its rollouts:
the configuration whose held-out rollouts were best on LASA (docs/benchmarks.md, the held-out
table; ``K`` chosen the same way among 4, 6 and 8 scored better velocities but one shape's
rollouts went astray). :class:`FitConfig`'s own defaults are the paper's (SEDS-Likelihood,
``P = I``)."""
RECOMMENDED_ONE_DEMO = {"n_components": 6, "objective": ROLLOUT, "lyapunov": "learned"}
"""The same from one demo, which leaves none out: the held-out table's best fixed configuration."""
RECOMMENDED_POOLED = {"n_components": 6, "objective": "likelihood", "lyapunov": "learned"}
"""The same from pooled arrays (no demos to roll out): SEDS-Likelihood, ``K = 6``, learned ``P``."""
RECOMMENDED_ORDER_2 = {"n_components": 6, "objective": "mse", "lyapunov": "identity"}
"""The same at order 2, from the random loop tasks (docs/benchmarks.md, the loop table):
SEDS-MSE with P = I in the per-block scaled state, over :data:`VELOCITY_SCALES`, the candidate
whose rollouts reproduce the demos best (timing included) kept: 27 of 33 dev tasks, 28 of 40
held-out; SEDS-Likelihood keeps ``xdot = v`` nearly exact, and with a learned P made the loops
but reached the target late (2 of the 7 tasks it finished, at about ten times the fit time).
``objective = "rollout"`` refines the chosen candidate by its state rollouts
(:mod:`seds_casadi.fit.state_rollout`) at about twice the fit time."""
BIC_K_RANGE = (1, 10)
"""The range of ``K`` that a BIC choice (``n_components = "bic"``) without a range sweeps."""
VALIDATION_K_RANGE = (4, 8)
"""The range of ``K`` that a choice by validation without a range tries (4, 6 and 8)."""
VELOCITY_SCALES = (8.0, 4.0, 16.0, 2.0, 1.0)
"""Order 2: the velocity block's scalar over the RMS speed, one candidate fit each, the one
whose rollouts reproduce the demos best kept (:func:`~seds_casadi.fit.second_order.fit_state_demos`;
the ratio sets the stiffness condition (b) leaves, :class:`~seds_casadi.fit.second_order.BlockScaling`).
The first is the one used where a single fit is made (a warm start, the validation folds).
Loops need a stiff scaling (4-16); a plain spring-like approach needs about 1 (a damped
oscillator: DTW per point 0.075 with 4-16 against 0.012 with 1), hence both."""


def rollout_start(order: int) -> str:
    """The objective whose optimum the rollout refinement starts from at motion ``order``."""
    return ROLLOUT_START_ORDER_2 if order == 2 else ROLLOUT_START


def recommended(order: int, n_demos: int | None = None) -> dict:
    """The recommended configuration at motion ``order``.

    Parameters
    ----------
    order : {1, 2}
    n_demos : int, optional
        The demos the fit gets: 0 for pooled arrays, None for two or more.

    Returns
    -------
    dict
        ``objective``, ``lyapunov`` and either ``n_components`` or ``k_range`` and ``select``.

    >>> recommended(1, n_demos=0)["objective"]
    'likelihood'
    """
    if order == 2:
        return dict(RECOMMENDED_ORDER_2)
    if n_demos == 0:
        return dict(RECOMMENDED_POOLED)
    return dict(RECOMMENDED_ONE_DEMO if n_demos == 1 else RECOMMENDED)


def fill_recommended(order: int, n_demos: int | None, *, n_components=None, k_range=None,
                     select=None, objective=None, lyapunov=None) -> dict:
    """The options left None, filled from :func:`recommended`; what was given is kept.

    Without ``n_components`` and ``k_range`` both, ``K`` is the recommendation's (fixed, or
    chosen over its range as it selects).  A ``select`` left None is the recommendation's
    only where there is something to choose by it and the range is not the user's: a given
    ``k_range`` keeps the paper's BIC.  A ``lyapunov`` left None is the recommendation's; if
    that is ``"auto"`` but nothing is selected by validation, the one-demo recommendation's.

    Parameters
    ----------
    order : {1, 2}
    n_demos : int, optional
        As :func:`recommended`.
    n_components, k_range, select, objective, lyapunov
        As :class:`FitConfig`; None: not given.

    Returns
    -------
    dict
        The five options, none of them None except one of ``n_components`` and ``k_range``.

    >>> fill_recommended(1, None, n_components=6)["select"]
    'validation'
    >>> fill_recommended(1, None, k_range=(1, 10))["select"]
    'bic'
    """
    rec = recommended(order, n_demos)
    user_range, k_given = k_range is not None, n_components is not None or k_range is not None
    if not k_given:
        n_components, k_range = rec.get("n_components"), rec.get("k_range")
    if select is None:
        open_metric = lyapunov is None or (isinstance(lyapunov, str) and lyapunov == "auto")
        chooses = not user_range and (not k_given or open_metric)
        select = rec.get("select", "bic") if chooses else "bic"
    if lyapunov is None:
        lyapunov = rec["lyapunov"]
        if lyapunov == "auto" and select != "validation":
            lyapunov = RECOMMENDED_ONE_DEMO["lyapunov"]
    return {"n_components": n_components, "k_range": k_range, "select": select,
            "objective": rec["objective"] if objective is None else objective,
            "lyapunov": lyapunov}

CONSTRAINTS = {
    "n_components": (Integer(1), Nothing()),
    "k_range": (IntegerRange(1), Nothing()),
    "objective": Options(FIT_OBJECTIVES),
    "n_starts": Integer(1),
    "seed": Integer(0, SEED_MAX),
    "margin": (Real(0), Nothing()),
    "encoding": Options(ENCODING_CHOICES),
    "lyapunov": (Options(LYAPUNOV_CHOICES), SquareMatrix()),
    "lyapunov_solve": Options(LYAPUNOV_SOLVES),
    "solver": Options(SOLVERS),
    "solver_options": (Table(), Nothing()),
    "reg_covar": Real(0),
    "initial_guess": Options(INITIAL_GUESSES),
    "density_weight": (Real(0), Nothing()),
    "n_jobs": Integer(1),
    "order": ORDER_RULE,
    "control_period": (Real(0, strict=True), Nothing()),
    "select": Options(SELECTIONS),
    "rate_bound": Real(0, strict=True),
    "velocity_scales": PositiveVector(),
}
"""Each option of :class:`FitConfig` and what it accepts."""


def seeds_in_range(seed: int, n_starts: int) -> bool:
    """Whether the seeds of the starts (``seed``, ``seed + 1``, ...) are valid EM seeds.

    Parameters
    ----------
    seed, n_starts : int
    """
    return seed + n_starts - 1 <= SEED_MAX


@dataclass(frozen=True)
class FitConfig:
    """The options of one SEDS fit, validated when made.

    Parameters
    ----------
    n_components : int, optional
        A fixed ``K``; or ``None`` with ``k_range`` (``K`` chosen, eq. 22), or with a warm start
        (the initial model's ``K``).
    k_range : tuple (k_min, k_max), optional
        Inclusive range of ``K`` for the choice.
    objective : {"likelihood", "mse", "direction", "rollout"}
        ``"rollout"``: the fit of :func:`rollout_start` (the likelihood at order 1, the
        SEDS-MSE candidates at order 2), then refined by its rollouts on the demos (needs
        demos).
    n_starts : int
        EM seeds ``seed, seed + 1, ...``; the best certified solve is kept.
    seed : int
        The first EM seed.
    margin : float, optional
        ``Vdot <= -margin V`` per component, in 1/time of the data (user units); None:
        ``DEFAULT_MARGIN`` times the data's own rate (:func:`~seds_casadi.nlp.settings.data_rate`),
        resolved by :meth:`with_margin_for` when the data are known.
    encoding : {"auto", "minors", "cholesky"}
        The stability encoding (:mod:`seds_casadi.model.encodings`).
    lyapunov : {"identity", "learned", "auto"} or array_like, shape (n_dims, n_dims)
        The metric ``P`` of ``V``: the paper's identity, learned with the model, chosen by
        validation (:data:`LYAPUNOV_CHOICES`), or given.
    lyapunov_solve : {"joint", "two-stage"}
        For ``"learned"``: ``P`` learned with the model, or fixed from the data first.
    solver : {"ipopt", "ipopt-lbfgs", "sqp"}
    solver_options : dict, optional
        The solver's own options, merged over the defaults.
    reg_covar : float
        EM's covariance floor, relative to the data variance.
    initial_guess : {"regression", "algorithm1"}
        How each EM fit becomes a feasible start (:data:`~seds_casadi.fit.initial.INITIAL_GUESSES`).
    density_weight : float, optional
        MSE only: the density term's weight (None: the default; 0: eq. 21 alone).
    n_jobs : int
        Worker processes for the K sweep or the starts.
    order : {1, 2}
        The motion order; 2 learns on the ``[x; v]`` states (:mod:`seds_casadi.fit.second_order`).
    rate_bound : float
        The components' rates at most this times the data's own rate
        (:data:`~seds_casadi.nlp.settings.RATE_BOUND`).
    select : {"bic", "validation"}
        How ``K`` is chosen over ``k_range`` (:data:`SELECTIONS`); validation needs demos.
    velocity_scales : tuple of float
        Order 2 only: one candidate fit per scale of the velocity block (over the RMS speed),
        the one whose rollouts reproduce the demos best kept (:data:`VELOCITY_SCALES`).
    control_period : float, optional
        The step (time units of the data) a controller integrates the model with: the
        components' rates are kept within what explicit Euler at that step allows
        (:attr:`max_rate`), and the verification checks the field against it.

    Raises
    ------
    InputError
        Naming the option, what it accepts and what it got.
    """

    n_components: int | None = None
    k_range: tuple | None = None
    objective: str = "likelihood"
    n_starts: int = 1
    seed: int = 0
    margin: float | None = None
    encoding: str = "auto"
    lyapunov: object = "identity"
    lyapunov_solve: str = "joint"
    solver: str = "ipopt"
    solver_options: dict | None = None
    reg_covar: float = DEFAULT_REG_COVAR
    initial_guess: str = "regression"
    density_weight: float | None = None
    n_jobs: int = 1
    order: int = 1
    control_period: float | None = None
    select: str = "bic"
    rate_bound: float = RATE_BOUND
    velocity_scales: tuple = VELOCITY_SCALES

    def __post_init__(self):
        for name, rule in CONSTRAINTS.items():
            check(name, getattr(self, name), rule)
        if not seeds_in_range(self.seed, self.n_starts):
            raise InputError(f"Expected seed + n_starts - 1 <= {SEED_MAX} (2**32 - 1; start s uses "
                             f"seed + s), got seed {self.seed} with n_starts {self.n_starts}")
        if self.density_weight is not None:
            check_density_weight(self.objective, self.density_weight)
        if self.k_range is not None:
            object.__setattr__(self, "k_range", (int(self.k_range[0]), int(self.k_range[1])))
        for name in ("margin", "reg_covar"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "velocity_scales", tuple(float(c) for c in self.velocity_scales))

    def with_margin_for(self, X, Xd, attractor) -> FitConfig:
        """This config with a margin in user units: the given one, or ``DEFAULT_MARGIN`` times
        the data's rate (positions ``X``, velocities ``Xd``, shape (n_samples, n_dims))."""
        if self.margin is not None:
            return self
        return self.replace(margin=DEFAULT_MARGIN * data_rate(X, Xd, attractor))

    @property
    def max_rate(self) -> float | None:
        """The components' rate bound (1/time) the control period asks for: explicit Euler at
        step ``h`` is stable for a real rate up to ``2 / h``."""
        return None if self.control_period is None else euler_rate_limit(self.control_period)

    def replace(self, **changes) -> FitConfig:
        """A copy with ``changes`` (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """The options as JSON-ready values (a matrix ``lyapunov`` as nested lists)."""
        out = dataclasses.asdict(self)
        if not isinstance(self.lyapunov, str):
            out["lyapunov"] = [[float(x) for x in row] for row in self.lyapunov]
        return out

