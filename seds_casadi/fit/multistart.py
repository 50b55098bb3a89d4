"""Multi-start at one ``K``: ``n_starts`` EM seeds, each made a feasible start and solved with
the one built NLP (:class:`~seds_casadi.nlp.problem.SEDSProblem` is reused, so the symbolic
build is paid once per ``K``); the best objective among feasible, certified results wins.

With a learned metric every seed is solved once per start metric of the
:class:`~seds_casadi.fit.metric.MetricPlan` (the data's ``P`` and ``P = I``).  The outcome of a
fit, :class:`FitOutcome`, is defined here too.
"""

from __future__ import annotations

import functools
import shutil
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.exceptions import InputError, SolverError, SolverWarning
from ..core.log import quiet
from ..core.status import OPTIMAL, START_FAILED
from ..core.timing import timed
from ..nlp.problem import build_problem
from ..verification.certificate import is_certified
from .config import FitConfig
from .initial import feasible_start, fit_em, start_headroom_for
from .metric import MetricPlan
from .parallel import run_tasks
from .result import SolveResult
from .solve import solve

START_FAILURES = (InputError, SolverError, RuntimeError, np.linalg.LinAlgError, FloatingPointError)
"""What a start may raise once the user's input has been checked: an infeasible initial guess
(the project's own), a numerical failure, a solver plugin's exception.  The start is recorded
with its reason and skipped."""


class StartsFailed(SolverError):
    """Every start at one ``K`` failed (each reason is in the message and the start records)."""


@dataclass
class StartRecord:
    """One start of a multi-start run, for solve.json.

    Parameters
    ----------
    n_components, seed : int
    status : str
        A status of :mod:`seds_casadi.core.status`, or ``"failed"``.
    objective_value, initial_objective_value : float
        User units.
    iterations : int
    solve_s : float
    certified : bool
    metric_start : str
        The start metric's label (``"identity"``, ``"data"``, ``"given"``, ``"model"``).
    failure : str, optional
        Why the start failed.
    """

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

    Parameters
    ----------
    wall_s : float
        The fit's wall time.
    metric_plan : dict, optional
        The :class:`~seds_casadi.fit.metric.MetricPlan` as solve.json has it.
    failed_k : dict[int, str]
        The ``K`` of a sweep whose every start failed, and why.
    validation : dict, optional
        The validation curve when ``K`` and ``P`` were chosen by validation
        (:func:`~seds_casadi.fit.validation.select_by_validation`).

    Attributes
    ----------
    result : SolveResult
        The best start at the chosen ``K``.
    certified : bool
        Theorem 1 certificate of ``result.model``
        (:func:`seds_casadi.verification.certificate.is_certified`).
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
    validation: dict | None = None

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
            "validation": self.validation,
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
    """Everything one start needs; picklable, so a worker process can run it.

    Parameters
    ----------
    X, Xd : ndarray, shape (n_samples, n_dims)
    attractor : ndarray, shape (n_dims,)
    n_components : int
    config : FitConfig
    p_role : str
        How ``P`` enters the NLP.
    seed : int
        The EM seed.
    label : str
        The start metric's label.
    P : ndarray, shape (n_dims, n_dims)
        The start metric.
    out : Path
        The start's log folder.
    log : callable, optional
        Progress lines of the solve.
    """

    X: np.ndarray
    Xd: np.ndarray
    attractor: np.ndarray
    n_components: int
    config: FitConfig
    p_role: str
    seed: int
    label: str
    P: np.ndarray
    out: Path
    log: object = None


@functools.lru_cache(maxsize=4)
def problem_for(K: int, d: int, T: int, objective: str, margin: float, encoding: str, p_role: str,
                density_weight: float | None = None):
    """One built NLP per structure and process: serial starts and a worker's tasks share it."""
    return build_problem(K, d, T, objective=objective, margin=margin, encoding=encoding,
                         p_role=p_role, density_weight=density_weight)


def config_problem(config: FitConfig, K: int, d: int, T: int, p_role: str):
    """:func:`problem_for` the structure a configuration asks for."""
    return problem_for(K, d, T, config.objective, config.margin, config.encoding, p_role,
                       config.density_weight)


def run_start(task: StartTask) -> tuple[SolveResult | None, str | None]:
    """EM seed -> initial guess -> solve; ``(result, None)`` or ``(None, reason)`` on a failure of
    the project's own guess or numerics (:data:`START_FAILURES`)."""
    X, Xd, c = task.X, task.Xd, task.config
    problem = config_problem(c, task.n_components, X.shape[1], X.shape[0], task.p_role)
    try:
        em = fit_em(X, Xd, task.n_components, attractor=task.attractor, random_state=task.seed,
                    reg_covar=c.reg_covar)
        with timed("start"):
            headroom = start_headroom_for(X, Xd, task.attractor, task.P)
            initial = feasible_start(em, X, Xd, task.attractor, c.margin, task.P, headroom,
                                     c.initial_guess)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SolverWarning)  # the status is in the record
            result = solve(X, Xd, task.attractor, initial, objective=c.objective,
                           margin=c.margin, encoding=c.encoding, solver=c.solver,
                           solver_options=c.solver_options, out_dir=task.out, problem=problem,
                           seed=task.seed, p_role=task.p_role, log=task.log, max_rate=c.max_rate,
                           rate_bound=c.rate_bound)
    except START_FAILURES as exc:
        return None, f"{type(exc).__name__}: {exc}"
    return result, None


def multistart(X, Xd, attractor, n_components: int, config: FitConfig, plan: MetricPlan, *,
               log=quiet, log_dir: Path | None = None, n_jobs: int | None = None) -> FitOutcome:
    """Solve from ``config.n_starts`` EM seeds (``seed``, ``seed + 1``, ...) and keep the best.

    Every seed is solved once per start metric of ``plan``; the best certified objective wins.
    A start that fails is recorded with its reason and skipped.

    Parameters
    ----------
    X, Xd : ndarray, shape (n_samples, n_dims)
    attractor : ndarray, shape (n_dims,)
    n_components : int
    config : FitConfig
    plan : MetricPlan
        The NLP's ``P`` and the start metrics (:func:`~seds_casadi.fit.metric.plan_metric`).
    log : callable
        Progress lines.
    log_dir : Path, optional
        Where the best start's solver log is copied (as the solver named it).
    n_jobs : int, optional
        Worker processes for the starts (:func:`~seds_casadi.fit.parallel.run_tasks`; default
        ``config.n_jobs``); results equal the serial ones.

    Returns
    -------
    FitOutcome
    """
    t0 = time.perf_counter()
    X, Xd = np.asarray(X, float), np.asarray(Xd, float)
    attractor = np.asarray(attractor, float)
    t_build = time.perf_counter()
    with timed("build"):
        problem = config_problem(config, n_components, X.shape[1], X.shape[0], plan.p_role)
        build_s = time.perf_counter() - t_build  # ~0 when this process built it before
        problem.solver(config.solver, config.solver_options)  # the user's options fail here, first
    with tempfile.TemporaryDirectory(prefix="seds-starts-") as tmp:
        tasks = _start_tasks(X, Xd, attractor, n_components, config, plan, Path(tmp),
                             None if log is quiet else log)
        outputs = run_tasks(run_start, tasks, config.n_jobs if n_jobs is None else n_jobs,
                            bar=log is not quiet, what=f"K={n_components} starts")
        starts = [_record(task, result, reason, config, len(plan.starts), log)
                  for task, (result, reason) in zip(tasks, outputs, strict=True)]
        best = best_start([(st, result, task.out) for st, task, (result, _) in
                           zip(starts, tasks, outputs, strict=True)])
        if best is None:
            raise StartsFailed(f"every start at K={n_components} failed: "
                               + "; ".join(sorted({st.failure for st in starts})))
        record, result, out = best
        if result.status != OPTIMAL:
            warnings.warn(f"K={n_components}: the best start ended with status {result.status!r} "
                          f"({result.raw_status}); its best feasible iterate is returned",
                          SolverWarning, stacklevel=2)
        if log_dir is not None:
            copy_logs(out, log_dir, result)
    return FitOutcome(result, record.certified, starts, build_s={n_components: build_s},
                      wall_s=time.perf_counter() - t0, metric_plan=plan.to_dict(X, Xd, attractor))


def _start_tasks(X, Xd, attractor, K: int, config: FitConfig, plan: MetricPlan, tmp: Path,
                 log) -> list[StartTask]:
    """One task per EM seed and start metric, each with its own log folder under ``tmp``."""
    tasks = []
    for s in range(config.n_starts):
        for label, P in plan.starts:
            out = tmp / f"start{s}-{label}"
            out.mkdir()
            tasks.append(StartTask(X, Xd, attractor, K, config, plan.p_role, config.seed + s, label,
                                   P, out, log))
    return tasks


def _record(task: StartTask, result, reason, config: FitConfig, n_metrics: int, log) -> StartRecord:
    """The start's :class:`StartRecord` (certified by the verification's own certificate), logged."""
    where = "" if n_metrics == 1 else f", P start {task.label}"
    K = task.n_components
    head = f"K={K} start {task.seed - config.seed + 1}/{config.n_starts} (seed {task.seed}{where})"
    if result is None:
        log(f"{head} failed and is skipped: {reason}")
        return StartRecord(K, task.seed, START_FAILED, float("nan"), float("nan"), 0, float("nan"),
                           False, task.label, reason)
    certified = is_certified(result.model, config.margin)
    log(f"{head}: {result.status}, objective {result.objective_value:.6g} after "
        f"{result.iterations} iterations" + ("" if certified else ", NOT certified"))
    return StartRecord(K, task.seed, result.status, float(result.objective_value),
                       float(result.initial_objective_value), int(result.iterations),
                       float(result.timings.get("solve_s", np.nan)), certified, task.label)


def best_start(candidates: list) -> tuple | None:
    """The best of ``(record, result or None, out)``: certified first, then the lowest objective;
    the first of equals wins.  ``None`` if every start failed."""
    best = None
    for record, result, out in candidates:
        if result is None:
            continue
        key = (record.certified, -result.objective_value)
        if best is None or key > best[0]:
            best = (key, (record, result, out))
    return None if best is None else best[1]


def copy_logs(src: Path, dst: Path, result: SolveResult) -> None:
    """Copy a start's solver log(s) into ``dst`` and point ``result.log_path`` there."""
    dst.mkdir(parents=True, exist_ok=True)
    for path in src.iterdir():
        if path.suffix == ".log":
            shutil.copy(path, dst / path.name)
    if result.log_path is not None:
        result.log_path = str(dst / Path(result.log_path).name)
