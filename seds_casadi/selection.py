"""Multi-start and model selection on top of :func:`seds_casadi.solve.solve`.

- Multi-start: ``n_starts`` EM seeds, each made feasible by Algorithm 1 and solved with
  the one built NLP (:class:`seds_casadi.problem.SEDSProblem` is reused, so the symbolic
  build is paid once per ``K``); the best objective among feasible, certified results wins.
- Model selection: for SEDS-Likelihood, BIC (eq. 22) of the solved SEDS models over a ``K``
  range; for MSE and direction, whose objectives are not likelihoods, ``K`` comes from the
  BIC of the unconstrained EM fit.
- Lyapunov metric (:class:`MetricPlan`): the paper's ``P = I``; a given ``P``; or a learned
  one, where every EM seed is solved twice, from the data's metric
  (:func:`seds_casadi.metric.metric_from_data`) and from ``P = I``, with ``P`` either learned
  jointly with the model or held at its start (two-stage).
"""

from __future__ import annotations

import functools
import os
import shutil
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._checks import as_array, check_positive_int
from ._io import quiet
from .exceptions import InputError, SolverError, SolverWarning
from .init import (
    DEFAULT_REG_COVAR,
    check_initial_guess,
    fit_em,
    from_model,
    project,
    select_k_bic,
    stabilize,
)
from .model import GMM, parameter_count
from .parametrize import Scaling
from .problem import DEFAULT_DELTA, build_problem, resolve_density_weight
from .solve import DEFAULT_MARGIN, SolveResult, solve
from .stability import (
    LYAPUNOV_CHOICES,
    check_metric,
    condition_number,
    fraction_away,
    normalize_metric,
    start_headroom,
)
from .verify import is_certified

START_FAILURES = (InputError, SolverError, RuntimeError, np.linalg.LinAlgError, FloatingPointError)
"""What a start may raise once the user's input has been checked: an infeasible initial guess
(the project's own), a numerical failure, a solver plugin's exception.  The start is recorded
with its reason and skipped."""


class StartsFailed(SolverError):
    """Every start at one ``K`` failed (each reason is in the message and the start records)."""


LYAPUNOV_SOLVES = ("joint", "two-stage")
"""How a learned ``P`` is solved for: jointly with the model (bilinear minors, degree ``2j``),
or fixed at its start, which makes condition (b) linear in ``A_k`` (as LPV-DS does)."""


@dataclass(frozen=True)
class MetricPlan:
    """How the Lyapunov metric enters a fit.

    Attributes
    ----------
    choice : {"identity", "learned", "given"}
    mode : {"identity", "fixed", "joint"}
        The NLP's metric (:func:`seds_casadi.problem.build_problem`).
    starts : tuple of (str, ndarray or None)
        Per EM seed, the start metrics: ``("identity", None)`` (Algorithm 1, ``P = I``),
        ``("data", P)`` or ``("given", P)`` (the projection of :func:`seds_casadi.init.project`).
    data_metric : ndarray or None
        The data's metric when learned.
    """

    choice: str
    mode: str
    starts: tuple
    data_metric: np.ndarray | None = None

    def to_dict(self, X=None, Xd=None, attractor=None) -> dict:
        out = {"choice": self.choice, "mode": self.mode, "starts": [s[0] for s in self.starts],
               "data_metric": None if self.data_metric is None else self.data_metric.tolist()}
        if self.data_metric is not None and X is not None:
            E = np.asarray(X) - attractor
            out["data_metric_condition"] = condition_number(self.data_metric)
            out["fraction_away_identity"] = fraction_away(E, np.asarray(Xd))
            out["fraction_away_data_metric"] = fraction_away(E, np.asarray(Xd), self.data_metric)
        return out


def plan_metric(lyapunov, lyapunov_solve: str, X, Xd, attractor, seed: int = 0) -> MetricPlan:
    """The :class:`MetricPlan` for ``lyapunov`` = ``"identity"``, ``"learned"`` or a matrix."""
    if lyapunov_solve not in LYAPUNOV_SOLVES:
        raise InputError(f"Expected lyapunov_solve in {LYAPUNOV_SOLVES}, got {lyapunov_solve!r}")
    if isinstance(lyapunov, str):
        if lyapunov not in LYAPUNOV_CHOICES:
            raise InputError(f"Expected lyapunov in {LYAPUNOV_CHOICES} or a (d, d) matrix, got "
                             f"{lyapunov!r}")
        if lyapunov == "identity":
            return MetricPlan("identity", "identity", (("identity", None),))
        from .metric import metric_from_data

        P = metric_from_data(X, Xd, attractor, seed=seed)
        mode = "joint" if lyapunov_solve == "joint" else "fixed"
        return MetricPlan("learned", mode, (("data", P), ("identity", None)), P)
    d = np.asarray(X).shape[1]
    P = normalize_metric(check_metric(lyapunov, d, "lyapunov"))
    return MetricPlan("given", "fixed", (("given", P),))


def initial_guess(em: GMM, X, Xd, attractor, margin: float, metric: np.ndarray | None,
                  headroom: float, method: str = "regression") -> GMM:
    """The start of one solve (:data:`~seds_casadi.init.INITIAL_GUESSES`); every method leaves the solver's
    minors at least twice its floor by ``headroom`` (1/time)."""
    if metric is None and check_initial_guess(method) == "algorithm1":
        return stabilize(em, attractor, margin=margin, headroom=headroom)
    return project(em, X, Xd, attractor, margin=margin, metric=metric, headroom=headroom)


@dataclass
class StartRecord:
    """One start of a multi-start run, for solve.json."""

    n_components: int
    seed: int
    status: str
    objective_value: float
    initial_objective_value: float
    iterations: int
    solve_s: float
    certified: bool
    metric_start: str = "identity"
    failure: str | None = None

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class FitOutcome:
    """The chosen solve and everything that led to it.

    Attributes
    ----------
    result : SolveResult
        The best start at the chosen ``K``.
    certified : bool
        Theorem 1 certificate of ``result.model`` (:func:`seds_casadi.verify.is_certified`).
    starts : list of StartRecord
    bic : dict[int, float] or None
        BIC curve over ``K`` (SEDS BIC for likelihood, EM BIC otherwise).
    bic_source : str or None
        ``"seds-likelihood"`` or ``"em"``.
    build_s : dict[int, float]
        Symbolic build time per ``K``.
    """

    result: SolveResult
    certified: bool
    starts: list = field(default_factory=list)
    bic: dict | None = None
    bic_source: str | None = None
    build_s: dict = field(default_factory=dict)
    wall_s: float = 0.0
    metric_plan: dict | None = None
    failed_k: dict = field(default_factory=dict)

    @property
    def n_components(self) -> int:
        return self.result.model.n_components

    @property
    def k_at_range_edge(self) -> bool:
        return bool(self.bic) and self.n_components == max(self.bic) and len(self.bic) > 1

    def to_dict(self) -> dict:
        return {
            "n_components": self.n_components,
            "certified": self.certified,
            "starts": [s.to_dict() for s in self.starts],
            "bic": None if self.bic is None else {str(k): v for k, v in self.bic.items()},
            "bic_source": self.bic_source,
            "k_at_range_edge": self.k_at_range_edge,
            "build_s": {str(k): v for k, v in self.build_s.items()},
            "wall_s": self.wall_s,
            "lyapunov": self.metric_plan,
            "failed_k": {str(k): v for k, v in self.failed_k.items()},
            "bic_note": self.bic_note,
        }

    @property
    def bic_note(self) -> str | None:
        """Says so when BIC chose among fewer ``K`` than asked (some failed)."""
        if not self.failed_k:
            return None
        return (f"BIC chose among {len(self.bic or {})} of {len(self.bic or {}) + len(self.failed_k)} "
                f"K values; K = {', '.join(map(str, sorted(self.failed_k)))} failed (see failed_k)")


@dataclass(frozen=True)
class StartTask:
    """Everything one start needs; picklable, so a worker process can run it."""

    X: np.ndarray
    Xd: np.ndarray
    attractor: np.ndarray
    n_components: int
    objective: str
    margin: float
    encoding: str
    solver: str
    solver_options: dict | None
    reg_covar: float
    mode: str
    seed: int
    label: str
    metric: np.ndarray | None
    out: Path
    log: object = None
    initial_guess: str = "regression"
    density_weight: float | None = None


@functools.lru_cache(maxsize=4)
def _problem_for(K: int, d: int, T: int, objective: str, margin: float, encoding: str, mode: str,
                 density_weight: float | None = None):
    """One built NLP per structure and process: serial starts and a worker's tasks share it."""
    return build_problem(K, d, T, objective=objective, margin=margin, encoding=encoding,
                         metric=mode, density_weight=density_weight)


def run_start(task: StartTask) -> tuple[SolveResult | None, str | None]:
    """EM seed -> initial guess -> solve; ``(result, None)`` or ``(None, reason)`` on a failure of
    the project's own guess or numerics (:data:`START_FAILURES`)."""
    X, Xd, d = task.X, task.Xd, task.X.shape[1]
    problem = _problem_for(task.n_components, d, X.shape[0], task.objective, task.margin,
                           task.encoding, task.mode, task.density_weight)
    try:
        em = fit_em(X, Xd, task.n_components, attractor=task.attractor, random_state=task.seed,
                    reg_covar=task.reg_covar)
        rate = Scaling.from_data(X, Xd, task.attractor).rate
        headroom = start_headroom(DEFAULT_DELTA, d, task.metric) / rate
        initial = initial_guess(em, X, Xd, task.attractor, task.margin, task.metric, headroom,
                                task.initial_guess)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SolverWarning)  # the status is in the record
            result = solve(X, Xd, task.attractor, initial, objective=task.objective,
                           margin=task.margin, encoding=task.encoding, solver=task.solver,
                           solver_options=task.solver_options, out_dir=task.out, problem=problem,
                           seed=task.seed, metric=task.mode, log=task.log)
    except START_FAILURES as exc:
        return None, f"{type(exc).__name__}: {exc}"
    return result, None


def run_tasks(function, tasks: list, n_jobs: int, bar: bool = False, what: str = "tasks") -> list:
    """``[function(t) for t in tasks]``, in ``n_jobs`` worker processes when ``n_jobs > 1``.

    Nesting policy: worker processes x threads never exceed the cores.  Workers run with one
    BLAS thread each (joblib's ``inner_max_num_threads``), ``n_jobs`` is capped at the number
    of cores, and a worker runs whatever it was given serially.  ``bar`` shows a progress bar
    (tqdm) on an interactive stderr when there is more than one task.
    """
    import sys

    from tqdm import tqdm

    n_jobs = min(check_positive_int("n_jobs", n_jobs), os.cpu_count() or 1, max(len(tasks), 1))
    show = bar and len(tasks) > 1 and sys.stderr.isatty()
    with tqdm(total=len(tasks), desc=what, disable=not show, file=sys.stderr, leave=False) as progress_bar:
        if n_jobs == 1:
            out = []
            for t in tasks:
                out.append(function(t))
                progress_bar.update()
            return out
        from joblib import Parallel, delayed, parallel_config

        with parallel_config(backend="loky", inner_max_num_threads=1):
            out = []
            for item in Parallel(n_jobs=n_jobs, return_as="generator")(delayed(function)(t)
                                                                       for t in tasks):
                out.append(item)
                progress_bar.update()
            return out


def multistart(X, Xd, attractor, n_components: int, *, objective: str = "likelihood",
               n_starts: int = 1, seed: int = 0, margin: float = DEFAULT_MARGIN,
               encoding: str = "auto", solver: str = "ipopt", solver_options: dict | None = None,
               reg_covar: float = DEFAULT_REG_COVAR, log=quiet,
               log_dir: Path | None = None, plan: MetricPlan | None = None,
               density_weight: float | None = None,
               n_jobs: int = 1, initial_guess: str = "regression") -> FitOutcome:
    """Solve from ``n_starts`` EM seeds (``seed``, ``seed + 1``, ...) and keep the best.

    Every seed is solved once per start metric of ``plan`` (default: ``P = I`` only); the
    best certified objective wins.  A start that fails is recorded with its reason and skipped.

    Parameters
    ----------
    X, Xd : ndarray, shape (n_samples, n_dims)
    attractor : ndarray, shape (n_dims,)
    log_dir : Path, optional
        Where the best start's solver log is copied (as the solver named it).
    plan : MetricPlan, optional
    n_jobs : int
        Worker processes for the starts (:func:`run_tasks`); results equal the serial ones.
    initial_guess : {"regression", "algorithm1"}
        How each EM fit becomes a feasible start (:data:`~seds_casadi.init.INITIAL_GUESSES`).
    density_weight : float, optional
        MSE only: the density term's weight (:func:`~seds_casadi.problem.resolve_density_weight`).

    Returns
    -------
    FitOutcome
    """
    n_starts = check_positive_int("n_starts", n_starts)
    check_initial_guess(initial_guess)  # here, not in a start, where it would read as a failed start
    plan = plan or MetricPlan("identity", "identity", (("identity", None),))
    t0 = time.perf_counter()
    X, Xd = np.asarray(X, float), np.asarray(Xd, float)
    attractor = np.asarray(attractor, float)
    t_build = time.perf_counter()
    problem = _problem_for(n_components, X.shape[1], X.shape[0], objective, margin, encoding,
                           plan.mode, density_weight)
    build_s = time.perf_counter() - t_build  # ~0 when this process built it before
    problem.solver(solver, solver_options)  # the user's options fail here, before any start
    with tempfile.TemporaryDirectory(prefix="seds-starts-") as tmp:
        tasks = []
        for s in range(n_starts):
            for label, P in plan.starts:
                out = Path(tmp) / f"start{s}-{label}"
                out.mkdir()
                tasks.append(StartTask(X, Xd, attractor, n_components, objective, margin, encoding,
                                       solver, solver_options, reg_covar, plan.mode, seed + s,
                                       label, P, out, None if log is quiet else log,
                                       initial_guess, density_weight))
        outputs = run_tasks(run_start, tasks, n_jobs, bar=log is not quiet,
                            what=f"K={n_components} starts")
        best, starts = None, []
        for task, (result, reason) in zip(tasks, outputs, strict=True):
            where = "" if len(plan.starts) == 1 else f", P start {task.label}"
            head = f"K={n_components} start {task.seed - seed + 1}/{n_starts} (seed {task.seed}{where})"
            if result is None:
                starts.append(StartRecord(n_components, task.seed, "failed", float("nan"),
                                          float("nan"), 0, float("nan"), False, task.label, reason))
                log(f"{head} failed and is skipped: {reason}")
                continue
            certified = is_certified(result.model, margin)
            starts.append(StartRecord(n_components, task.seed, result.status,
                                      float(result.objective_value),
                                      float(result.initial_objective_value), int(result.iterations),
                                      float(result.timings.get("solve_s", np.nan)), certified,
                                      task.label))
            log(f"{head}: {result.status}, objective {result.objective_value:.6g} after "
                f"{result.iterations} iterations" + ("" if certified else ", NOT certified"))
            key = (certified, -result.objective_value)
            if best is None or key > best[0]:
                best = (key, result, certified, task.out)
        if best is None:
            raise StartsFailed(f"every start at K={n_components} failed: "
                               + "; ".join(sorted({st.failure for st in starts})))
        _, result, certified, out = best
        if result.status != "optimal":
            warnings.warn(f"K={n_components}: the best start ended with status {result.status!r} "
                          f"({result.raw_status}); its best feasible iterate is returned",
                          SolverWarning, stacklevel=2)
        if log_dir is not None:
            _copy_logs(out, log_dir, result)
    return FitOutcome(result, certified, starts, build_s={n_components: build_s},
                      wall_s=time.perf_counter() - t0, metric_plan=plan.to_dict(X, Xd, attractor))


@dataclass(frozen=True)
class _SweepTask:
    X: np.ndarray
    Xd: np.ndarray
    attractor: np.ndarray
    n_components: int
    log_dir: Path
    options: dict
    position: str


def _sweep_one(task: _SweepTask) -> tuple[FitOutcome | None, str | None]:
    """One ``K`` of a sweep: its multi-start, serially; a ``K`` whose every start fails is
    reported, not raised, so that the sweep goes on."""
    task.options["log"](f"K sweep: K={task.n_components} ({task.position})")
    try:
        return multistart(task.X, task.Xd, task.attractor, task.n_components,
                          log_dir=task.log_dir, **task.options), None
    except StartsFailed as exc:
        return None, str(exc)


def _copy_logs(src: Path, dst: Path, result: SolveResult) -> None:
    """Copy a start's solver log(s) into ``dst`` and point ``result.log_path`` there."""
    dst.mkdir(parents=True, exist_ok=True)
    for path in src.iterdir():
        if path.suffix == ".log":
            shutil.copy(path, dst / path.name)
    if result.log_path is not None:
        result.log_path = str(dst / Path(result.log_path).name)


def seds_bic(result: SolveResult, X, Xd) -> float:
    """BIC (eq. 22) of a SEDS-Likelihood model: ``T J + (n_p / 2) log T``, ``n_p`` as in docs/design.md."""
    T = np.asarray(X).shape[0]
    J = -float(np.mean(result.model.log_likelihood(X, Xd)))
    n_p = parameter_count(result.model.n_components, result.model.n_dims, "likelihood")
    return T * J + 0.5 * n_p * np.log(T)


def fit_seds(X, Xd, attractor, *, n_components: int | None = None, k_range=None,
             objective: str = "likelihood", n_starts: int = 1, seed: int = 0,
             margin: float = DEFAULT_MARGIN, encoding: str = "auto", solver: str = "ipopt",
             solver_options: dict | None = None, reg_covar: float = DEFAULT_REG_COVAR,
             log=quiet, log_dir: Path | None = None, lyapunov="identity",
             lyapunov_solve: str = "joint", n_jobs: int = 1,
             init_model: GMM | None = None, initial_guess: str = "regression",
             density_weight: float | None = None) -> FitOutcome:
    """SEDS at a fixed ``K`` (``n_components``) or with ``K`` chosen over ``k_range``.

    Parameters
    ----------
    k_range : tuple (k_min, k_max), optional
        Inclusive.  Exactly one of ``n_components`` and ``k_range`` is given.
    lyapunov : {"identity", "learned"} or array_like, shape (n_dims, n_dims)
        The Lyapunov metric ``P`` (:func:`plan_metric`).
    lyapunov_solve : {"joint", "two-stage"}
        For ``"learned"``: ``P`` learned with the model, or fixed from the data first.
    n_jobs : int
        Worker processes (:func:`run_tasks`): over ``K`` in a likelihood sweep (each ``K``'s
        starts then run serially in its worker), otherwise over the starts.
    init_model : GMM, optional
        Warm start (:func:`warm_start_fit`): one solve from this model, at its ``K``;
        ``n_components``, ``k_range``, ``n_starts`` and ``seed`` are then not used.
    initial_guess : {"regression", "algorithm1"}
        How each EM fit becomes a feasible start (:data:`~seds_casadi.init.INITIAL_GUESSES`).
    density_weight : float, optional
        MSE only: the density term's weight (None: the default,
        :data:`~seds_casadi.problem.DEFAULT_DENSITY_WEIGHT`; 0: eq. 21 alone).

    Returns
    -------
    FitOutcome
    """
    resolve_density_weight(objective, density_weight)  # cheap checks first
    if init_model is not None:
        return warm_start_fit(X, Xd, attractor, init_model, objective=objective, margin=margin,
                              encoding=encoding, solver=solver, solver_options=solver_options,
                              log=log, log_dir=log_dir, lyapunov=lyapunov,
                              lyapunov_solve=lyapunov_solve, density_weight=density_weight)
    n_jobs = check_positive_int("n_jobs", n_jobs)
    check_initial_guess(initial_guess)  # cheap checks first
    if (n_components is None) == (k_range is None):
        raise InputError("Expected exactly one of n_components and k_range")
    X = as_array("X", X, 2, "(n_samples, n_dims)")
    n_samples, d = X.shape
    if n_components is not None:  # cheap checks first: before EM and any symbolic build
        n_components = check_positive_int("n_components", n_components)
        if n_components > n_samples:
            raise InputError(f"Expected n_components <= n_samples ({n_samples}), got {n_components}")
        n_p = parameter_count(n_components, d, objective)
        if n_p > n_samples * 2 * d:
            warnings.warn(f"{n_p} free parameters for {n_samples * 2 * d} data values (K = "
                          f"{n_components}): the fit is underdetermined", UserWarning, stacklevel=2)
    t0 = time.perf_counter()
    plan = plan_metric(lyapunov, lyapunov_solve, X, Xd, attractor, seed)
    if plan.data_metric is not None:
        info = plan.to_dict(X, Xd, attractor)
        log(f"Lyapunov metric from the data: cond {info['data_metric_condition']:.3g}, "
            f"{100 * info['fraction_away_data_metric']:.1f}% of samples move away in it "
            f"({100 * info['fraction_away_identity']:.1f}% with P = I)")
    common = dict(objective=objective, n_starts=n_starts, seed=seed, margin=margin,
                  encoding=encoding, solver=solver, solver_options=solver_options,
                  reg_covar=reg_covar, log=log, plan=plan, initial_guess=initial_guess,
                  density_weight=density_weight)
    if n_components is not None:
        outcome = multistart(X, Xd, attractor, n_components, log_dir=log_dir, n_jobs=n_jobs,
                             **common)
        outcome.wall_s = time.perf_counter() - t0
        return outcome
    k_min, k_max = (check_positive_int("k_range[0]", k_range[0]),
                    check_positive_int("k_range[1]", k_range[1]))
    if k_min > k_max:
        raise InputError(f"Expected k_range with k_min <= k_max, got {tuple(k_range)}")
    ks = [k for k in range(k_min, k_max + 1) if k <= len(X)]
    if not ks:
        raise InputError(f"No K in {k_min}..{k_max} fits {len(X)} samples")
    if objective != "likelihood":
        best_k, curve, _ = select_k_bic(X, Xd, ks, attractor=attractor, random_state=seed,
                                        reg_covar=reg_covar)
        log(f"K={best_k} from the BIC of the EM fit over {k_min}..{k_max} ({objective} objective)")
        outcome = multistart(X, Xd, attractor, best_k, log_dir=log_dir, n_jobs=n_jobs, **common)
        outcome.bic, outcome.bic_source = curve, "em"
        outcome.wall_s = time.perf_counter() - t0
        return outcome
    outcomes, curve, failed = {}, {}, {}
    with tempfile.TemporaryDirectory(prefix="seds-ksweep-") as tmp:
        tasks = [_SweepTask(X, Xd, attractor, k, Path(tmp) / f"K{k}", common, f"{i + 1}/{len(ks)}")
                 for i, k in enumerate(ks)]
        if n_jobs > 1:
            log(f"K sweep over {ks[0]}..{ks[-1]} in up to {n_jobs} worker processes")
        outputs = run_tasks(_sweep_one, tasks, n_jobs, bar=log is not quiet, what="K sweep")
        for task, (outcome, reason) in zip(tasks, outputs, strict=True):
            k = task.n_components
            if outcome is None:
                failed[k] = reason
                log(f"K={k} skipped: {reason}")
                continue
            outcomes[k] = outcome
            curve[k] = seds_bic(outcome.result, X, Xd) if outcome.certified else np.inf
        if not curve:
            raise StartsFailed(f"every K in {k_min}..{k_max} failed: " + "; ".join(failed.values()))
        ks = sorted(curve)
        best_k = min(curve, key=curve.get)
        if not np.isfinite(curve[best_k]):
            best_k = min(ks, key=lambda k: outcomes[k].result.objective_value)
        log(f"BIC chose K={best_k}" + (" (top of the range: a larger K may fit better)"
                                       if best_k == ks[-1] and len(ks) > 1 else ""))
        chosen = outcomes[best_k]
        if log_dir is not None:
            _copy_logs(Path(tmp) / f"K{best_k}", log_dir, chosen.result)
    chosen.bic = {k: (v if np.isfinite(v) else None) for k, v in curve.items()}
    chosen.bic_source = "seds-likelihood"
    chosen.failed_k = failed
    if failed:
        log(chosen.bic_note)
    chosen.starts = [s for k in ks for s in outcomes[k].starts]
    chosen.build_s = {k: outcomes[k].build_s[k] for k in ks}
    chosen.wall_s = time.perf_counter() - t0
    return chosen


def warm_start_fit(X, Xd, attractor, init_model: GMM, *, objective: str = "likelihood",
                   margin: float = DEFAULT_MARGIN, encoding: str = "auto", solver: str = "ipopt",
                   solver_options: dict | None = None, log=quiet, log_dir: Path | None = None,
                   lyapunov="identity", lyapunov_solve: str = "joint",
                   density_weight: float | None = None) -> FitOutcome:
    """Retrain from a previous model on all the demos given (old and new): one solve at its ``K``.

    The model is only the starting point (a model file holds no data).  It must be a feasible
    start for this problem's margin and metric: :func:`seds_casadi.init.from_model` checks it
    and projects the components that are not, and its note (what was done) goes into
    ``result.info["warm_start"]`` (solve.json) and the log.

    Parameters
    ----------
    X, Xd : array_like, shape (n_samples, n_dims)
    attractor : array_like, shape (n_dims,)
    init_model : GMM
        Its ``n_dims`` and attractor must be the data's.

    Returns
    -------
    FitOutcome
    """
    t0 = time.perf_counter()
    X = as_array("X", X, 2, "(n_samples, n_dims)")
    Xd, attractor = np.asarray(Xd, float), np.asarray(attractor, float)
    if not isinstance(init_model, GMM) or init_model.n_dims != X.shape[1]:
        raise InputError(f"Expected init_model as a GMM with n_dims={X.shape[1]} like the data, "
                         f"got {init_model!r:.80}")
    K, d = init_model.n_components, X.shape[1]
    if K > X.shape[0]:
        raise InputError(f"Expected the initial model's K = {K} at most the {X.shape[0]} samples")
    plan = plan_metric(lyapunov, lyapunov_solve, X, Xd, attractor)
    P = None
    if plan.mode != "identity":
        P = init_model.lyapunov if init_model.lyapunov is not None else plan.starts[0][1]
        P = np.eye(d) if P is None else P
    headroom = start_headroom(DEFAULT_DELTA, d, P) / Scaling.from_data(X, Xd, attractor).rate
    initial, note = from_model(init_model, attractor, margin, headroom, P)
    log(f"warm start from the previous model (K={K}): {note['message']}")
    t_build = time.perf_counter()
    problem = _problem_for(K, d, X.shape[0], objective, margin, encoding, plan.mode,
                           density_weight)
    build_s = time.perf_counter() - t_build
    with tempfile.TemporaryDirectory(prefix="seds-warm-") as tmp:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SolverWarning)  # the status is in the record
            result = solve(X, Xd, attractor, initial, objective=objective, margin=margin,
                           encoding=encoding, solver=solver, solver_options=solver_options,
                           out_dir=Path(tmp), problem=problem, metric=plan.mode,
                           log=None if log is quiet else log)
        if log_dir is not None:
            _copy_logs(Path(tmp), log_dir, result)
    result.info["warm_start"] = note
    certified = is_certified(result.model, margin)
    record = StartRecord(K, None, result.status, float(result.objective_value),
                         float(result.initial_objective_value), int(result.iterations),
                         float(result.timings.get("solve_s", np.nan)), certified, "model")
    log(f"K={K} warm start: {result.status}, objective {result.objective_value:.6g} after "
        f"{result.iterations} iterations" + ("" if certified else ", NOT certified"))
    if result.status != "optimal":
        warnings.warn(f"K={K} warm start ended with status {result.status!r} "
                      f"({result.raw_status}); its best feasible iterate is returned",
                      SolverWarning, stacklevel=2)
    return FitOutcome(result, certified, [record], build_s={K: build_s},
                      wall_s=time.perf_counter() - t0, metric_plan=plan.to_dict(X, Xd, attractor))
