"""One entry for a SEDS fit of either motion order: first order on the data as given, second
order on the ``[x; v]`` states in per-block scaled units (:mod:`seds_casadi.fit.second_order`)."""

from __future__ import annotations

from pathlib import Path

from ..core.log import quiet
from ..model.gmm import GMM
from .config import FitConfig
from .multistart import FitOutcome
from .second_order import fit_states
from .selection import fit_seds


def learn(X, Xd, attractor, config: FitConfig, *, log=quiet, log_dir: Path | None = None,
          init_model: GMM | None = None) -> FitOutcome:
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

    Returns
    -------
    FitOutcome
    """
    fit = fit_states if config.order == 2 else fit_seds
    return fit(X, Xd, attractor, config, log=log, log_dir=log_dir, init_model=init_model)
