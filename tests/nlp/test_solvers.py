"""The solvers of an NLP: built once, their structured Hessians, their progress lines."""

import warnings

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError, SolverWarning
from seds_casadi.data.synthetic import synthetic_linear, synthetic_nonlinear
from seds_casadi.fit.initial import fit_em, stabilize
from seds_casadi.fit.solve import solve
from seds_casadi.nlp.problem import build_problem
from seds_casadi.nlp.settings import DEFAULT_MARGIN
from tests.fit.test_solve import A_TRUE, NOISE, STARTS, TARGET, _guess
from tests.tolerances import TOL_STAT


@pytest.fixture(scope="module")
def linear_demos():
    return synthetic_linear(A_TRUE, TARGET, STARTS, dt=0.01, n_steps=100, noise=NOISE)


def test_problem_is_reused_without_rebuilding(linear_demos):
    d = linear_demos
    pb = build_problem(2, 2, d.X.shape[0], objective="mse")
    assert pb.solver("ipopt") is pb.solver("ipopt")
    r1 = solve(d.X, d.Xd, d.target, _guess(d, 2, seed=0), objective="mse", problem=pb)
    # new data of the same size (other noise) and a new guess: same built solver
    other = synthetic_linear(A_TRUE * 1.5, TARGET, STARTS, n_steps=100, noise=0.02,
                             random_state=4)
    r2 = solve(other.X, other.Xd, other.target, _guess(other, 2, seed=1), objective="mse",
               problem=pb)
    assert r2.timings["build_s"] == 0.0 and r1.status == r2.status == "optimal"
    truth = (other.X - TARGET) @ (1.5 * A_TRUE).T  # fitted to the new data, not the old
    err = np.linalg.norm(r2.model.velocity(other.X) - truth) / np.linalg.norm(truth)
    assert err < TOL_STAT
    with pytest.raises(InputError, match="Expected a problem for"):
        solve(d.X, d.Xd, d.target, _guess(d, 2), objective="likelihood", problem=pb)


def test_long_solve_logs_a_progress_line_about_every_interval(monkeypatch):
    """One line per PROGRESS_INTERVAL_S (shortened here so that the test does not depend on
    how fast a solve is), not one an iteration."""
    import time

    from seds_casadi import load_lasa, protocol_p1
    from seds_casadi.nlp import solvers

    interval = 0.05
    monkeypatch.setattr(solvers, "PROGRESS_INTERVAL_S", interval)
    demos = protocol_p1(load_lasa("Sine"))
    em = fit_em(demos.X, demos.Xd, 6, attractor=demos.target, random_state=0)
    guess = stabilize(em, demos.target, margin=DEFAULT_MARGIN)
    lines = []
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverWarning)
        res = solve(demos.X, demos.Xd, demos.target, guess, objective="mse", log=lines.append,
                    solver_options={"max_iter": 60})
    elapsed = time.perf_counter() - t0
    assert lines and all("iteration" in ln and "objective" in ln and "violation" in ln for ln in lines)
    assert len(lines) <= elapsed / interval + 1
    assert len(lines) < res.iterations  # fewer lines than iterations


@pytest.mark.parametrize("objective", ["likelihood", "mse"])
def test_ipopt_calls_the_supplied_structured_hessian(objective):
    """The solver is given ``hess_lag`` and calls it (CasADi's own counter), so the exact
    structured Hessian, not an approximation, drives the default solve."""
    demos = synthetic_nonlinear(np.array([[2.0, 1.0], [-1.5, 2.0]]), dt=0.02, n_steps=40,
                                noise=0.01, random_state=2)
    from seds_casadi.nlp.problem import build_problem

    pb = build_problem(2, 2, demos.n_samples, objective=objective)
    res = solve(demos.X, demos.Xd, demos.target, _guess(demos, 2), objective=objective,
                problem=pb)
    built = pb.solver("ipopt")
    assert built.options["hess_lag"] is pb.hess_lag
    assert built.options["grad_f"] is pb.grad_f and pb.grad_f is not None
    assert res.timings["n_call_nlp_grad_f"] > 0
    assert res.timings["n_call_nlp_hess_l"] > 0
    assert res.timings["n_call_nlp_hess_l"] >= res.iterations - 1


def test_every_solver_status_maps_to_one_of_the_project_statuses():
    from seds_casadi.core.status import STATUSES
    from seds_casadi.nlp.solvers import STATUS_TABLE, map_status

    assert set(STATUS_TABLE.values()) <= set(STATUSES)
    assert map_status("Solve_Succeeded") == "optimal"
    assert map_status("Solved_To_Acceptable_Level") == "optimal_inaccurate"
    assert map_status("Maximum_Iterations_Exceeded") == "user_limit"
    assert map_status("Infeasible_Problem_Detected") == "infeasible"
    assert map_status("Something_New") == "solver_error"
    assert map_status("Something_New", "SOLVER_RET_LIMITED") == "user_limit"  # CasADi's unified status


def test_recorder_keeps_the_lowest_iterate_with_every_minor_above_half_its_floor():
    """The callback's record: an iterate with a lower objective but a minor below delta / 2 is
    not kept; buffers (as CasADi hands them) and arrays give the same record."""
    from seds_casadi.nlp.solvers import IterationRecorder

    rec = IterationRecorder(2, 1, 0, np.array([1.0]), np.array([np.inf]), np.array([True]))
    x = np.array([1.0, 2.0])
    rec.record(x, 3.0, np.array([0.6]))
    rec.record(x + 1, 1.0, np.array([0.4]))  # lower, but the minor is below 0.5
    out = np.ones(1)
    assert rec.eval_buffer([memoryview(x + 2), memoryview(np.array([2.0])),
                            memoryview(np.array([0.9])), None, None, None], [memoryview(out)]) == 0
    assert out[0] == 0.0 and rec.count == 3
    assert rec.best_f == 2.0 and rec.best_iter == 2 and np.array_equal(rec.best_x, x + 2)
