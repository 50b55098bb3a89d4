"""fit_rollout(): certified refinements, no worse rollouts, the start's K / P / encoding, refusals."""

import warnings

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError, SolverWarning
from seds_casadi.data.demos import Demo, Demos
from seds_casadi.data.synthetic import synthetic_nonlinear
from seds_casadi.fit.initial import fit_em, project
from seds_casadi.fit.result import SolveResult
from seds_casadi.fit.rollout_fit import fit_rollout
from seds_casadi.fit.solve import solve
from seds_casadi.model.zoo import counterexample
from seds_casadi.nlp.settings import DEFAULT_MARGIN
from seds_casadi.nlp.shooting import numpy_rollout, shooting_windows
from seds_casadi.verification.measures import dtw_distance
from seds_casadi.verification.verify import verify

SUBSAMPLE, HORIZON = 4, 5  # 100-sample demos: 25 grid points, 5 windows each


@pytest.fixture(scope="module")
def demos():
    return synthetic_nonlinear([[4.0, 3.0], [-3.0, 4.0], [1.0, -4.5]], dt=0.02, n_steps=100,
                               noise=0.05)


@pytest.fixture(scope="module")
def start(demos):
    """An MSE optimum at K = 3: a real refinement start."""
    em = fit_em(demos.X, demos.Xd, 3, attractor=demos.target, random_state=0)
    guess = project(em, demos.X, demos.Xd, demos.target, DEFAULT_MARGIN, headroom=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverWarning)
        return solve(demos.X, demos.Xd, demos.target, guess, objective="mse").model


@pytest.fixture(scope="module")
def refined(demos, start):
    return fit_rollout(demos, start, subsample=SUBSAMPLE, horizon=HORIZON, stride=HORIZON)


def windowed_error(model, demos) -> float:
    """The rollout term in user units, from numpy rollouts of ``GMM.velocity`` alone."""
    windows = shooting_windows([d.positions for d in demos.demos], [d.times for d in demos.demos],
                               SUBSAMPLE, HORIZON, HORIZON)
    total = 0.0
    for x0, steps, targets, weights in zip(*windows, strict=True):
        X = numpy_rollout(model, x0, np.r_[0.0, np.cumsum(steps)], "rk4")[1:]
        total += float(np.sum(weights * np.sum((X - targets) ** 2, axis=1)))
    return total


def test_refinement_is_a_certified_solve_result(refined, start):
    assert isinstance(refined, SolveResult)
    assert refined.status == "optimal" and refined.info["returned_iterate"] == "final"
    assert verify(refined.model, margin=DEFAULT_MARGIN, rollouts=False,
                  n_vdot_samples=2000).certified
    assert refined.model.n_components == start.n_components
    assert refined.objective_value < refined.initial_objective_value == pytest.approx(2.0)


def reproduction_dtw(model, demos) -> float:
    """Mean DTW distance between each demo and the RK4 rollout from its start at its times."""
    return float(np.mean([dtw_distance(numpy_rollout(model, d.positions[0], d.times), d.positions)
                          for d in demos.demos]))


def test_training_rollouts_are_no_worse_than_the_start(refined, start, demos):
    before, after = windowed_error(start, demos), windowed_error(refined.model, demos)
    assert after < before
    r = refined.info["rollout"]
    assert r["rms"] < r["rms_start"]
    # the reported RMS is this error, computed in the NLP's scaled units (tolerance: the
    # two sums differ in order and in the scaling round trip)
    assert r["rms"] == pytest.approx(np.sqrt(after), rel=1e-6)
    # whole reproductions from the demos' starts: the guard's DTW, recomputed here
    dtw0, dtw1 = reproduction_dtw(start, demos), reproduction_dtw(refined.model, demos)
    assert dtw1 <= dtw0
    assert refined.info["reproduction"]["dtw"] == pytest.approx(dtw1, rel=1e-9)
    assert refined.info["reproduction"]["reached"] >= refined.info["reproduction"]["reached_start"]


def test_gating_is_held_and_only_the_linear_systems_move(refined, start):
    d = start.n_dims
    assert np.allclose(refined.model.priors, start.priors, rtol=1e-9)
    assert np.allclose(refined.model.means[:, :d], start.means[:, :d], atol=1e-9)
    assert np.allclose(refined.model.covariances[:, :d, :d], start.covariances[:, :d, :d],
                       rtol=1e-9, atol=1e-12)
    assert not np.allclose(refined.model.linear_systems()[0], start.linear_systems()[0])


def test_a_learned_metric_is_kept(demos):
    P = np.array([[1.4, 0.3], [0.3, 0.6]])
    em = fit_em(demos.X, demos.Xd, 2, attractor=demos.target, random_state=1)
    start = project(em, demos.X, demos.Xd, demos.target, DEFAULT_MARGIN, P, headroom=0.05)
    res = fit_rollout(demos, start, subsample=SUBSAMPLE, horizon=HORIZON, stride=HORIZON)
    assert np.allclose(res.model.metric, start.metric)
    assert res.info["p_role"] == "fixed"
    assert verify(res.model, margin=DEFAULT_MARGIN, rollouts=False, n_vdot_samples=2000).certified
    assert windowed_error(res.model, demos) <= windowed_error(start, demos)
    assert reproduction_dtw(res.model, demos) <= reproduction_dtw(start, demos)


def test_no_improvement_returns_the_start(demos, start):
    with pytest.warns(SolverWarning, match="start"):
        res = fit_rollout(demos, start, subsample=SUBSAMPLE, horizon=HORIZON, stride=HORIZON,
                          solver_options={"max_iter": 0})
    assert res.info["returned_iterate"] == "start" and res.returned_best_feasible
    assert np.array_equal(res.model.means, start.means)
    assert res.objective_value == pytest.approx(res.initial_objective_value)


def _with(demos, i, **change):
    """``demos`` as (positions, velocities, times) tuples, demo ``i`` changed."""
    rows = [[d.positions, d.velocities, d.times] for d in demos.demos]
    for key, value in change.items():
        rows[i][("positions", "velocities", "times").index(key)] = value
    return [tuple(r) for r in rows]


@pytest.mark.parametrize("change,message", [
    ({"positions": np.zeros((1, 2)), "velocities": np.zeros((1, 2)), "times": np.zeros(1)},
     "demo 1: expected at least 2 samples"),
    ({"times": np.r_[0.0, 0.1, 0.1, np.arange(3, 100) * 0.02]}, "demo 1: expected strictly increasing"),
    ({"times": None}, "demo 1: expected time stamps"),
    ({"times": np.arange(99) * 0.02}, "demo 1: expected positions and velocities"),
    ({"positions": np.full((100, 2), np.nan)}, "demo 1: Expected finite values in positions"),
])
def test_bad_demos_are_refused_naming_the_demo(demos, start, change, message):
    with pytest.raises(InputError, match=message):
        fit_rollout(_with(demos, 1, **change), start)


def test_bad_start_and_options_are_refused(demos, start):
    with pytest.raises(InputError, match="certified for margin"):
        fit_rollout(Demos(demos.demos, np.zeros(2)), counterexample())
    with pytest.raises(InputError, match="certified for margin 100"):
        fit_rollout(demos, start, margin=100.0)
    with pytest.raises(InputError, match="target"):
        fit_rollout(Demos(demos.demos, np.ones(2)), start)
    with pytest.raises(InputError, match="subsample"):
        fit_rollout(demos, start, subsample=0)
    with pytest.raises(InputError, match="integrator"):
        fit_rollout(demos, start, integrator="rk45")
    with pytest.raises(InputError, match="non-empty sequence"):
        fit_rollout([], start)


def test_demo_objects_and_tuples_give_the_same_fit(demos, start, refined):
    as_list = list(demos.demos)
    assert isinstance(as_list[0], Demo)
    res = fit_rollout(as_list, start, subsample=SUBSAMPLE, horizon=HORIZON, stride=HORIZON)
    assert res.objective_value == pytest.approx(refined.objective_value, rel=1e-9)
