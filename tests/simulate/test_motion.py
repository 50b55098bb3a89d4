"""Rollouts as a controller sees them: moving targets, pushes, disturbances, a velocity limit,
stopping rules, and the moving-target metrics."""


import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.model.zoo import random_certified
from seds_casadi.simulate.motion import Push, TargetPath, load_target_path, parse_push
from seds_casadi.simulate.rollout import rollout
from seds_casadi.verification.measures import final_distance, settling_time, tracking_error
from tests.tolerances import TOL_EXACT

METHODS = ("euler", "solve_ivp")
RATE = 2.0  # the linear test field f(x) = -RATE (x - x*)


def linear(X):
    return -RATE * np.asarray(X)


@pytest.fixture(scope="module")
def model():
    return random_certified(3, 2, seed=1)


@pytest.mark.parametrize("method", METHODS)
def test_moving_target_is_reached(model, method):
    """The field is translated with a sampled target path; judged after the target stops."""
    path = TargetPath([0.0, 2.0, 4.0], [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    starts = np.array([[4.0, 3.0], [-3.0, 2.0], [1.0, -2.0]])
    res = rollout(model, starts, attractor=path, method=method)
    assert res.settle_time == 4.0
    assert res.converged.all() and not res.diverged.any()
    # the bound: the rollout's own convergence radius tol (1e-3 of the largest start distance)
    for traj, t, tg in zip(res.trajectories, res.times, res.targets, strict=True):
        assert t[-1] >= res.settle_time
        assert np.allclose(tg[-1], [2.0, 0.0], atol=TOL_EXACT)
        assert final_distance(traj, tg) <= res.tol * (1 + 1e-9)
        assert np.linalg.norm(traj[-1] - [2.0, 0.0]) <= res.tol * (1 + 1e-9)


def test_field_is_translated_from_the_models_own_attractor():
    """f(x - x*(t) + x*_0): a target path that starts away from the model's attractor is still
    the equilibrium, for a fixed-in-time path (one sample)."""
    m = random_certified(2, 2, seed=3, attractor=[1.0, -1.0])
    res = rollout(m, [[3.0, 3.0]], attractor=TargetPath([0.0], [[-2.0, 4.0]]))
    assert res.converged.all()
    assert np.linalg.norm(res.end_points[0] - [-2.0, 4.0]) <= res.tol * (1 + 1e-9)


def _ramp(t):  # moves at unit speed along x1 until t = 5, then stays
    return np.array([min(t, 5.0), 0.0])


@pytest.mark.parametrize("feed_forward", [False, True])
def test_lag_behind_a_moving_target_and_feed_forward(feed_forward):
    """Without feed-forward the translated field lags a steadily moving target by speed / rate
    (0.5 here); with it, the lag goes; either way it converges once the target stops."""
    res = rollout(linear, [[0.0, 0.0]], attractor=_ramp, settle_time=5.0, dt=1e-3, max_time=12.0,
                  feed_forward=feed_forward)
    t, err = res.times[0], tracking_error(res.trajectories[0], res.targets[0])
    lag = err[np.searchsorted(t, 4.9)]  # steady state: e^{-RATE * 4.9} of the transient is left
    if feed_forward:
        assert lag < 1e-2
    else:
        assert abs(lag - 1.0 / RATE) < 1e-2  # Euler at dt = 1e-3: O(dt) off the exact 0.5
    assert res.converged.all() and t[-1] >= 5.0


@pytest.mark.parametrize("method", METHODS)
def test_rollout_converges_after_pushes(model, method):
    pushes = [Push(1.0, np.array([2.0, -1.0])), (2.5, [0.0, 3.0])]
    starts = np.array([[4.0, 3.0], [0.0, 0.0]])  # the second starts at the target
    res = rollout(model, starts, attractor=np.zeros(2), pushes=pushes, method=method)
    assert res.settle_time == 2.5
    assert res.converged.all()
    for traj, t in zip(res.trajectories, res.times, strict=True):
        same = np.flatnonzero(np.diff(t) == 0)  # a push: two rows at one time
        assert len(same) == 2
        assert np.allclose(traj[same[0] + 1] - traj[same[0]], [2.0, -1.0], atol=TOL_EXACT)
        assert np.allclose(traj[same[1] + 1] - traj[same[1]], [0.0, 3.0], atol=TOL_EXACT)
        assert t[-1] > 2.5 and np.linalg.norm(traj[-1]) <= res.tol * (1 + 1e-9)


@pytest.mark.parametrize("method", METHODS)
def test_velocity_limit(model, method):
    res = rollout(model, [[4.0, 3.0]], attractor=np.zeros(2), max_speed=0.5, method=method)
    free = rollout(model, [[4.0, 3.0]], attractor=np.zeros(2), method=method)
    traj, t = res.trajectories[0], res.times[0]
    speed = np.linalg.norm(np.diff(traj, axis=0), axis=1) / np.diff(t)
    assert speed.max() <= 0.5 * (1 + 1e-4)  # solve_ivp's interpolated steps: rtol 1e-6 away
    assert res.converged.all() and t[-1] > free.times[0][-1]


def test_velocity_disturbance_and_horizon_stop():
    """A constant disturbance w moves the equilibrium of -RATE x to w / RATE; with
    stop="horizon" the rollout runs to max_time and is judged there (not converged)."""
    w = np.array([0.4, -0.2])
    res = rollout(linear, [[1.0, 1.0]], attractor=np.zeros(2), dt=1e-2, max_time=10.0,
                  perturbation=lambda t, X: np.broadcast_to(w, X.shape), stop="horizon")
    assert res.times[0][-1] >= 10.0
    assert np.allclose(res.end_points[0], w / RATE, atol=1e-6)
    assert not res.converged[0] and not res.diverged[0]


def test_settling_time_and_tracking_error():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    traj = np.array([[0.0], [0.05], [0.5], [0.05], [0.01]])
    target = np.zeros((5, 1))
    assert np.allclose(tracking_error(traj, target), [0, 0.05, 0.5, 0.05, 0.01])
    assert settling_time(t, traj, target, tol=0.1) == 3.0
    assert settling_time(t, traj, target, tol=0.1, after=3.5) == 4.0
    assert settling_time(t, traj, [0.0], tol=0.001) == np.inf
    assert final_distance(traj, target) == pytest.approx(0.01)
    with pytest.raises(InputError, match="like the trajectory"):
        tracking_error(traj, np.zeros((4, 1)))


def test_target_path_and_command_line_forms(tmp_path):
    path = TargetPath([0.0, 2.0], [[0.0, 0.0], [2.0, 4.0]])
    assert np.allclose(path(1.0), [1.0, 2.0]) and np.allclose(path(9.0), [2.0, 4.0])
    assert np.allclose(path(-1.0), [0.0, 0.0])
    with pytest.raises(InputError, match="strictly increasing"):
        TargetPath([0.0, 0.0], [[0.0], [1.0]])
    push = parse_push("1.5:0.1,-0.2", 2)
    assert push.time == 1.5 and np.allclose(push.jump, [0.1, -0.2])
    for bad in ("1.5", "x:1,2", "1:1", "-1:1,2"):
        with pytest.raises(InputError, match="--push"):
            parse_push(bad, 2)
    good = tmp_path / "path.csv"
    good.write_text("t,x1,x2\n0,0,0\n1,1,2\n")
    assert np.allclose(load_target_path(good, 2)(0.5), [0.5, 1.0])
    for text, match in (("t,x1\n0,0\n", "header t,x1,x2"), ("t,x1,x2\n0,0\n", "line 2"),
                        ("t,x1,x2\n0,a,0\n", "numbers"), ("t,x1,x2\n", "at least one row"),
                        ("t,x1,x2\n1,0,0\n0,0,0\n", "strictly increasing")):
        good.write_text(text)
        with pytest.raises(InputError, match=match):
            load_target_path(good, 2)


def test_rollout_rejects_bad_settings(model):
    for kwargs, match in (({"stop": "never"}, "stop"), ({"max_speed": 0.0}, "max_speed"),
                          ({"settle_time": -1.0}, "settle_time"),
                          ({"pushes": [(1.0, [1.0])]}, "pushes"),
                          ({"pushes": [(5.0, [1.0, 0.0])], "max_time": 2.0}, "settle time")):
        with pytest.raises(InputError, match=match):
            rollout(model, [[1.0, 1.0]], attractor=np.zeros(2), **kwargs)






