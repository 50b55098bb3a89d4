"""The held-out protocol's scores (LPV-DS / ds-opt): velocity error, direction error and the
DTW distance of an explicit-Euler rollout, on demos a model was not fitted to.

The protocol's settings are in the units of the LASA data (mm, s); :func:`heldout_scores` takes
them as arguments so that other data can be scored the same way.
"""

from __future__ import annotations

import numpy as np

from ..data.demos import Demos
from ..simulate.field import as_field
from .measures import dtw_distance

HELDOUT_DT = 0.01
"""Explicit-Euler step of the protocol's rollouts (s)."""
HELDOUT_MAX_STEPS = 3000
HELDOUT_STOP_SPEED = 0.1
"""A rollout stops once its speed falls below this (mm/s)."""
HELDOUT_START = 19
"""The rollout starts at the test demo's 20th point."""


def euler_paths(field, starts: np.ndarray, dt: float = HELDOUT_DT,
                max_steps: int = HELDOUT_MAX_STEPS, stop_speed: float = HELDOUT_STOP_SPEED) -> list:
    """Explicit-Euler rollouts ``x <- x + dt f(x)``, each stopped once ``|f(x)| < stop_speed``.

    Parameters
    ----------
    field : callable, (n, d) -> (n, d)
    starts : ndarray, shape (n_rollouts, d)
    dt : float
        The step.
    max_steps : int
    stop_speed : float
        A rollout stops once its speed is below this.

    Returns
    -------
    list of ndarray, each (n_points_i, d)
        The start and every step up to the stop (at most ``max_steps + 1`` points). A step that
        leaves the floats (a diverging field) ends that rollout.
    """
    x = np.array(starts, float)
    paths = [[row.copy()] for row in x]
    active = np.arange(x.shape[0])
    for _ in range(max_steps):
        with np.errstate(all="ignore"):
            v = field(x[active])
            speed = np.linalg.norm(v, axis=1)
            moving = speed >= stop_speed
            step = x[active] + dt * v
        moving &= np.all(np.isfinite(step), axis=1)
        active, step = active[moving], step[moving]
        if active.size == 0:
            break
        x[active] = step
        for i, row in zip(active, step, strict=True):
            paths[i].append(row)
    return [np.array(p) for p in paths]


def heldout_scores(model_or_field, test: Demos, *, dt: float = HELDOUT_DT,
                   max_steps: int = HELDOUT_MAX_STEPS, stop_speed: float = HELDOUT_STOP_SPEED,
                   start: int = HELDOUT_START) -> dict:
    """Score a model on held-out demos.

    Parameters
    ----------
    model_or_field : GMM or callable
    test : Demos
        Demos the model was not fitted to, with their recorded velocities.
    dt, max_steps, stop_speed : float, int, float
        The rollouts' settings (:func:`euler_paths`); the protocol's by default.
    start : int
        The index of the point each rollout starts from (the 20th by default).

    Returns
    -------
    dict
        Per demo (lists): ``vrmse``, the mean over its points of ``sqrt(|f(x) - v|^2 / d)``;
        ``e_dot``, the mean of ``|1 - cos(f(x), v)|`` (points where either speed is 0 count
        as 1); ``dtwd``, the DTW distance between the demo and the rollout from its point
        ``start``; ``final_distance``, where that rollout ended, from the target; and their
        means over the demos (``vrmse_mean``, ``e_dot_mean``, ``dtwd_mean``).
    """
    f = as_field(model_or_field)
    d = test.n_dims
    starts = np.array([demo.positions[min(start, len(demo.times) - 1)] for demo in test.demos])
    paths = euler_paths(f, starts, dt, max_steps, stop_speed)
    out = {"vrmse": [], "e_dot": [], "dtwd": [], "final_distance": []}
    for demo, path in zip(test.demos, paths, strict=True):
        v_hat, v = f(demo.positions), demo.velocities
        out["vrmse"].append(float(np.mean(np.sqrt(np.sum((v_hat - v) ** 2, axis=1) / d))))
        norms = np.linalg.norm(v_hat, axis=1) * np.linalg.norm(v, axis=1)
        with np.errstate(all="ignore"):
            cos = np.where(norms > 0, np.sum(v_hat * v, axis=1) / norms, 0.0)
        out["e_dot"].append(float(np.mean(np.abs(1.0 - cos))))
        out["dtwd"].append(dtw_distance(path, demo.positions))
        out["final_distance"].append(float(np.linalg.norm(path[-1] - test.target)))
    for key in ("vrmse", "e_dot", "dtwd"):
        out[f"{key}_mean"] = float(np.mean(out[key]))
    return out
