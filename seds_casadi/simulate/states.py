"""Rollouts of a second-order model from positions and velocities ``(x0, v0)``."""

from __future__ import annotations

import numpy as np

from ..core.checks import as_array
from ..core.exceptions import InputError
from ..core.types import ArrayLike
from ..model.gmm import GMM
from .plan import RolloutResult
from .rollout import rollout


# ------------------------------------------------------------------------ rollouts
def rollout_states(model: GMM, x0: ArrayLike, v0: ArrayLike | None = None,
                   **rollout_options) -> RolloutResult:
    """Rollouts of the learned ``2 d`` field from ``(x0, v0)``.

    Parameters
    ----------
    model : GMM
        A second-order model (``n_dims = 2 d``).
    x0 : array_like, shape (n_starts, d)
    v0 : array_like, shape (n_starts, d), optional
        Default zero (starting at rest).
    **rollout_options
        Passed to :func:`~seds_casadi.simulate.rollout.rollout` (``dt``, ``max_time``, ...).

    Returns
    -------
    RolloutResult
        State trajectories (n_steps_i, 2 d); :func:`~seds_casadi.data.states.positions` reads their positions.
    """
    if model.n_dims % 2:
        raise InputError(f"Expected a second-order model (even state dimension), got n_dims = "
                         f"{model.n_dims}")
    d = model.n_dims // 2
    x0 = as_array("x0", x0, 2, f"(n_starts, {d})")
    v0 = np.zeros_like(x0) if v0 is None else as_array("v0", v0, 2, f"(n_starts, {d})")
    if x0.shape[1] != d or v0.shape != x0.shape:
        raise InputError(f"Expected x0 and v0 with shape (n_starts, {d}), got {x0.shape}, {v0.shape}")
    return rollout(model, np.hstack([x0, v0]), attractor=model.attractor, **rollout_options)
