"""One entry for a SEDS fit of either motion order: first order on the data as given, second
order on the ``[x; v]`` states in per-block scaled units (:mod:`seds_casadi.fit.second_order`)."""

from __future__ import annotations

from pathlib import Path

from ..core.exceptions import InputError
from ..core.log import quiet
from ..data.demos import Demos, check_samples, degenerate_problem
from ..model.gmm import GMM
from ..verification.certificate import is_certified
from .config import ROLLOUT, FitConfig, rollout_start
from .multistart import FitOutcome
from .rollout_fit import fit_rollout
from .second_order import fit_states
from .selection import fit_seds
from .state_candidates import fit_state_demos
from .state_rollout import refine_states
from .validation import select_by_validation


def learn(X, Xd, attractor, config: FitConfig, *, log=quiet, log_dir: Path | None = None,
          init_model: GMM | None = None, demos: Demos | None = None) -> FitOutcome:
    """Fit a SEDS model as ``config`` asks, of order ``config.order``.

    Parameters
    ----------
    X, Xd : array_like, shape (n_samples, n_dims)
        Positions and velocities; for order 2 the states ``[x; v]`` and ``[v; a]``.
    attractor : array_like, shape (n_dims,)
    config : FitConfig
    log : callable
    log_dir : Path, optional
        Where the chosen solve's solver log is copied.
    init_model : GMM, optional
        A warm start (:func:`~seds_casadi.fit.warm_start.warm_start_fit`).
    demos : Demos, optional
        The demos ``X`` and ``Xd`` pool (states at order 2): ``select = "validation"`` needs
        them, to leave some out; at order 2 they score the candidate fits by their rollouts
        (:func:`~seds_casadi.fit.state_candidates.fit_state_demos`).

    Returns
    -------
    FitOutcome
        With ``validation``, the validation curve, when ``K`` was chosen by validation.

    Raises
    ------
    InputError
        Degenerate samples (:func:`~seds_casadi.data.demos.degenerate_problem`);
        ``select = "validation"`` without demos, with a warm start, or with fewer than 2 demos.
    """
    X, Xd, _ = check_samples(X, Xd)
    problem = degenerate_problem(X, Xd)  # bad input, before EM and every start
    if problem is not None:
        raise InputError(problem)
    if config.objective == ROLLOUT:
        return _fit_rollout(X, Xd, attractor, config, log, log_dir, init_model, demos)
    if config.select == "validation" and init_model is None:
        if demos is None:
            raise InputError("Expected demos (not pooled arrays) for select = 'validation': "
                             "it leaves demos out of the fit")
        chosen, curve = select_by_validation(demos, config, _fit_one, log)
        outcome = _fit_one(X, Xd, attractor, chosen, log=log, log_dir=log_dir)
        outcome.validation = curve
        return outcome
    if config.order == 2 and init_model is None and demos is not None:
        return fit_state_demos(demos, config, log=log, log_dir=log_dir)
    return _fit_one(X, Xd, attractor, config, log=log, log_dir=log_dir, init_model=init_model)


def _fit_rollout(X, Xd, attractor, config, log, log_dir, init_model, demos) -> FitOutcome:
    """The start's fit (:func:`~seds_casadi.fit.config.rollout_start`), then its refinement by
    rollouts (:func:`~seds_casadi.fit.rollout_fit.fit_rollout`; at order 2 of the state,
    :func:`~seds_casadi.fit.state_rollout.refine_states`); the outcome keeps the start's
    selection record and the start's result in ``info["rollout_start"]``."""
    if demos is None:
        raise InputError("Expected demos (not pooled arrays) for objective 'rollout': it rolls "
                         "the model out from each demo's start, at its times")
    start_config = config.replace(objective=rollout_start(config.order))
    outcome = learn(X, Xd, attractor, start_config, log=log, log_dir=log_dir,
                    init_model=init_model, demos=demos)
    start = outcome.result
    log(f"rollout refinement from the {start_config.objective} optimum "
        f"(K={start.model.n_components})")
    progress = None if log is quiet else log
    refined = (refine_states(demos, start.model, margin=start.margin, log=progress)
               if config.order == 2 else
               fit_rollout(demos, start.model, margin=start.margin, log=progress))
    refined.info["rollout_start"] = {"objective": start_config.objective, "status": start.status,
                                     "objective_value": start.objective_value,
                                     "iterations": start.iterations,
                                     **_selection(start)}
    if "warm_start" in (start.info or {}):  # what the warm start needed stays on the result
        refined.info["warm_start"] = start.info["warm_start"]
    outcome.result = refined
    outcome.certified = is_certified(refined.model, refined.margin)
    return outcome


def _selection(start) -> dict:
    """The start's candidate record at order 2 (:func:`fit_state_demos`), if it has one."""
    chosen = (start.info or {}).get("start_selection")
    return {} if chosen is None else {"start_selection": chosen}


def _fit_one(X, Xd, attractor, config: FitConfig, *, log=quiet, log_dir=None,
             init_model=None) -> FitOutcome:
    fit = fit_states if config.order == 2 else fit_seds
    return fit(X, Xd, attractor, config, log=log, log_dir=log_dir, init_model=init_model)
