"""One rollout batch: its settings as the integrators use them (``_Plan``) and its outcome
(:class:`RolloutResult`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..core.exceptions import InputError
from .motion import Target


@dataclass
class RolloutResult:
    """Outcome of :func:`~seds_casadi.simulate.rollout.rollout`.

    Attributes
    ----------
    trajectories : list of ndarray, each (n_steps_i, n_dims)
        A push shows as two rows at the same time, before and after the jump.
    times : list of ndarray, each (n_steps_i,)
    converged, diverged : ndarray of bool, shape (n_starts,)
        Neither flag set means the rollout ran out of time (stalled or slow).
    final_distance : ndarray, shape (n_starts,)
        ``|xi_end - xi*(t_end)|`` (inf if the state became non-finite).
    tol, dt, max_time, divergence_radius : float
        The settings actually used.
    method : str
    targets : list of ndarray, each (n_steps_i, n_dims), optional
        The target at every recorded time of each rollout (its path, for a moving target).
    settle_time : float
        Convergence was judged only after this time: when the target stopped moving and
        the last push was over.
    pushes : tuple of Push
    max_speed : float or None
        The velocity limit, if any.
    """

    trajectories: list
    times: list
    converged: np.ndarray
    diverged: np.ndarray
    final_distance: np.ndarray
    tol: float
    dt: float
    max_time: float
    divergence_radius: float
    method: str
    targets: list | None = None
    settle_time: float = 0.0
    pushes: tuple = ()
    max_speed: float | None = None

    @property
    def end_points(self) -> np.ndarray:
        """Last state of every rollout, shape (n_starts, n_dims)."""
        return np.stack([tr[-1] for tr in self.trajectories])

    @property
    def stalled(self) -> np.ndarray:
        """Rollouts that neither converged nor diverged, shape (n_starts,)."""
        return ~(self.converged | self.diverged)

    @property
    def final_targets(self) -> np.ndarray:
        """The target at the end of every rollout, shape (n_starts, n_dims)."""
        if self.targets is None:
            raise InputError("This RolloutResult has no target path")
        return np.stack([tg[-1] for tg in self.targets])


@dataclass(frozen=True)
class _Plan:
    """One rollout batch's settings, as the integrators use them."""

    velocity: Callable
    target: Target
    dt: float
    max_time: float
    tol: float
    radius: float
    settle: float
    pushes: tuple
    stop: str
    max_speed: float | None


def _target_rows(target: Target, times) -> np.ndarray:
    """The target at ``times`` (m,), shape (m, d); a read-only broadcast when it is fixed."""
    times = np.asarray(times, float)
    if not target.moving:
        return np.broadcast_to(target.start, (times.size, target.start.size))
    return np.stack([target.position(t) for t in times]) if times.size else \
        np.empty((0, target.start.size))


def _result(plan: _Plan, paths, times, converged, diverged, dist, method) -> RolloutResult:
    targets = [_target_rows(plan.target, t) for t in times]
    return RolloutResult(paths, times, converged, diverged, dist, plan.tol, plan.dt,
                         plan.max_time, plan.radius, method, targets, plan.settle, plan.pushes,
                         plan.max_speed)
