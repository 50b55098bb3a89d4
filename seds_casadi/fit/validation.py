"""Selection by validation: ``K`` and the metric ``P`` chosen by how the model's rollouts
reproduce demos left out of its fit, not by its objective or BIC.

The plan (:func:`validation_folds`, :func:`validation_candidates`, :func:`best_candidate`) is
pure; :func:`select_by_validation` runs it. Each candidate is fitted on the demos of a fold
but one and scored on that one by :func:`~seds_casadi.verification.reproduction.
reproduction_check` (rollout from the left-out demo's start): its DTW per point relative to
the data extent, plus 1 when the rollout does not reach the target in time.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..core.exceptions import InputError
from ..core.log import quiet
from ..data.demos import Demos
from ..verification.certificate import data_box, extent_radius
from ..verification.reproduction import reproduction_check
from .config import FitConfig

SELECTIONS = ("bic", "validation")
"""``[model] select``: ``K`` by BIC (eq. 22), or ``K`` and ``P`` by validation on left-out demos."""
VALIDATION_FOLDS = 2
"""Left-out demos (one per fold), spread over the demos."""
VALIDATION_MAX_KS = 3
"""At most this many ``K`` of the range are tried, evenly spread (each costs a fit per fold
and metric)."""
VALIDATION_METRICS = ("identity", "learned")
"""The metrics tried when ``lyapunov = "auto"``."""


def validation_folds(n_demos: int, n_folds: int = VALIDATION_FOLDS) -> list[tuple[tuple, tuple]]:
    """``(fit demos, left-out demos)`` per fold: one demo left out, spread over the demos.

    Parameters
    ----------
    n_demos : int
    n_folds : int
        At most this many folds (one per left-out demo).

    >>> validation_folds(4)
    [((1, 2, 3), (0,)), ((0, 1, 2), (3,))]
    """
    if n_demos < 2:
        raise InputError(f"Expected at least 2 demos for select = 'validation' (one is left out "
                         f"of each fit), got {n_demos}")
    held = sorted({int(round(x)) for x in np.linspace(0, n_demos - 1, min(n_folds, n_demos))})
    return [(tuple(i for i in range(n_demos) if i != h), (h,)) for h in held]


def validation_ks(k_range: tuple, n_max: int = VALIDATION_MAX_KS) -> list[int]:
    """At most ``n_max`` values of the inclusive ``k_range``, evenly spread, ends included.

    Parameters
    ----------
    k_range : tuple (k_min, k_max)
    n_max : int

    >>> validation_ks((4, 8))
    [4, 6, 8]
    """
    lo, hi = k_range
    return sorted({int(round(x)) for x in np.linspace(lo, hi, min(n_max, hi - lo + 1))})


def validation_candidates(config: FitConfig) -> list[FitConfig]:
    """The fixed-``K`` configs to compare: the ``K`` of the range times the metrics."""
    ks = [config.n_components] if config.k_range is None else validation_ks(config.k_range)
    metrics = VALIDATION_METRICS if config.lyapunov == "auto" else (config.lyapunov,)
    return [config.replace(n_components=k, k_range=None, lyapunov=m, select="bic", n_jobs=1)
            for k in ks for m in metrics]


def best_candidate(scores: list[float]) -> int:
    """The index of the lowest finite score (the first on ties); 0 if none is finite."""
    finite = [(s, i) for i, s in enumerate(scores) if np.isfinite(s)]
    return min(finite)[1] if finite else 0


def fold_score(model, left_out: Demos, length: float) -> float:
    """How poorly ``model`` reproduces the left-out demos: mean DTW per point over ``length``,
    plus 1 per demo not reached in time."""
    check = reproduction_check(model.velocity, left_out, model.attractor, length, n_perturbed=0)
    return float(np.mean([r["dtw_rel"] + (0.0 if r["reached"] else 1.0) for r in check["demos"]]))


def _score(candidate: FitConfig, demos: Demos, folds, length: float, fit) -> tuple[float, list]:
    per_fold = []
    for train_idx, test_idx in folds:
        train = demos.select(train_idx)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                outcome = fit(train.X, train.Xd, train.target, candidate)
        except Exception as exc:  # noqa: BLE001 - a candidate that cannot be fitted is not chosen
            if isinstance(exc, (KeyboardInterrupt, MemoryError)):
                raise
            per_fold.append(None)
            continue
        per_fold.append(fold_score(outcome.result.model, demos.select(test_idx), length))
    finite = [s for s in per_fold if s is not None]
    score = float(np.mean(finite)) if len(finite) == len(per_fold) else float("inf")
    return score, per_fold


def select_by_validation(demos: Demos, config: FitConfig, fit, log=quiet) -> tuple[FitConfig, dict]:
    """The candidate config whose rollouts reproduce left-out demos best.

    Parameters
    ----------
    demos : Demos
        All the demos (states at order 2).
    config : FitConfig
        With ``select = "validation"``.
    fit : callable
        ``fit(X, Xd, attractor, config) -> FitOutcome`` (:func:`~seds_casadi.fit.learn.learn`).
    log : callable
        Gets a line per candidate.

    Returns
    -------
    chosen : FitConfig
        A fixed ``K`` and metric, to fit on all the demos.
    curve : dict
        ``folds`` and per candidate ``K``, ``lyapunov``, ``score`` and ``fold_scores``: what
        solve.json and the report show.
    """
    folds = validation_folds(len(demos.demos))
    lo, hi = data_box(None, demos, demos.target)
    length = extent_radius(lo, hi, demos.target)
    candidates = validation_candidates(config)
    rows = []
    for i, candidate in enumerate(candidates):
        score, per_fold = _score(candidate, demos, folds, length, fit)
        rows.append({"K": candidate.n_components, "lyapunov": candidate.lyapunov, "score": score,
                     "fold_scores": per_fold})
        log(f"validation {i + 1}/{len(candidates)}: K={candidate.n_components} "
            f"P {candidate.lyapunov}: score {score:.4g}")
    best = best_candidate([r["score"] for r in rows])
    log(f"validation chose K={rows[best]['K']}, P {rows[best]['lyapunov']}")
    curve = {"folds": [{"fit": list(f), "left_out": list(t)} for f, t in folds], "candidates": rows,
             "chosen": best, "score": "mean over folds of DTW per point / L of the rollout from the "
                                    "left-out demo's start, + 1 if it does not reach the target"}
    return candidates[best], curve
