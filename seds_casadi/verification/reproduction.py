"""Does a model reproduce its demos? Rollouts from each demo's start, and from starts near it.

Stability says every rollout ends at the target; it says nothing of the way there. A certified
model can take the wrong branch of a shape or crawl: this check is the verdict on that, in the
data's own units (lengths relative to the data extent ``L``, times relative to each demo's
duration). At order 2 the rollouts start from the demo's state (position and velocity) and are
judged on their positions.
"""

from __future__ import annotations

import numpy as np

from ..data.demos import Demos
from ..simulate.rollout import budgeted_settings, rollout
from .measures import at_demo_times, dtw_distance
from .tolerances import (
    REPRO_DTW_REL,
    REPRO_N_PERTURBED,
    REPRO_PERTURB_REL,
    REPRO_REACH_REL,
    REPRO_TIME_FACTOR,
    ROLLOUT_MAX_STEPS,
)


def _position_count(demos: Demos) -> int:
    """How many leading columns are positions (half of a second-order state)."""
    return demos.n_dims // 2 if demos.meta.get("order") == 2 else demos.n_dims


def perturbed_starts(start: np.ndarray, n_pos: int, radius: float, n: int, seed: int) -> np.ndarray:
    """``n`` starts at distance ``radius`` from ``start`` in its position part, directions from ``seed``.

    Parameters
    ----------
    start : ndarray, shape (d,)
    n_pos : int
        Leading entries of ``start`` that are positions (the rest, velocities, are kept).

    Returns
    -------
    ndarray, shape (n, d)
    """
    u = np.random.default_rng(seed).normal(size=(n, n_pos))
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), np.finfo(float).tiny)
    out = np.repeat(start[None], n, axis=0)
    out[:, :n_pos] += radius * u
    return out


def reach_radii(demos: Demos, n_pos: int, reach: float) -> np.ndarray:
    """How close each demo's rollout must come to the target: ``reach`` plus the distance at
    which the demo itself ended (a demo cut short is not held against the model).

    Returns
    -------
    ndarray, shape (n_demos,)
    """
    ends = np.array([demo.positions[-1, :n_pos] for demo in demos.demos])
    return reach + np.linalg.norm(ends - demos.target[:n_pos], axis=1)


def _arrival_times(result, target: np.ndarray, n_pos: int, radii: np.ndarray) -> np.ndarray:
    """The first time each rollout's position is within its radius of the target (inf: never)."""
    out = np.full(len(result.trajectories), np.inf)
    for i, (path, t) in enumerate(zip(result.trajectories, result.times, strict=True)):
        dist = np.linalg.norm(path[:, :n_pos] - target[:n_pos], axis=1)
        inside = np.flatnonzero(dist <= radii[i])
        if inside.size:
            out[i] = t[inside[0]]
    return out


def _demo_rows(demos, result, arrival, n_pos, L, n_perturbed) -> list:
    rows = []
    nd = len(demos.demos)
    for i, demo in enumerate(demos.demos):
        duration = float(demo.times[-1] - demo.times[0])
        limit = REPRO_TIME_FACTOR * duration
        path = at_demo_times(result.trajectories[i], result.times[i], demo.times)
        dtw = dtw_distance(path[:, :n_pos], demo.positions[:, :n_pos]) / (len(demo.times) * L)
        near = arrival[nd + i * n_perturbed: nd + (i + 1) * n_perturbed]
        rows.append({"demo": i, "duration": duration, "arrival_time": float(arrival[i]),
                     "reached": bool(arrival[i] <= limit), "dtw_rel": float(dtw),
                     "perturbed_reached": int(np.sum(near <= limit)), "n_perturbed": int(near.size)})
        rows[-1]["poor"] = poor_reasons(rows[-1])
    return rows


def poor_reasons(row: dict) -> list:
    """Why a demo's reproduction is poor (empty: it is good); pure, from one row of
    :func:`reproduction_check`."""
    reasons = []
    if not row["reached"]:
        reasons.append(f"does not reach the target by {REPRO_TIME_FACTOR:g}x the demo's duration")
    if row["dtw_rel"] > REPRO_DTW_REL:
        reasons.append(f"DTW per point {row['dtw_rel']:.3g} L > {REPRO_DTW_REL:g} L")
    if row["perturbed_reached"] < row["n_perturbed"]:
        reasons.append(f"{row['n_perturbed'] - row['perturbed_reached']} of {row['n_perturbed']} "
                       f"nearby starts do not reach the target in time")
    return reasons


def reproduction_check(field, demos: Demos, attractor: np.ndarray, length: float,
                       n_perturbed: int = REPRO_N_PERTURBED, seed: int = 0) -> dict:
    """Roll the field out from each demo's start and from ``n_perturbed`` starts near it.

    Parameters
    ----------
    field : callable, (n, d) -> (n, d)
    demos : Demos
        The demos the model should reproduce (states ``[x; v]`` at order 2). A rollout
        reaches the target when it comes within ``REPRO_REACH_REL * length`` of it, plus the
        distance at which its demo ended (:func:`reach_radii`).
    attractor : ndarray, shape (d,)
    length : float
        The data extent ``L`` (distance from the target to the data box's far corner).
    n_perturbed : int
        Starts near each demo's start that must reach the target too.
    seed : int
        Seed of their directions.

    Returns
    -------
    dict
        ``demos``: one row per demo (``reached``, ``arrival_time``, ``dtw_rel``,
        ``perturbed_reached``, ``poor``: the reasons); ``poor``: the numbers (from 0, as in
        the accuracy table) of the demos reproduced poorly; ``ok``: none is; ``settings``.
    """
    n_pos = _position_count(demos)
    starts = np.array([demo.positions[0] for demo in demos.demos])
    near = [perturbed_starts(s, n_pos, REPRO_PERTURB_REL * length, n_perturbed, seed + i)
            for i, s in enumerate(starts)]
    all_starts = np.vstack([starts, *near]) if n_perturbed else starts
    horizon = REPRO_TIME_FACTOR * demos.longest_duration
    dt, _ = budgeted_settings(field, all_starts, attractor, horizon, ROLLOUT_MAX_STEPS)
    radii = reach_radii(demos, n_pos, REPRO_REACH_REL * length)
    radii = np.concatenate([radii, np.repeat(radii, n_perturbed)])
    result = rollout(field, all_starts, attractor=attractor, dt=dt, max_time=horizon,
                     tol=0.5 * REPRO_REACH_REL * length, divergence_factor=1e3)
    arrival = _arrival_times(result, attractor, n_pos, radii)
    rows = _demo_rows(demos, result, arrival, n_pos, length, n_perturbed)
    poor = [r["demo"] for r in rows if r["poor"]]
    return {"ok": not poor, "poor": poor, "demos": rows,
            "settings": {"reach": REPRO_REACH_REL * length, "time_factor": REPRO_TIME_FACTOR,
                         "dtw_rel_max": REPRO_DTW_REL, "perturbation": REPRO_PERTURB_REL * length,
                         "n_perturbed": n_perturbed, "dt": result.dt}}


def describe_poor(check: dict) -> str:
    """One line naming the poorly reproduced demos and why (the first reason of each)."""
    parts = [f"demo {r['demo']} ({r['poor'][0]})" for r in check["demos"] if r["poor"]]
    return "; ".join(parts)
