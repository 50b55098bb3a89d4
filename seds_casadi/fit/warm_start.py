"""Incremental retraining: one solve from a previous model, on all the demos (old and new)."""

from __future__ import annotations

import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from ..core.exceptions import SolverWarning
from ..core.log import quiet
from ..core.status import OPTIMAL
from ..model.gmm import GMM
from ..verification.certificate import is_certified
from .config import FitConfig
from .initial import from_model, start_headroom_for
from .metric import MetricPlan, plan_metric
from .multistart import FitOutcome, StartRecord, config_problem, copy_logs
from .solve import solve


def warm_start_fit(X, Xd, attractor, init_model: GMM, config: FitConfig, *, log=quiet,
                   log_dir: Path | None = None) -> FitOutcome:
    """Retrain from a previous model on all the demos given (old and new): one solve at its ``K``.

    The model is only the starting point (a model file holds no data).  It must be a feasible
    start for this problem's margin and metric: :func:`seds_casadi.fit.initial.from_model`
    checks it and projects the components that are not, and its note (what was done) goes into
    ``result.info["warm_start"]`` (solve.json) and the log.

    Parameters
    ----------
    X, Xd : ndarray, shape (n_samples, n_dims)
    attractor : ndarray, shape (n_dims,)
    init_model : GMM
        Its ``n_dims`` and attractor must be the data's.
    config : FitConfig
        ``n_components``, ``k_range``, ``n_starts`` and ``seed`` are not used.
    log : callable
    log_dir : Path, optional
        Where the solver log is copied.

    Returns
    -------
    FitOutcome
    """
    t0 = time.perf_counter()
    K, d = init_model.n_components, X.shape[1]  # checked by selection.plan_fit
    plan = plan_metric(config.lyapunov, config.lyapunov_solve, X, Xd, attractor)
    P = _start_metric(init_model, plan)
    headroom = start_headroom_for(X, Xd, attractor, P)
    initial, note = from_model(init_model, attractor, config.margin, headroom, P)
    log(f"warm start from the previous model (K={K}): {note['message']}")
    t_build = time.perf_counter()
    problem = config_problem(config, K, d, X.shape[0], plan.p_role)
    build_s = time.perf_counter() - t_build
    with tempfile.TemporaryDirectory(prefix="seds-warm-") as tmp:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SolverWarning)  # the status is in the record
            result = solve(X, Xd, attractor, initial, objective=config.objective,
                           margin=config.margin, encoding=config.encoding, solver=config.solver,
                           solver_options=config.solver_options, out_dir=Path(tmp), problem=problem,
                           p_role=plan.p_role, log=None if log is quiet else log,
                           max_rate=config.max_rate, rate_bound=config.rate_bound)
        if log_dir is not None:
            copy_logs(Path(tmp), log_dir, result)
    result.info["warm_start"] = note
    certified = is_certified(result.model, config.margin)
    record = StartRecord(K, None, result.status, float(result.objective_value),
                         float(result.initial_objective_value), int(result.iterations),
                         float(result.timings.get("solve_s", np.nan)), certified, "model")
    log(f"K={K} warm start: {result.status}, objective {result.objective_value:.6g} after "
        f"{result.iterations} iterations" + ("" if certified else ", NOT certified"))
    if result.status != OPTIMAL:
        warnings.warn(f"K={K} warm start ended with status {result.status!r} "
                      f"({result.raw_status}); its best feasible iterate is returned",
                      SolverWarning, stacklevel=2)
    return FitOutcome(result, certified, [record], build_s={K: build_s},
                      wall_s=time.perf_counter() - t0, metric_plan=plan.to_dict(X, Xd, attractor))


def _start_metric(init_model: GMM, plan: MetricPlan) -> np.ndarray:
    """The start's ``P``: the identity for the paper's NLP; else the previous model's own metric,
    or, if it had none, the plan's first start metric (the data's or the given one)."""
    if plan.p_role == "identity":
        return np.eye(init_model.n_dims)
    return plan.starts[0][1] if init_model.metric_is_identity else init_model.metric
