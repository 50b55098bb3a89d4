"""Rollouts: Euler and solve_ivp, convergence, divergence, the counterexample, GMRField."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.model.zoo import counterexample
from seds_casadi.simulate.rollout import rollout


def linear(A):
    A = np.asarray(A, float)
    return lambda X: X @ A.T


def test_euler_matches_exponential_decay():
    starts = np.array([[1.0, 0.0], [0.0, -2.0]])
    dt = 1e-3
    res = rollout(linear(-np.eye(2)), starts, attractor=np.zeros(2), dt=dt, max_time=20.0, tol=1e-3)
    assert res.converged.all() and not res.diverged.any()
    assert np.all(res.final_distance <= 1e-3)
    for path, t, x0 in zip(res.trajectories, res.times, starts, strict=True):
        # Euler's global error on xdot = -x is O(dt) (here ~ dt * t e^-t <= dt / e per unit |x0|)
        exact = np.exp(-t)[:, None] * x0
        assert np.max(np.abs(path - exact)) < dt * np.linalg.norm(x0)


def test_unstable_field_diverges():
    res = rollout(linear(np.eye(2)), np.array([[1.0, 0.5]]), attractor=np.zeros(2), dt=1e-2,
                  max_time=100.0, divergence_factor=1e3)
    assert res.diverged.all() and not res.converged.any()
    assert res.final_distance[0] > 1e3 * np.hypot(1.0, 0.5)


@pytest.mark.parametrize("method", ["euler", "solve_ivp"])
def test_counterexample_on_and_off_the_line(method):
    model = counterexample()
    on = np.array([[2.0, 2.0], [-3.0, -3.0], [0.5, 0.5]])
    off = on + np.array([[0.1, -0.1], [-0.05, 0.05], [0.0, 0.01]])
    res_on = rollout(model, on, attractor=np.zeros(2), dt=1e-3, max_time=10.0, tol=1e-3,
                     method=method)
    res_off = rollout(model, off, attractor=np.zeros(2), dt=1e-3, max_time=10.0, tol=1e-3,
                      method=method)
    assert res_on.converged.all()
    assert res_off.diverged.all() and not res_off.converged.any()


def test_stalled_rollout_is_neither_converged_nor_diverged():
    # xdot = -(x - 1): a spurious equilibrium at 1 for a target at 0
    res = rollout(lambda X: -(X - 1.0), np.array([[3.0]]), attractor=np.zeros(1), dt=1e-2,
                  max_time=30.0)
    assert res.stalled.all()
    assert abs(res.end_points[0, 0] - 1.0) < 1e-6


def test_moving_target_and_perturbation_hooks():
    f = linear(-np.eye(1))
    start = np.array([[-1.0]])
    # the field's equilibrium follows the target, which moves from 0 to 2 during t in [0, 1]
    moved = rollout(f, start, attractor=lambda t: np.array([2.0 * min(t, 1.0)]), dt=1e-2,
                    max_time=30.0, tol=1e-3)
    assert moved.converged.all() and abs(moved.end_points[0, 0] - 2.0) < 1e-3
    pushed = rollout(f, np.array([[1.0]]), attractor=np.zeros(1), dt=1e-2, max_time=30.0,
                     perturbation=lambda t, X: np.full_like(X, 0.5))
    # xdot = -x + 0.5 settles at 0.5, never within tol of 0
    assert pushed.stalled.all() and abs(pushed.end_points[0, 0] - 0.5) < 1e-3


def test_input_errors():
    f = linear(-np.eye(2))
    with pytest.raises(InputError, match=r"starts with shape \(n_starts, n_dims\), got \(2,\)"):
        rollout(f, [1.0, 2.0], attractor=np.zeros(2))
    with pytest.raises(InputError, match="method 'euler' or 'solve_ivp', got 'rk4'"):
        rollout(f, [[1.0, 2.0]], attractor=np.zeros(2), method="rk4")
    with pytest.raises(InputError, match=r"attractor with shape \(2,\), got \(3,\)"):
        rollout(f, [[1.0, 2.0]], attractor=np.zeros(3))
    with pytest.raises(InputError, match="dt > 0, got -1"):
        rollout(f, [[1.0, 2.0]], attractor=np.zeros(2), dt=-1.0)


def test_budgeted_settings_keep_the_horizon_within_the_step_budget():
    from seds_casadi.simulate.rollout import auto_settings, budgeted_settings

    def field(X):
        return -np.asarray(X)

    starts, target = np.array([[1.0, 2.0]]), np.zeros(2)
    dt_auto, t_auto = auto_settings(field, starts, target)
    assert budgeted_settings(field, starts, target, None, 10**9) == (dt_auto, t_auto)
    dt, horizon = budgeted_settings(field, starts, target, 500.0, 100)
    assert horizon == 500.0 and dt == 5.0  # widened: 500 / 100 steps
