"""Order 2: several candidate fits (EM seeds and velocity scales), the one whose rollouts
reproduce the state demos best kept, rather than the one of lowest objective.

The objective says little about the rollouts at order 2: a fit that keeps ``xdot = v`` exact
may crawl to the target or cut the loop (:class:`~seds_casadi.fit.second_order.BlockScaling`),
so each candidate is rolled out from every demo's first state and scored (:func:`rollout_score`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..core.exceptions import InputError
from ..core.log import quiet
from ..data.demos import Demos
from ..data.states import is_state_demos, split_state
from ..model.gmm import GMM
from ..simulate.states import rollout_states
from ..verification.measures import at_demo_times, dtw_distance, settling_time
from ..verification.tolerances import REPRO_REACH_REL, REPRO_TIME_FACTOR
from .config import FitConfig
from .multistart import FitOutcome
from .second_order import fit_states


def _rollout_row(model: GMM, demo, target: np.ndarray, length: float) -> dict:
    """One state demo's rollout from its first state (Radau: order-2 fits are often stiff, and
    explicit Euler at the usual steps goes unstable on them)."""
    from scipy.spatial.distance import cdist

    d = model.n_dims // 2
    duration = float(demo.times[-1] - demo.times[0])
    start = demo.positions[0]
    res = rollout_states(model, start[None, :d], start[None, d:], dt=duration / 1000,
                         max_time=REPRO_TIME_FACTOR * duration, method="solve_ivp",
                         ivp_method="Radau")
    path, t = split_state(res.trajectories[0])[0], res.times[0]
    reach = settling_time(t, path, target[:d], REPRO_REACH_REL * length)
    dtw = dtw_distance(at_demo_times(path, t, demo.times), demo.positions[:, :d])
    # the demo point farthest from the rollout's path: a skipped loop or branch shows here
    missed = float(np.max(np.min(cdist(demo.positions[:, :d], _dense(path)), axis=1)))
    return {"reached": bool(np.isfinite(reach)), "reach_time": float(reach),
            "late": lateness(reach, duration),
            "dtw_rel": float(dtw / (len(demo.times) * length)), "missed_rel": missed / length}


def lateness(reach_time: float, duration: float) -> float:
    """How much later than its demo a rollout settles, in demo durations: ``reach / T - 1``,
    0 when in time, ``REPRO_TIME_FACTOR - 1`` when it does not settle by then.

    >>> lateness(3.0, 2.0), lateness(1.0, 2.0), lateness(float("inf"), 2.0)
    (0.5, 0.0, 1.0)
    """
    ratio = min(reach_time / duration, REPRO_TIME_FACTOR) if duration > 0 else REPRO_TIME_FACTOR
    return float(max(ratio - 1.0, 0.0))


def _dense(path: np.ndarray, per_segment: int = 4) -> np.ndarray:
    """``path`` (n, d) with ``per_segment - 1`` points added on each segment (Radau's steps are
    long where the path is straight)."""
    u = np.linspace(0.0, 1.0, per_segment, endpoint=False)
    a, b = path[:-1], path[1:]
    pts = a[:, None] + u[None, :, None] * (b - a)[:, None]
    return np.vstack([pts.reshape(-1, path.shape[1]), path[-1:]])


def rollout_score(model: GMM, demos: Demos) -> dict:
    """How well a second-order model's rollouts reproduce its state demos (lower is better).

    From each demo's first state ``(x0, v0)`` for ``REPRO_TIME_FACTOR`` times its duration:
    the DTW per point between the positions (read at the demo's times) and the demo's, and
    the distance from the demo's point farthest from the rollout's path to that path (a
    skipped loop), both over the position extent ``L`` (distance from the target to the far
    corner of the positions' box), whether the positions settle within
    ``REPRO_REACH_REL * L`` of the target, and how late (:func:`lateness`): the demo is
    there at rest by its end, so a rollout that settles later reproduces its timing worse.

    Parameters
    ----------
    model : GMM
        A second-order model (``n_dims = 2 d``).
    demos : Demos
        State demos ``[x; v]`` (:func:`~seds_casadi.data.states.state_demos`).

    Returns
    -------
    dict
        ``score``: the mean of DTW and farthest miss over ``L``, plus the fraction of rollouts
        that do not reach, plus the mean lateness; ``demos``: per demo ``reached``,
        ``reach_time`` (s, inf if not), ``late``, ``dtw_rel``, ``missed_rel``; ``length``: ``L``.
    """
    if not is_state_demos(demos) or demos.n_dims != model.n_dims:
        raise InputError(f"Expected state demos with {model.n_dims} dimensions like the model "
                         f"(data.states.state_demos), got {demos.n_dims}-dimensional demos")
    d = model.n_dims // 2
    x = np.vstack([demo.positions[:, :d] for demo in demos.demos])
    box = np.vstack([x, demos.target[None, :d]])
    corner = np.maximum(np.abs(box.min(axis=0) - demos.target[:d]),
                        np.abs(box.max(axis=0) - demos.target[:d]))
    length = max(float(np.linalg.norm(corner)), np.finfo(float).tiny)
    rows = [_rollout_row(model, demo, demos.target, length) for demo in demos.demos]
    score = (np.mean([r["dtw_rel"] + r["missed_rel"] for r in rows])
             + np.mean([not r["reached"] for r in rows]) + np.mean([r["late"] for r in rows]))
    return {"score": float(score), "demos": rows, "length": length}


def fit_state_demos(demos: Demos, config: FitConfig, *, scaling: str = "blocks", log=quiet,
                    log_dir: Path | None = None) -> FitOutcome:
    """A second-order SEDS from state demos; with several candidates, the one whose rollouts
    reproduce the demos best (:func:`rollout_score`), not the one of lowest objective.

    The candidates are every EM seed ``config.seed + s`` (``s < config.n_starts``) at every
    velocity scale of ``config.velocity_scales``, each one :func:`fit_states`.  The objective says
    little about the rollouts here: on 18 random loop tasks the lowest-objective start of 3
    made the loop and arrived in time on the same 14 tasks as one start.  Measured with
    SEDS-MSE on 20 other tasks (seeds 40-59): one fit at scale 8 succeeded on 9, at 16 on 12;
    the best-scored of scales 4, 8 and 16 on 16 (17 had a successful candidate); of those
    three at EM seeds 0 and 1, on 17 (of 18).  More candidates of poorer scales (1, 2, 32)
    lowered it: the score then picks a wrong one more often.  With the lateness term
    (:func:`rollout_score`), the best-scored of the five default scales made 27 of 33 dev
    tasks (seeds 0-32) against 24 without it (28 had a successful candidate).

    Parameters
    ----------
    demos : Demos
        State demos (``[x; v]``, data ``[v; a]``).
    config : FitConfig
        ``order = 2``; ``velocity_scales``: ``s_v`` over the RMS speed, per candidate.
    scaling, log, log_dir
        As :func:`fit_states`; ``"joint"`` has no velocity scale, so one candidate per seed.

    Returns
    -------
    FitOutcome
        The chosen candidate's; with more than one, ``result.info["start_selection"]`` has
        every candidate's seed, velocity scale, score and status, and the chosen one.
    """
    if not is_state_demos(demos):
        raise InputError("Expected state demos ([x; v], data.states.state_demos) for an order-2 fit")
    one = config.replace(n_starts=1)
    scales = config.velocity_scales if scaling == "blocks" else config.velocity_scales[:1]
    candidates = [(config.seed + s, c) for c in scales for s in range(config.n_starts)]
    if len(candidates) == 1:
        return fit_states(demos.X, demos.Xd, demos.target, one, scaling=scaling, log=log,
                          log_dir=log_dir, velocity_scale=scales[0])
    best, record = None, []
    for seed, scale in candidates:
        outcome = fit_states(demos.X, demos.Xd, demos.target, one.replace(seed=seed),
                             scaling=scaling, log=log, log_dir=log_dir, velocity_scale=scale)
        score = rollout_score(outcome.result.model, demos)["score"]
        record.append({"seed": seed, "velocity_scale": scale, "score": score,
                       "status": outcome.result.status})
        log(f"order-2 candidate {len(record)}/{len(candidates)} (EM seed {seed}, velocity scale "
            f"{scale:g}): rollout score {score:.4g}")
        if best is None or score < best[0]:
            best = (score, outcome, record[-1])
    _, outcome, chosen = best
    info = dict(outcome.result.info or {},
                start_selection={"by": "rollouts", "candidates": record, "chosen": chosen})
    outcome.result = dataclasses.replace(outcome.result, info=info)
    return outcome
