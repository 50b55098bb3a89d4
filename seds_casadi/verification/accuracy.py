"""Accuracy against the training demos, one row per demo: what every report and solve.json show.

Per demo: eq. 23 and the velocity RMSE of ``f`` at the demo's positions; a rollout of ``f``
from the demo's start, compared with the demo by DTW and, for ``d = 2``, the swept area
between the two curves; and the rollout's final distance to the target.  The rollout is
read at the demo's own time stamps (a reproduction, timing included) for DTW and area.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.exceptions import InputError
from ..core.types import Field
from ..data.demos import Demos
from ..model.gmm import GMM
from ..simulate.field import as_field
from ..simulate.rollout import budgeted_settings, rollout
from .measures import at_demo_times, dtw_distance, eq23, swept_error_area, velocity_rmse

REPRODUCTION_TIME_FACTOR = 2.0  # reproductions run this many times the longest demo's duration
REPRODUCTION_MAX_STEPS = 4_000  # Euler step budget of the reproduction rollouts
CURVE_MAX_POINTS = 250  # DTW and area use at most this many points per curve (both O(n m))
COLUMNS = ("eq23", "velocity_rmse", "dtw", "swept_area", "final_distance")


def _finite(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _reproductions(field, demos: Demos):
    """One rollout from every demo start; returns the RolloutResult."""
    starts = np.array([demo.positions[0] for demo in demos.demos])
    dt, horizon = budgeted_settings(field, starts, demos.target,
                                    REPRODUCTION_TIME_FACTOR * demos.longest_duration,
                                    REPRODUCTION_MAX_STEPS)
    return rollout(field, starts, attractor=demos.target, dt=dt, max_time=horizon)


def _thin(*curves: np.ndarray) -> list[np.ndarray]:
    stride = max(1, math.ceil(curves[0].shape[0] / CURVE_MAX_POINTS))
    return [c[::stride] for c in curves]


def _row(i: int, demo, f, path, times, final, d: int) -> dict:
    with np.errstate(all="ignore"):
        pred = np.asarray(f(demo.positions), dtype=float)
    finite_pred = bool(np.all(np.isfinite(pred)))
    row = {"demo": i, "n_samples": int(demo.positions.shape[0]),
           "eq23": eq23(demo.velocities, pred) if finite_pred else None,
           "velocity_rmse": velocity_rmse(demo.velocities, pred) if finite_pred else None,
           "dtw": None, "swept_area": None, "final_distance": _finite(final)}
    if np.all(np.isfinite(path)):
        repro, ref = _thin(at_demo_times(path, times, demo.times), demo.positions)
        row["dtw"] = dtw_distance(repro, ref)
        if d == 2:
            row["swept_area"] = swept_error_area(repro, ref)
    return row


def accuracy(model_or_field: GMM | Field, demos: Demos) -> dict:
    """Accuracy of a model (or any velocity field) on the demos it was trained on.

    Parameters
    ----------
    model_or_field : GMM or callable
        ``f(X: (n, d)) -> (n, d)``.
    demos : Demos

    Returns
    -------
    dict
        ``rows``: one dict per demo with ``demo``, ``n_samples``, ``eq23``,
        ``velocity_rmse``, ``dtw``, ``swept_area`` (``None`` unless ``d = 2``) and
        ``final_distance`` (``None`` when the rollout diverged to non-finite values);
        ``all``: eq. 23 and RMSE pooled over every sample, the mean DTW and area and the
        largest final distance; ``settings``: the rollout settings.
    """
    if not isinstance(demos, Demos):
        raise InputError(f"Expected demos as a Demos object, got {type(demos).__name__}")
    f = as_field(model_or_field)
    d = demos.n_dims
    result = _reproductions(f, demos)
    rows = [_row(i, demo, f, result.trajectories[i], result.times[i], result.final_distance[i], d)
            for i, demo in enumerate(demos.demos)]
    with np.errstate(all="ignore"):
        pooled = np.asarray(f(demos.X), dtype=float)
    ok = bool(np.all(np.isfinite(pooled)))
    overall = {"demo": "all", "n_samples": demos.n_samples,
               "eq23": eq23(demos.Xd, pooled) if ok else None,
               "velocity_rmse": velocity_rmse(demos.Xd, pooled) if ok else None}
    for key, reduce in (("dtw", np.mean), ("swept_area", np.mean), ("final_distance", np.max)):
        values = [r[key] for r in rows]
        overall[key] = None if any(v is None for v in values) else float(reduce(values))
    return {"rows": rows, "all": overall,
            "settings": {"time_factor": REPRODUCTION_TIME_FACTOR, "dt": result.dt,
                         "max_time": result.max_time, "tol": result.tol,
                         "curve_max_points": CURVE_MAX_POINTS}}
