"""The implicit integrators: solve_ivp rollouts and extend."""

import numpy as np

from seds_casadi.simulate.ivp import extend
from seds_casadi.simulate.rollout import rollout
from tests.simulate.test_rollout import linear
from tests.tolerances import TOL_SOLVER


def test_solve_ivp_on_stiff_system_converges():
    A = np.diag([-1.0, -1000.0])
    res = rollout(linear(A), np.array([[1.0, 1.0]]), attractor=np.zeros(2), method="solve_ivp",
                  dt=1e-2, max_time=50.0, tol=1e-4)
    assert res.converged.all()
    path, t = res.trajectories[0], res.times[0]
    # the slow mode dominates: x1(t) = e^-t (solver tolerance rtol 1e-6)
    assert abs(path[-1, 0] - np.exp(-t[-1])) < 1e3 * TOL_SOLVER
    assert res.method == "solve_ivp:BDF"


def test_extend_finishes_slow_convergence():
    A = np.diag([-0.01, -0.02])
    res = rollout(linear(A), np.array([[1.0, 1.0]]), attractor=np.zeros(2), dt=1e-2, max_time=5.0,
                  tol=1e-2)
    assert res.stalled.all()
    more = extend(linear(A), res, np.zeros(2), 2000.0)
    assert more.converged.all()
    assert more.trajectories[0].shape[0] > res.trajectories[0].shape[0]
