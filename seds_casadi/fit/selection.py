"""A first-order SEDS fit: a pure plan of what to solve (:func:`plan_fit`), then running it
(:func:`fit_seds`).

- A fixed ``K``: one multi-start (:func:`~seds_casadi.fit.multistart.multistart`).
- ``K`` chosen over a range: for SEDS-Likelihood, the BIC (eq. 22) of the solved SEDS models;
  for MSE and direction, whose objectives are not likelihoods, the BIC of the unconstrained EM
  fit, then one multi-start at that ``K``.
- A warm start from a previous model (:func:`~seds_casadi.fit.warm_start.warm_start_fit`).

The Lyapunov metric of every path is planned by :func:`~seds_casadi.fit.metric.plan_metric`.
"""

from __future__ import annotations

import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.exceptions import InputError
from ..core.log import quiet
from ..data.demos import check_samples
from ..model.gmm import GMM, parameter_count
from .config import FitConfig
from .criteria import bic
from .initial import select_k_bic
from .metric import MetricPlan, plan_metric
from .multistart import FitOutcome, StartsFailed, copy_logs, multistart
from .parallel import run_tasks
from .warm_start import warm_start_fit

PLAN_KINDS = ("fixed", "em-bic", "seds-bic", "warm")
"""What :func:`fit_seds` solves: one ``K``; ``K`` by the EM fit's BIC, then that ``K``; a
sweep of SEDS-Likelihood solves ranked by their BIC; one solve from a previous model."""


@dataclass(frozen=True)
class FitPlan:
    """The solves a fit will run, decided from the options and the data's size alone.

    Attributes
    ----------
    kind : str
        One of :data:`PLAN_KINDS`.
    ks : tuple of int
        The ``K`` to solve (``"fixed"``, ``"warm"``) or to choose among.
    notes : tuple of str
        Warnings for the user (an underdetermined fit).
    """

    kind: str
    ks: tuple
    notes: tuple = ()


def plan_fit(config: FitConfig, n_samples: int, n_dims: int,
             init_model: GMM | None = None) -> FitPlan:
    """The :class:`FitPlan` for ``config`` on ``n_samples`` points in ``n_dims`` dimensions.

    Parameters
    ----------
    config : FitConfig
    n_samples, n_dims : int
    init_model : GMM, optional
        A warm start.

    Raises
    ------
    InputError
        Neither or both of ``n_components`` and ``k_range`` (without a warm start), a ``K``
        above the number of samples, no ``K`` of the range that fits them, or an
        ``init_model`` that is no GMM of the data's dimension.
    """
    if init_model is not None:
        if not isinstance(init_model, GMM) or init_model.n_dims != n_dims:
            raise InputError(f"Expected init_model as a GMM with n_dims={n_dims} like the data, "
                             f"got {init_model!r:.80}")
        if init_model.n_components > n_samples:
            raise InputError(f"Expected the initial model's K = {init_model.n_components} at most "
                             f"the {n_samples} samples")
        return FitPlan("warm", (init_model.n_components,))
    if (config.n_components is None) == (config.k_range is None):
        raise InputError("Expected exactly one of n_components and k_range, got "
                         + ("both" if config.n_components is not None else "neither"))
    if config.n_components is not None:
        K = config.n_components
        if K > n_samples:
            raise InputError(f"Expected n_components <= n_samples ({n_samples}), got {K}")
        n_p = parameter_count(K, n_dims, config.objective)
        notes = () if n_p <= n_samples * 2 * n_dims else (
            f"{n_p} free parameters for {n_samples * 2 * n_dims} data values (K = {K}): the fit "
            "is underdetermined",)
        return FitPlan("fixed", (K,), notes)
    k_min, k_max = config.k_range
    ks = tuple(k for k in range(k_min, k_max + 1) if k <= n_samples)
    if not ks:
        raise InputError(f"No K in {k_min}..{k_max} fits {n_samples} samples")
    return FitPlan("seds-bic" if config.objective == "likelihood" else "em-bic", ks)


def fit_seds(X, Xd, attractor, config: FitConfig, *, log=quiet, log_dir: Path | None = None,
             init_model: GMM | None = None) -> FitOutcome:
    """SEDS at a fixed ``K`` or with ``K`` chosen, as ``config`` asks (:func:`plan_fit`).

    Parameters
    ----------
    X, Xd : array_like, shape (n_samples, n_dims)
        Positions and velocities, user units.
    attractor : array_like, shape (n_dims,)
    config : FitConfig
    log : callable
        Progress lines.
    log_dir : Path, optional
        Where the chosen solve's solver log is copied.
    init_model : GMM, optional
        Warm start: one solve from this model, at its ``K``; ``n_components``, ``k_range``,
        ``n_starts`` and ``seed`` are then not used.

    Returns
    -------
    FitOutcome
    """
    X, Xd, attractor = check_samples(X, Xd, attractor)
    config = config.with_margin_for(X, Xd, attractor)
    plan = plan_fit(config, X.shape[0], X.shape[1], init_model)
    for note in plan.notes:
        warnings.warn(note, UserWarning, stacklevel=2)
    if plan.kind == "warm":
        return warm_start_fit(X, Xd, attractor, init_model, config, log=log, log_dir=log_dir)
    t0 = time.perf_counter()
    metric_plan = plan_metric(config.lyapunov, config.lyapunov_solve, X, Xd, attractor, config.seed)
    _log_data_metric(metric_plan, X, Xd, attractor, log)
    run = {"fixed": _fit_fixed, "em-bic": _fit_em_bic, "seds-bic": _fit_seds_bic}[plan.kind]
    outcome = run(X, Xd, attractor, plan.ks, config, metric_plan, log, log_dir)
    outcome.wall_s = time.perf_counter() - t0
    return outcome


def _log_data_metric(plan: MetricPlan, X, Xd, attractor, log) -> None:
    if plan.data_metric is None:
        return
    info = plan.to_dict(X, Xd, attractor)
    log(f"Lyapunov metric from the data: cond {info['data_metric_condition']:.3g}, "
        f"{100 * info['fraction_away_data_metric']:.1f}% of samples move away in it "
        f"({100 * info['fraction_away_identity']:.1f}% with P = I)")


def _fit_fixed(X, Xd, attractor, ks, config, plan, log, log_dir) -> FitOutcome:
    return multistart(X, Xd, attractor, ks[0], config, plan, log=log, log_dir=log_dir)


def _fit_em_bic(X, Xd, attractor, ks, config, plan, log, log_dir) -> FitOutcome:
    """``K`` by the BIC of the unconstrained EM fit, then one multi-start at that ``K``."""
    best_k, curve, _ = select_k_bic(X, Xd, ks, attractor=attractor, random_state=config.seed,
                                    reg_covar=config.reg_covar)
    log(f"K={best_k} from the BIC of the EM fit over {config.k_range[0]}..{config.k_range[1]} "
        f"({config.objective} objective)")
    outcome = multistart(X, Xd, attractor, best_k, config, plan, log=log, log_dir=log_dir)
    outcome.bic, outcome.bic_source = curve, "em"
    return outcome


@dataclass(frozen=True)
class _SweepTask:
    X: np.ndarray
    Xd: np.ndarray
    attractor: np.ndarray
    n_components: int
    log_dir: Path
    config: FitConfig
    plan: MetricPlan
    position: str
    log: object


def _sweep_one(task: _SweepTask) -> tuple[FitOutcome | None, str | None]:
    """One ``K`` of a sweep: its multi-start, serially; a ``K`` whose every start fails is
    reported, not raised, so that the sweep goes on."""
    task.log(f"K sweep: K={task.n_components} ({task.position})")
    try:
        return multistart(task.X, task.Xd, task.attractor, task.n_components, task.config,
                          task.plan, log=task.log, log_dir=task.log_dir, n_jobs=1), None
    except StartsFailed as exc:
        return None, str(exc)


def _fit_seds_bic(X, Xd, attractor, ks, config, plan, log, log_dir) -> FitOutcome:
    """A SEDS-Likelihood multi-start per ``K`` (in ``config.n_jobs`` workers), ranked by BIC."""
    with tempfile.TemporaryDirectory(prefix="seds-ksweep-") as tmp:
        tasks = [_SweepTask(X, Xd, attractor, k, Path(tmp) / f"K{k}", config, plan,
                            f"{i + 1}/{len(ks)}", log) for i, k in enumerate(ks)]
        if config.n_jobs > 1:
            log(f"K sweep over {ks[0]}..{ks[-1]} in up to {config.n_jobs} worker processes")
        outputs = run_tasks(_sweep_one, tasks, config.n_jobs, bar=log is not quiet, what="K sweep")
        outcomes = {t.n_components: o for t, (o, _) in zip(tasks, outputs, strict=True) if o is not None}
        failed = {t.n_components: r for t, (o, r) in zip(tasks, outputs, strict=True) if o is None}
        for k, reason in failed.items():
            log(f"K={k} skipped: {reason}")
        if not outcomes:
            raise StartsFailed(f"every K in {ks[0]}..{ks[-1]} failed: " + "; ".join(failed.values()))
        curve = {k: bic(o.result.model, X, Xd, "likelihood") if o.certified else np.inf
                 for k, o in outcomes.items()}
        best_k = choose_k(curve, {k: o.result.objective_value for k, o in outcomes.items()})
        log(f"BIC chose K={best_k}" + (" (top of the range: a larger K may fit better)"
                                       if best_k == max(curve) and len(curve) > 1 else ""))
        chosen = outcomes[best_k]
        if log_dir is not None:
            copy_logs(Path(tmp) / f"K{best_k}", log_dir, chosen.result)
    return _sweep_outcome(chosen, outcomes, curve, failed, log)


def choose_k(curve: dict, objective: dict) -> int:
    """The ``K`` of lowest BIC; if no ``K`` has a finite BIC (none certified), the lowest
    objective."""
    best_k = min(curve, key=curve.get)
    if np.isfinite(curve[best_k]):
        return best_k
    return min(sorted(curve), key=lambda k: objective[k])


def _sweep_outcome(chosen: FitOutcome, outcomes: dict, curve: dict, failed: dict, log) -> FitOutcome:
    """The chosen ``K``'s outcome with the sweep's BIC curve, starts and build times."""
    ks = sorted(curve)
    chosen.bic = {k: (v if np.isfinite(v) else None) for k, v in curve.items()}
    chosen.bic_source = "seds-likelihood"
    chosen.failed_k = failed
    if failed:
        log(chosen.bic_note)
    chosen.starts = [s for k in ks for s in outcomes[k].starts]
    chosen.build_s = {k: outcomes[k].build_s[k] for k in ks}
    return chosen
