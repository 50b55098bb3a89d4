"""solve(): recovery of a known linear DS, failure semantics, logs, reuse, properties."""

import json
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from seds_casadi.core.exceptions import InputError, SolverError, SolverWarning
from seds_casadi.data.synthetic import synthetic_linear, synthetic_nonlinear
from seds_casadi.fit.initial import fit_em, stabilize
from seds_casadi.fit.solve import solve
from seds_casadi.model.gmm import GMM
from seds_casadi.nlp.problem import build_problem
from seds_casadi.nlp.settings import DEFAULT_MARGIN
from seds_casadi.verification.verify import verify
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


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_ctrl_c_or_sigterm_during_a_solve_stops_it_at_once(signame, monkeypatch):
    """The signal is sent from inside the solve (its first progress line), whatever the
    machine's speed; the solve stops at that iteration and the handlers are restored."""
    import os
    import signal

    from seds_casadi import load_lasa, protocol_p1
    from seds_casadi.nlp import solvers

    monkeypatch.setattr(solvers, "PROGRESS_INTERVAL_S", 0.0)  # a progress line every iteration
    demos = protocol_p1(load_lasa("Sine"))
    em = fit_em(demos.X, demos.Xd, 6, attractor=demos.target, random_state=0)
    guess = stabilize(em, demos.target, margin=DEFAULT_MARGIN)
    problem = build_problem(6, 2, demos.n_samples, objective="mse")
    sent = []

    def signal_once(line):
        if not sent:
            sent.append(line)
            os.kill(os.getpid(), getattr(signal, signame))

    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt, match="interrupted during the solve"):
        solve(demos.X, demos.Xd, demos.target, guess, objective="mse", problem=problem,
              log=signal_once)
    assert sent and problem.solver().recorder.count <= 3  # stopped where the signal came
    assert signal.getsignal(signal.SIGTERM) is before  # handlers restored
