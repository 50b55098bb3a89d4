"""Order 2: refine a second-order SEDS by its state rollouts (:func:`refine_states`).

The first-order refinement (:func:`~seds_casadi.fit.rollout_fit.fit_rollout`: RK4 rollouts on
the demos' time grid, only the ``A_k`` move, the SEDS constraints kept so every iterate is
certified, a guard that returns the start when the refinement reproduces worse) run on the
``2 d``-dimensional state ``[x; v]`` in the start's :class:`~seds_casadi.fit.second_order.BlockScaling`
units, where the start has ``P = I``: the distance is on the positions over ``s_x`` and the
velocities over ``s_v``, and the model is mapped back to user units with its metric.

Why these settings (measured on random loop tasks, ``data.loop_tasks`` seeds 0-59, see
docs/theory.md section 8): a loop is made or cut, and the target reached in time or late, over
a whole demo, so one shooting window per demo (single shooting) on a grid of about
:data:`GRID_STEPS` steps; windows of 10 steps left the late arrivals late.  The MSE velocity
term weighs :data:`VELOCITY_WEIGHT` against the rollout term (each over its start value), and
the solver stops after :data:`MAX_ITER` iterations (the best certified iterate that passes the
guard is kept): most of the gain is made by then, and the solves that ran on took hundreds of
iterations for little more.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..core.exceptions import InputError
from ..data.demos import Demos
from ..data.states import is_state_demos
from ..model.gmm import GMM
from .result import SolveResult
from .rollout_fit import fit_rollout
from .second_order import BlockScaling

GRID_STEPS = 20
"""RK4 steps of each demo's rollout on its own (subsampled) time grid."""
VELOCITY_WEIGHT = 0.1
"""Weight of the normalised MSE term against the normalised rollout term."""
MAX_ITER = 30
"""Solver iterations of one refinement."""


def grid_subsample(demos: Demos, steps: int = GRID_STEPS) -> int:
    """Every how many samples the shooting grid keeps, so that the median demo has about
    ``steps`` steps (at least 1).

    Parameters
    ----------
    demos : Demos
    steps : int
    """
    n = float(np.median([len(demo.times) for demo in demos.demos]))
    return max(1, int(round((n - 1) / steps)))


def scaled_inputs(demos: Demos, model: GMM) -> tuple[BlockScaling, GMM, list]:
    """The start's block scaling (``meta["state_scale"]``), the model in it and the demos'
    ``(states (n, 2 d), derivatives (n, 2 d), times (n,))`` in it."""
    scale = model.meta.get("state_scale")
    if scale is None or len(scale) != model.n_dims:
        raise InputError(f"Expected a second-order model fitted on state demos (meta "
                         f"'state_scale' of {model.n_dims} entries), got {scale!r}")
    sc = BlockScaling(np.asarray(model.attractor, float).copy(), np.asarray(scale, float))
    rows = [((demo.positions - sc.center) / sc.scale, demo.velocities / sc.scale, demo.times)
            for demo in demos.demos]
    return sc, sc.model_to_scaled(model), rows


def refine_states(demos: Demos, start: GMM, *, margin: float | None = None,
                  solver_options: dict | None = None, log=None) -> SolveResult:
    """Refine a second-order ``start`` by the distance of its state rollouts to ``demos``.

    Parameters
    ----------
    demos : Demos
        State demos ``[x; v]`` (:func:`~seds_casadi.data.states.state_demos`) whose target is
        ``start``'s attractor.
    start : GMM
        A certified second-order model from :func:`~seds_casadi.fit.second_order.fit_states`
        (its ``meta["state_scale"]`` names the scaling it was fitted in).
    margin : float, optional
        Default the start's ``meta["margin"]``.
    solver_options : dict, optional
        Over ``{"max_iter": MAX_ITER}``.
    log : callable, optional

    Returns
    -------
    SolveResult
        As :func:`~seds_casadi.fit.rollout_fit.fit_rollout`'s, its model in user units
        (``order = 2``, the start's ``state_scale``); ``info["reproduction"]`` measured in the
        scaled state.

    Raises
    ------
    InputError
        Not state demos, or a start without its state scaling.
    """
    if not is_state_demos(demos) or demos.n_dims != start.n_dims:
        raise InputError(f"Expected state demos with {start.n_dims} dimensions like the start "
                         f"model (data.states.state_demos), got {demos.n_dims}-dimensional demos")
    sc, scaled, rows = scaled_inputs(demos, start)
    options = {"max_iter": MAX_ITER, **(solver_options or {})}
    result = fit_rollout(rows, scaled, margin=start.meta.get("margin") if margin is None else margin,
                         velocity_weight=VELOCITY_WEIGHT, subsample=grid_subsample(demos),
                         horizon=None, solver_options=options, log=log)
    user = sc.model_to_user(result.model)
    meta = dict(result.model.meta, order=2, state_scaling=start.meta.get("state_scaling", "blocks"),
                state_scale=list(start.meta["state_scale"]))
    return dataclasses.replace(result, model=dataclasses.replace(user, order=2, meta=meta))
