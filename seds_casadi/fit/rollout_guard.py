"""The rollout refinement's guard (:mod:`seds_casadi.fit.rollout_fit`): an iterate is kept only
if whole reproductions of the training demos are no worse than the start's, by these measures."""

from __future__ import annotations

import numpy as np

from ..model.gmm import GMM
from ..nlp.shooting import numpy_rollout
from ..verification.measures import dtw_distance

PERTURB_REL = 0.05
"""Perturbed starts of the guard: this times the data extent from each demo's start, along
each axis both ways."""
REACH_REL = 1e-2
"""A guard rollout reaches the target when it ends within this times the data extent ..."""
REACH_TIME_FACTOR = 3.0
"""... after this times the longest demo's duration."""
REACH_STEPS = 600
"""RK4 steps of a guard rollout over that horizon."""


def reproduction(model: GMM, demo_list: list) -> tuple[float, float, int]:
    """The guard's measures on the training demos.

    Returns
    -------
    dtw : float
        Mean DTW distance between each demo and the RK4 rollout from its start on its own
        time stamps (a reproduction, timing included).
    rms : float
        RMS distance between those rollouts and the demos, point by point in time.
    reached : int
        Rollouts from the demos' starts and from starts ``PERTURB_REL`` of the data extent away
        (each axis, both ways) that end within ``REACH_REL`` of the extent from the target after
        ``REACH_TIME_FACTOR`` times the longest demo's duration.
    """
    n_max = max(len(t) for _, _, t in demo_list)
    grids = np.array([np.r_[t - t[0], np.full(n_max - len(t), t[-1] - t[0])]
                      for _, _, t in demo_list])  # padded: zero steps stay put
    with np.errstate(all="ignore"):  # a rollout that leaves the floats did not reach
        X = numpy_rollout(model, np.array([pos[0] for pos, _, _ in demo_list]), grids)
    paths = [X[:len(t), i] for i, (_, _, t) in enumerate(demo_list)]
    if not all(np.all(np.isfinite(path)) for path in paths):
        return np.inf, np.inf, 0
    dtw = float(np.mean([dtw_distance(path, pos) for path, (pos, _, _) in zip(paths, demo_list,
                                                                               strict=True)]))
    sq = sum(float(np.sum((path - pos) ** 2)) for path, (pos, _, _) in zip(paths, demo_list,
                                                                           strict=True))
    rms = float(np.sqrt(sq / sum(len(t) for _, _, t in demo_list)))
    return dtw, rms, reached_count(model, demo_list, REACH_TIME_FACTOR * float(grids[:, -1].max()))


def reached_count(model: GMM, demo_list: list, horizon: float) -> int:
    """How many guard starts (:func:`reproduction`) reach the target within ``horizon``."""
    pooled = np.vstack([pos for pos, _, _ in demo_list])
    extent = float(np.linalg.norm(np.ptp(pooled, axis=0)))
    d = pooled.shape[1]
    shifts = np.vstack([np.zeros(d), PERTURB_REL * extent * np.vstack([np.eye(d), -np.eye(d)])])
    starts = np.vstack([pos[0] + shifts for pos, _, _ in demo_list])
    with np.errstate(all="ignore"):
        end = numpy_rollout(model, starts, np.linspace(0.0, horizon, REACH_STEPS + 1))[-1]
    gap = np.linalg.norm(end - model.attractor, axis=1)
    return int(np.sum(np.isfinite(gap) & (gap <= REACH_REL * extent)))
