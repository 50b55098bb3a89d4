"""solve(): recovery of a known linear DS, failure semantics, logs, reuse, properties."""

import json
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from seds_casadi.exceptions import InputError, SolverError
from seds_casadi.init import fit_em, stabilize
from seds_casadi.model import GMM
from seds_casadi.problem import build_problem
from seds_casadi.solve import DEFAULT_MARGIN, SolverWarning, map_status, solve
from seds_casadi.synthetic import synthetic_linear, synthetic_nonlinear
from seds_casadi.verify import verify
from tests.tolerances import TOL_SOLVER, TOL_STAT

# True system: lambda_max(A + A^T) = -2.79, far beyond DEFAULT_MARGIN (1e-3).
A_TRUE = np.array([[-2.0, 1.0], [-0.5, -1.5]])
TARGET = np.array([1.0, -2.0])
STARTS = [[3.0, 1.0], [-2.0, 2.0], [0.0, -4.0]]
NOISE = 0.01  # velocity noise std; T = 3 demos x 100 steps = 300 samples


@pytest.fixture(scope="module")
def linear_demos():
    return synthetic_linear(A_TRUE, TARGET, STARTS, dt=0.01, n_steps=100, noise=NOISE)


def _guess(demos, K, margin=DEFAULT_MARGIN, seed=0):
    return stabilize(fit_em(demos.X, demos.Xd, K, attractor=demos.target, random_state=seed),
                     margin=margin)


@pytest.mark.parametrize("objective", ["likelihood", "mse"])
def test_k1_recovers_linear_system(linear_demos, objective):
    d = linear_demos
    res = solve(d.X, d.Xd, d.target, _guess(d, 1), objective=objective)
    assert res.status == "optimal"
    A_hat = res.model.linear_systems()[0][0]
    assert np.linalg.norm(A_hat - A_TRUE) / np.linalg.norm(A_TRUE) < TOL_STAT
    assert verify(res.model, margin=DEFAULT_MARGIN, rollouts=False).certified


def test_logs_and_solve_json(linear_demos, tmp_path):
    d = linear_demos
    res = solve(d.X, d.Xd, d.target, _guess(d, 2), out_dir=tmp_path, seed=3)
    log = (tmp_path / "ipopt.log").read_text()
    assert "EXIT:" in log
    info = json.loads((tmp_path / "solve.json").read_text())
    assert info["status"] == res.status == "optimal"
    assert info["iterations"] == res.iterations > 0
    assert len(info["history"]) == res.iterations + 1
    assert {"objective", "inf_pr", "inf_du"} <= set(info["history"][0])
    assert info["timings"]["build_s"] > 0 and info["timings"]["solve_s"] > 0
    assert info["versions"]["casadi"] and info["info"]["seed"] == 3
    assert info["n_parameters"] == 2 * (1 + 2 * 2 * 3)
    # the default encoding is stable by construction: no minors to report
    assert res.info["encoding"] == "cholesky" and info["min_minor"] is None
    assert max(info["lambda_max"]) <= -res.margin * (1 - TOL_SOLVER)
    assert info["log_path"].endswith("ipopt.log")


def test_max_iter_one_is_user_limit_and_feasible(linear_demos, tmp_path):
    d = linear_demos
    guess = _guess(d, 2)
    with pytest.warns(SolverWarning, match="user_limit"):
        res = solve(d.X, d.Xd, d.target, guess, solver_options={"max_iter": 1}, out_dir=tmp_path)
    assert res.status == "user_limit" and res.raw_status == "Maximum_Iterations_Exceeded"
    assert res.returned_best_feasible
    assert res.objective_value <= res.initial_objective_value
    assert verify(res.model, margin=DEFAULT_MARGIN, rollouts=False).certified
    assert "EXIT:" in (tmp_path / "ipopt.log").read_text()
    with pytest.raises(SolverError, match="user_limit"):
        solve(d.X, d.Xd, d.target, guess, solver_options={"max_iter": 1}, strict=True)


def test_infeasible_initial_guess_is_rejected(linear_demos):
    d = linear_demos
    em = fit_em(d.X, d.Xd, 1, attractor=d.target)
    bad = GMM(em.priors, em.means, em.covariances, em.attractor)  # (a) fails for EM
    with pytest.raises(InputError, match="initial guess feasible"):
        solve(d.X, d.Xd, d.target, bad)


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


@pytest.mark.parametrize("solver", ["ipopt-lbfgs", "sqp"])
def test_other_solvers_return_certified_models(linear_demos, solver, tmp_path):
    d = linear_demos
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverWarning)
        res = solve(d.X, d.Xd, d.target, _guess(d, 2), objective="mse", solver=solver,
                    out_dir=tmp_path)
    assert res.status in ("optimal", "optimal_inaccurate", "user_limit")
    assert res.objective_value < res.initial_objective_value
    assert verify(res.model, margin=DEFAULT_MARGIN, rollouts=False).certified
    assert (tmp_path / ("ipopt.log" if solver.startswith("ipopt") else "sqp.log")).exists()


def test_direction_and_cholesky_encoding(linear_demos):
    d = linear_demos
    for objective, encoding in (("direction", "minors"), ("likelihood", "cholesky")):
        res = solve(d.X, d.Xd, d.target, _guess(d, 2), objective=objective, encoding=encoding)
        assert res.status == "optimal"
        assert res.objective_value < res.initial_objective_value
        assert verify(res.model, margin=DEFAULT_MARGIN, rollouts=False).certified


def test_status_table():
    assert map_status("Solve_Succeeded") == "optimal"
    assert map_status("Solved_To_Acceptable_Level") == "optimal_inaccurate"
    assert map_status("Maximum_Iterations_Exceeded") == "user_limit"
    assert map_status("Infeasible_Problem_Detected") == "infeasible"
    assert map_status("Something_New") == "solver_error"


# derandomize: CI runs the same examples every time (a random draw found the case below)
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          derandomize=True)
@given(seed=st.integers(0, 10_000), K=st.integers(1, 2),
       objective=st.sampled_from(["likelihood", "mse"]), nonlinear=st.booleans(),
       margin=st.sampled_from([1e-3, 0.05]))
def test_property_certified_and_improving(seed, K, objective, nonlinear, margin):
    _check_certified_and_improving(seed, K, objective, nonlinear, margin)


def test_mse_on_redundant_components_converges():
    """Two components on linear data: eq. 21 alone stalled here in a flat valley (500
    iterations, objective still decreasing); the density term gives it a minimum."""
    _check_certified_and_improving(366, 2, "mse", False, 1e-3)


def _check_certified_and_improving(seed, K, objective, nonlinear, margin):
    rng = np.random.default_rng(seed)
    starts = rng.uniform(-3, 3, size=(2, 2))
    starts[np.linalg.norm(starts, axis=1) < 0.5] += 1.0
    if nonlinear:
        demos = synthetic_nonlinear(starts, dt=0.02, n_steps=60, noise=0.01, random_state=seed)
    else:
        M = rng.standard_normal((2, 2))
        A = -(M @ M.T + 0.5 * np.eye(2)) + 0.5 * (M - M.T)
        demos = synthetic_linear(A, rng.standard_normal(2), starts, dt=0.02, n_steps=60,
                                 noise=0.01, random_state=seed)
    guess = _guess(demos, K, margin=margin, seed=seed)
    res = solve(demos.X, demos.Xd, demos.target, guess, objective=objective, margin=margin)
    assert verify(res.model, margin=margin, rollouts=False).certified
    # what the NLP minimises (for MSE: eq. 21 plus the density term), in scaled units
    assert res.info["objective_scaled"] <= res.info["initial_objective_scaled"]
    assert res.status == "optimal"
    assert res.info["objective_scaled"] < res.info["initial_objective_scaled"]


def test_sweep_survives_a_failing_start_and_says_so(monkeypatch):
    from seds_casadi import selection
    from seds_casadi.exceptions import InputError as _InputError

    demos = synthetic_nonlinear(np.array([[2.0, 1.0], [-1.5, 2.0]]), dt=0.02, n_steps=60,
                                noise=0.01, random_state=0)
    real = selection.initial_guess

    def failing(em, *args, **kwargs):
        if em.n_components == 2:
            raise _InputError("Initial guess has a stability minor 1.77e-17 below delta/2")
        return real(em, *args, **kwargs)

    monkeypatch.setattr(selection, "initial_guess", failing)
    out = selection.fit_seds(demos.X, demos.Xd, demos.target, k_range=(1, 3))
    assert set(out.failed_k) == {2} and "stability minor" in out.failed_k[2]
    assert set(out.bic) == {1, 3}
    assert "BIC chose among 2 of 3 K values" in out.bic_note
    record = out.to_dict()
    assert record["failed_k"]["2"] and record["bic_note"] == out.bic_note
    assert all(s.status != "failed" for s in out.starts)  # the starts of the K that were solved
    with pytest.raises(selection.StartsFailed, match="every start at K=2 failed"):
        selection.fit_seds(demos.X, demos.Xd, demos.target, n_components=2)


def test_too_many_components_refused_before_any_build():
    import time

    from seds_casadi.selection import fit_seds

    rng = np.random.default_rng(0)
    X = rng.standard_normal((451, 2))
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="n_components <= n_samples \\(451\\), got 1000"):
        fit_seds(X, -X, np.zeros(2), n_components=1000)
    assert time.perf_counter() - t0 < 1.0


def test_parallel_sweep_and_starts_equal_serial():
    from seds_casadi.selection import fit_seds

    demos = synthetic_nonlinear(np.array([[2.0, 1.0], [-1.5, 2.0]]), dt=0.02, n_steps=50,
                                noise=0.01, random_state=1)
    args = (demos.X, demos.Xd, demos.target)
    serial = fit_seds(*args, k_range=(1, 3))
    parallel = fit_seds(*args, k_range=(1, 3), n_jobs=2)
    assert serial.n_components == parallel.n_components
    for k in serial.bic:
        assert abs(serial.bic[k] - parallel.bic[k]) <= 1e-10 * max(1.0, abs(serial.bic[k]))
    np.testing.assert_allclose(parallel.result.model.means, serial.result.model.means,
                               rtol=1e-10, atol=1e-12)
    s2 = fit_seds(*args, n_components=2, n_starts=2)
    p2 = fit_seds(*args, n_components=2, n_starts=2, n_jobs=2)
    assert [s.objective_value for s in s2.starts] == pytest.approx(
        [s.objective_value for s in p2.starts], rel=1e-10)


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_ctrl_c_or_sigterm_during_a_solve_stops_it_at_once(signame):
    import os
    import signal
    import threading
    import time

    from seds_casadi import load_lasa, protocol_p1

    demos = protocol_p1(load_lasa("Sine"))
    em = fit_em(demos.X, demos.Xd, 6, attractor=demos.target, random_state=0)
    guess = stabilize(em, demos.target, margin=DEFAULT_MARGIN)
    problem = build_problem(6, 2, demos.n_samples, objective="mse")
    problem.solver()  # built beforehand, so that the signal lands inside the solve itself
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), getattr(signal, signame)))
    before = signal.getsignal(signal.SIGTERM)
    timer.start()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt, match="interrupted during the solve"):
        solve(demos.X, demos.Xd, demos.target, guess, objective="mse", problem=problem)
    assert time.perf_counter() - t0 < 20  # the MSE solve alone takes far longer
    assert signal.getsignal(signal.SIGTERM) is before  # handlers restored


def test_long_solve_logs_a_progress_line_about_every_interval(monkeypatch):
    """One line per PROGRESS_INTERVAL_S (shortened here so that the test does not depend on
    how fast a solve is), not one an iteration."""
    import time

    from seds_casadi import load_lasa, problem, protocol_p1

    interval = 0.05
    monkeypatch.setattr(problem, "PROGRESS_INTERVAL_S", interval)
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
    from seds_casadi.problem import build_problem

    pb = build_problem(2, 2, demos.n_samples, objective=objective)
    res = solve(demos.X, demos.Xd, demos.target, _guess(demos, 2), objective=objective,
                problem=pb)
    built = pb.solver("ipopt")
    assert built.options["hess_lag"] is pb.hess_lag
    assert built.options["grad_f"] is pb.grad_f and pb.grad_f is not None
    assert res.timings["n_call_nlp_grad_f"] > 0
    assert res.timings["n_call_nlp_hess_l"] > 0
    assert res.timings["n_call_nlp_hess_l"] >= res.iterations - 1


def test_three_dimensional_default_encoding_ends_optimal():
    """d = 3 with the default ("auto" -> Cholesky) ends "optimal"; the minors encoding reached
    the iteration limit on this kind of problem (docs/benchmarks.md, convergence matrix)."""
    from seds_casadi.selection import fit_seds

    starts = np.array([[2.0, 1.0, 0.5], [-1.5, 2.0, -1.0], [0.5, -2.0, 1.5]])
    demos = synthetic_nonlinear(starts, dt=0.02, n_steps=60, noise=0.02, random_state=1)
    out = fit_seds(demos.X, demos.Xd, demos.target, n_components=3)
    assert out.result.info["encoding"] == "cholesky"
    assert out.result.status == "optimal" and out.certified


def test_unknown_initial_guess_is_refused_before_any_work():
    from seds_casadi.selection import fit_seds

    X = np.random.default_rng(0).standard_normal((40, 2))
    with pytest.raises(InputError, match="initial_guess in \\('regression', 'algorithm1'\\), got 'em'"):
        fit_seds(X, -X, np.zeros(2), k_range=(1, 3), initial_guess="em")
