"""Selection by validation: the pure plan, and a run on a small synthetic motion."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.synthetic import synthetic_linear
from seds_casadi.fit.config import FitConfig
from seds_casadi.fit.learn import learn
from seds_casadi.fit.validation import (
    best_candidate,
    validation_candidates,
    validation_folds,
    validation_ks,
)


def test_folds_leave_one_spread_demo_out_each():
    assert validation_folds(2) == [((1,), (0,)), ((0,), (1,))]
    assert validation_folds(7) == [((1, 2, 3, 4, 5, 6), (0,)), ((0, 1, 2, 3, 4, 5), (6,))]
    with pytest.raises(InputError, match="at least 2 demos"):
        validation_folds(1)


def test_ks_are_spread_over_the_range_with_its_ends():
    assert validation_ks((1, 10)) == [1, 6, 10]
    assert validation_ks((1, 10), n_max=4) == [1, 4, 7, 10]
    assert validation_ks((3, 4)) == [3, 4]
    assert validation_ks((5, 5)) == [5]


def test_candidates_cross_the_ks_with_the_metrics_only_for_auto():
    auto = validation_candidates(FitConfig(k_range=(2, 3), lyapunov="auto", select="validation"))
    assert [(c.n_components, c.lyapunov) for c in auto] == [
        (2, "identity"), (2, "learned"), (3, "identity"), (3, "learned")]
    assert all(c.k_range is None and c.select == "bic" for c in auto)
    fixed = validation_candidates(FitConfig(n_components=4, select="validation"))
    assert [(c.n_components, c.lyapunov) for c in fixed] == [(4, "identity")]


def test_best_candidate_is_the_lowest_finite_score():
    assert best_candidate([0.3, 0.1, np.inf, 0.1]) == 1
    assert best_candidate([np.inf, np.inf]) == 0


def test_validation_needs_demos():
    demos = synthetic_linear(-np.eye(2), [0.0, 0.0], [[1.0, 1.0], [-1.0, 0.5]], n_steps=60)
    with pytest.raises(InputError, match="Expected demos"):
        learn(demos.X, demos.Xd, demos.target, FitConfig(k_range=(1, 2), select="validation"))


def test_validation_chooses_and_records_its_curve():
    A = np.array([[-1.0, 2.0], [-2.0, -1.0]])
    demos = synthetic_linear(A, [0.0, 0.0], [[2.0, 1.0], [-1.5, 1.0], [0.5, -2.0]], n_steps=200)
    config = FitConfig(k_range=(1, 2), select="validation")
    outcome = learn(demos.X, demos.Xd, demos.target, config, demos=demos)
    curve = outcome.to_dict()["validation"]
    assert [c["K"] for c in curve["candidates"]] == [1, 2]
    assert len(curve["folds"]) == 2 and all(len(c["fold_scores"]) == 2 for c in curve["candidates"])
    chosen = curve["candidates"][curve["chosen"]]
    assert chosen["score"] == min(c["score"] for c in curve["candidates"])
    assert outcome.n_components == chosen["K"] and outcome.certified
    # a linear motion is reproduced by one component from the left-out starts
    assert chosen["score"] < 0.05
