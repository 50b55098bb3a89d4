"""Solve a SEDS problem: scaling, solver call, best feasible iterate, logs.

Failure semantics: the returned model always satisfies Theorem 1 (a) and (b) with the
margin.  If the solver stops early, fails, or ends at a point that fails the user-unit
check, the best feasible iterate is returned (the initial guess is one), with a status that
says so and a :class:`SolverWarning`; ``strict=True`` raises
:class:`~seds_casadi.core.exceptions.SolverError` instead for any status but ``"optimal"``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.exceptions import InputError, SolverError, SolverWarning
from ..core.fileio import write_text_atomic
from ..core.status import (
    OPTIMAL,
    OPTIMAL_INACCURATE,
    SOLVER_ERROR,
)
from ..core.timing import timed
from ..data.demos import check_samples
from ..model.encodings import resolve_encoding
from ..model.gmm import GMM, parameter_count
from ..model.lyapunov import rate_bounds
from ..nlp.layout import P_ROLES
from ..nlp.objectives import numpy_objective
from ..nlp.parametrize import (
    blocks_from_theta,
    metric_from_theta,
    model_from_blocks,
    residual_covariances,
    theta_from_model,
)
from ..nlp.problem import SEDSProblem, build_problem
from ..nlp.settings import DEFAULT_MARGIN, RATE_BOUND
from ..nlp.solvers import map_status
from ..verification.certificate import is_certified
from .result import SolveResult, ipopt_timing, iteration_history

__all__ = ["certificate", "solve"]

def certificate(model: GMM, margin: float) -> dict:
    """The verification module's certificate plus the numbers solve.json reports.

    Using :func:`seds_casadi.verification.certificate.is_certified` as the gate means a solve never returns a
    model that ``verify`` would refuse.

    Returns
    -------
    dict
        ``ok`` (bool), ``lambda_max`` (list, per component, of the largest generalised
        eigenvalue of ``(P A_k + A_k^T P, P)``; ``lambda_max(A_k + A_k^T)`` for ``P = I``),
        ``a_residual`` (max ``|b_k + A_k xi*|``).
    """
    A, b = model.linear_systems()
    lam, _ = rate_bounds(A, model.metric)
    res = float(np.abs(b + A @ model.attractor).max())
    return {"ok": is_certified(model, margin), "lambda_max": lam.tolist(), "a_residual": res}


def solve(X, Xd, attractor, initial: GMM, *, objective: str = "likelihood",
          margin: float = DEFAULT_MARGIN, encoding: str = "auto", solver: str = "ipopt",
          solver_options: dict | None = None, out_dir=None, strict: bool = False,
          problem: SEDSProblem | None = None, seed: int | None = None,
          p_role: str = "identity", log=None, max_rate: float | None = None,
          rate_bound: float = RATE_BOUND) -> SolveResult:
    """Fit a SEDS model by solving the constrained NLP from a feasible initial guess.

    Parameters
    ----------
    X, Xd : array_like, shape (n_samples, n_dims)
        Positions and velocities, user units.
    attractor : array_like, shape (n_dims,)
    initial : GMM
        Feasible with ``margin`` for its own Lyapunov metric ``initial.metric`` (e.g.
        ``fit.initial.stabilize(em, attractor, margin)``, or
        ``fit.initial.project(em, X, Xd, attractor, margin, P)``).
    objective : {"likelihood", "mse", "direction"}
    margin : float
        ``Vdot <= -margin V`` per component, user units (1/time).
    encoding : {"auto", "minors", "cholesky"}
        ``"auto"``: :func:`~seds_casadi.model.encodings.resolve_encoding` (Cholesky).
    solver : {"ipopt", "ipopt-lbfgs", "sqp"}
    solver_options : dict, optional
        The solver's own options (see :meth:`SEDSProblem.solver`).
    out_dir : path, optional
        Run folder: the solver log (``ipopt.log`` or ``sqp.log``) and ``solve.json``.
    strict : bool
        Raise :class:`SolverError` unless the status is ``"optimal"``.
    problem : SEDSProblem, optional
        A prebuilt problem of matching size and structure (reused across restarts).
    seed : int, optional
        Recorded in ``solve.json`` (the solve itself is deterministic).
    p_role : {"identity", "fixed", "joint"}
        How the Lyapunov metric enters: the paper's ``P = I``; ``initial.metric`` held fixed;
        or learned jointly with the model, starting from ``initial.metric``.
    log : callable, optional
        Gets a progress line about every second of a long solve (iteration, objective,
        constraint violation).
    max_rate : float, optional
        A bound on the components' rates (1/time, user units), below ``rate_bound`` times the
        data's rate: from a control period ``h``, ``2 / h``.
    rate_bound : float
        The components' rate bound relative to the data's rate
        (:data:`~seds_casadi.nlp.settings.RATE_BOUND`).

    Returns
    -------
    SolveResult
        ``objective_value`` and ``initial_objective_value`` are in user units
        (:func:`~seds_casadi.nlp.objectives.numpy_objective` on the user-unit data).

    Raises
    ------
    InputError
        Malformed data, mismatched ``problem``, or an infeasible initial guess.
    SolverError
        If ``strict`` and the status is not ``"optimal"``.
    """
    X, Xd, attractor, initial = _check_inputs(X, Xd, attractor, initial, margin, p_role)
    encoding = resolve_encoding(encoding, X.shape[1])
    t_build = time.perf_counter()
    with timed("build"):
        problem = _matching_problem(problem, initial, X.shape[0], objective, encoding, margin,
                                    p_role)
        built = problem.solver(solver, solver_options)
    build_s = 0.0 if built.n_solves > 0 else time.perf_counter() - t_build  # cached: no build
    setup = _Setup.create(problem, X, Xd, attractor, initial, margin, rate_bound, max_rate)
    f0, g0 = setup.eval_fg(setup.theta0)
    if g0.size and (g0[problem.minor_rows] < 0.5 * problem.delta).any():
        raise InputError(f"Initial guess has a stability minor {g0[problem.minor_rows].min():.3g} "
                         "below delta/2")
    run = _run_solver(built, problem, setup, solver, log)
    status, (f_best, theta_best, source, model) = _returned_iterate(setup, built.recorder, run, f0)
    result = _assemble_result(setup, run, model, status, source, f_best, f0, theta_best,
                              build_s=build_s, objective=objective, solver=solver,
                              encoding=encoding, margin=margin, p_role=p_role, seed=seed,
                              solver_options=solver_options, out_dir=out_dir)
    if status != OPTIMAL:
        message = (f"SEDS solve ended with status {status!r} ({run.raw_status}); returned the best "
                   f"feasible iterate ({source}), objective {result.objective_value:.6g}")
        if strict:
            raise SolverError(message)
        warnings.warn(message, SolverWarning, stacklevel=2)
    return result


def _returned_iterate(setup: _Setup, recorder, run: _Run, f0: float) -> tuple:
    """``(status, (f, theta, source, model))``: the final iterate if the solve is optimal and it
    passes the user-unit certificate, else the best feasible one (the initial guess is one)."""
    candidates = [(f0, setup.theta0, "initial")]
    if recorder.best_x is not None:
        candidates.append((setup.eval_fg(recorder.best_x)[0], recorder.best_x,
                           f"iteration {recorder.best_iter}"))
    final_ok = run.x_final is not None and np.all(np.isfinite(run.x_final)) and \
        setup.certified(run.x_final) is not None
    if final_ok:
        candidates.append((setup.eval_fg(run.x_final)[0], run.x_final, "final"))
    status = OPTIMAL_INACCURATE if run.status == OPTIMAL and not final_ok else run.status
    for f, theta, source in choose_order(candidates, status):
        model = setup.certified(theta)
        if model is not None:
            return status, (f, theta, source, model)
    # the initial guess passed the same check before the solve; only round-off could get here
    f, theta, source = candidates[0]
    return status, (f, theta, source, setup.to_model(setup.theta0))


def choose_order(candidates: list, status: str) -> list:
    """The order in which candidate iterates ``(f, theta, source)`` are offered for return.

    ``candidates[0]`` is the initial guess, the last the final iterate if it passed the check.
    An optimal solve returns its final iterate; otherwise the lowest objective first.  The
    initial guess closes the list as the fallback that is always feasible.
    """
    order = [candidates[-1]] if status == OPTIMAL else sorted(candidates, key=lambda c: c[0])
    return [*order, candidates[0]]


def _check_inputs(X, Xd, attractor, initial, margin, p_role):
    X, Xd, attractor = check_samples(X, Xd, attractor)
    d = X.shape[1]
    if not isinstance(initial, GMM) or initial.n_dims != d:
        raise InputError(f"Expected initial as a GMM with n_dims={d}, got {initial!r:.80}")
    if p_role not in P_ROLES:
        raise InputError(f"Expected p_role in {P_ROLES}, got {p_role!r}")
    if p_role == "identity" and not initial.metric_is_identity:
        raise InputError("Expected an initial guess with P = I for p_role 'identity', got a "
                         "model with a Lyapunov metric")
    if np.abs(initial.attractor - attractor).max() > 1e-12 * (1 + np.abs(attractor).max()):
        initial = dataclasses.replace(initial, attractor=attractor)
    cert0 = certificate(initial, margin)
    if not cert0["ok"]:
        raise InputError(
            f"Expected an initial guess feasible for Theorem 1 with margin {margin:g} (use "
            f"fit.initial.stabilize(..., margin)), got generalised rates "
            f"{np.round(cert0['lambda_max'], 6).tolist()} and (a) residual "
            f"{cert0['a_residual']:.3g}"
        )
    return X, Xd, attractor, initial


def _matching_problem(problem, initial, n, objective, encoding, margin, p_role) -> SEDSProblem:
    K, d = initial.n_components, initial.n_dims
    if problem is None:
        return build_problem(K, d, n, objective=objective, margin=margin, encoding=encoding,
                             p_role=p_role)
    want = (K, d, n, objective, encoding, float(margin), p_role)
    got = (problem.layout.n_components, problem.layout.n_dims, problem.n_samples,
           problem.objective, problem.encoding, problem.margin, problem.p_role)
    if want != got:
        raise InputError(
            f"Expected a problem for (K, d, T, objective, encoding, margin, p_role) = {want}, "
            f"got {got}"
        )
    return problem


@dataclass
class _Setup:
    """One solve's data in scaled units and the maps between ``theta`` and models."""

    problem: SEDSProblem
    X: np.ndarray
    Xd: np.ndarray
    initial: GMM
    margin: float
    scaling: object
    p: np.ndarray
    Xs: np.ndarray
    Xds: np.ndarray
    theta0: np.ndarray
    adjusted: list
    P: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray

    @classmethod
    def create(cls, problem, X, Xd, attractor, initial, margin, rate_bound=RATE_BOUND,
               max_rate=None) -> _Setup:
        scaling = problem.scaling(X, Xd, attractor)
        P = initial.metric  # the NLP parameter of a "fixed" problem; the other roles ignore it
        p = problem.parameters(X, Xd, scaling, P)
        Xs, Xds = scaling.data(X, Xd)
        theta0, adjusted = theta_from_model(scaling.model_to_scaled(initial), problem.layout,
                                            problem.cov_floor, margin * scaling.rate,
                                            problem.delta)
        if max_rate is not None:  # user units to scaled
            rate_bound = min(rate_bound, max_rate * scaling.rate)
        lbx, ubx = problem.bounds(theta0, rate_bound)
        if problem.encoding == "cholesky":  # every theta is stable: the start moves into the box
            clipped = np.clip(theta0, lbx, ubx)
            if not np.array_equal(clipped, theta0):
                adjusted = [*adjusted, f"start rates clipped to {rate_bound:.3g} x the data rate"]
            theta0 = clipped
        return cls(problem, X, Xd, initial, margin, scaling, p, Xs, Xds, theta0, adjusted, P,
                   lbx, ubx)

    def to_model(self, theta) -> GMM:
        pr, layout = self.problem, self.problem.layout
        margin_s = self.margin * self.scaling.rate
        priors, mu, sx, A, sr = blocks_from_theta(theta, layout, pr.cov_floor, margin_s,
                                                  pr.delta, self.P)
        xs = np.zeros(layout.n_dims)
        if sr is None:
            sr = residual_covariances(priors, mu, sx, A, self.Xs, self.Xds, xs, pr.cov_floor)
        scaled = model_from_blocks(priors, mu, sx, A, sr, xs)
        scaled = dataclasses.replace(scaled, metric=metric_from_theta(theta, layout, self.P))
        return self.scaling.model_to_user(scaled)

    def eval_fg(self, theta) -> tuple[float, np.ndarray]:
        f, g = self.problem.eval_fg(theta, self.p)
        return float(f), np.asarray(g).ravel()

    def certified(self, theta) -> GMM | None:
        """The model of ``theta`` if it passes the minors screen and the certificate."""
        f, g = self.eval_fg(theta)
        rows = self.problem.minor_rows
        if not np.isfinite(f) or (g.size and (g[rows] < 0.5 * self.problem.delta).any()):
            return None
        try:  # priors can underflow or covariances lose definiteness far out
            model = self.to_model(theta)
        except InputError:
            return None
        return model if certificate(model, self.margin)["ok"] else None


@dataclass
class _Run:
    x_final: np.ndarray | None
    status: str
    raw_status: str
    stats: dict
    log_text: str
    solve_s: float
    error_text: str
    log_name: str


def _run_solver(built, problem: SEDSProblem, setup: _Setup, solver: str, log=None) -> _Run:
    """One call of the built solver from ``setup.theta0``, with its log and status."""
    rec = built.recorder
    rec.reset(log)
    log_name = "ipopt.log" if solver.startswith("ipopt") else "sqp.log"
    offset = os.path.getsize(built.log_file) if built.log_file and os.path.exists(
        built.log_file) else 0
    sqp_log = None
    t0 = time.perf_counter()
    error_text = ""
    args = dict(x0=setup.theta0, p=setup.p, lbx=setup.lbx, ubx=setup.ubx, lbg=problem.lbg,
                ubg=problem.ubg)
    try:
        with interruptible(rec), timed("solve"):
            if built.log_file is None:
                sqp_log = _Capture()
                with contextlib.redirect_stdout(sqp_log):
                    res = built.function(**args)
            else:
                res = built.function(**args)
        x_final = np.asarray(res["x"]).ravel()
    except RuntimeError as exc:  # evaluation errors, QP failures raised by the plugin
        x_final, error_text = None, str(exc)
    solve_s = time.perf_counter() - t0
    built.n_solves += 1
    if rec.interrupted:  # CasADi turns the interrupt into a solver status; it is the user's stop
        raise KeyboardInterrupt("interrupted during the solve")
    stats = built.function.stats()
    raw = str(stats.get("return_status", "Exception" if error_text else "unknown"))
    status = SOLVER_ERROR if error_text else map_status(raw, stats.get("unified_return_status"))
    if built.log_file is not None and os.path.exists(built.log_file):
        with open(built.log_file, errors="replace") as fh:
            fh.seek(offset)
            log_text = fh.read()
    else:
        log_text = built.header + (sqp_log.getvalue() if sqp_log is not None else "")
    if error_text:
        log_text += f"\nEXCEPTION: {error_text}\n"
    if built.log_file is not None:
        stats = dict(stats, ipopt_timing=ipopt_timing(log_text))
    return _Run(x_final, status, raw, stats, log_text, solve_s, error_text, log_name)


def _assemble_result(setup: _Setup, run: _Run, model: GMM, status: str, source: str, f_best: float,
                     f0: float, theta_best, *, build_s, objective, solver, encoding, margin, p_role,
                     seed, solver_options, out_dir) -> SolveResult:
    """The :class:`SolveResult` of the chosen iterate, written to ``out_dir`` if given."""
    cert = certificate(model, margin)
    best_feasible = status != OPTIMAL
    f_user = numpy_objective(model, setup.X, setup.Xd, objective)
    f0_user = numpy_objective(setup.to_model(setup.theta0), setup.X, setup.Xd, objective)
    g_best = setup.eval_fg(theta_best)[1][setup.problem.minor_rows]
    stats = run.stats
    timing = {"build_s": build_s, "solve_s": run.solve_s}
    timing.update({k[7:]: float(v) for k, v in stats.items() if k.startswith("t_wall_")})
    timing.update({f"n_call_{k[7:]}": int(v) for k, v in stats.items() if k.startswith("n_call_")})
    if "ipopt_timing" in stats:
        timing["ipopt"] = stats["ipopt_timing"]
    iterations = int(stats.get("iter_count", len(iteration_history(stats))))
    K, d = model.n_components, model.n_dims
    meta = dict(setup.initial.meta, objective=objective, solver=solver, status=status,
                raw_status=run.raw_status, iterations=iterations,
                returned_best_feasible=best_feasible, returned_iterate=source,
                margin=float(margin), build_s=build_s, solve_s=run.solve_s, encoding=encoding,
                p_role=p_role)
    model = dataclasses.replace(model, meta=meta)
    log_path = str(Path(out_dir) / run.log_name) if out_dir is not None else None
    result = SolveResult(
        model=model, status=status, raw_status=run.raw_status, returned_best_feasible=best_feasible,
        objective_value=f_user, initial_objective_value=f0_user, iterations=iterations,
        history=iteration_history(stats), timings=timing, constraint_values=g_best.tolist(),
        min_minor=float(g_best.min()) if g_best.size else None, lambda_max=cert["lambda_max"],
        margin=float(margin), n_parameters=parameter_count(K, d, objective),
        n_variables=setup.problem.layout.size, log_path=log_path, log_text=run.log_text,
        info={"objective_scaled": f_best, "initial_objective_scaled": f0,
              "returned_iterate": source, "adjusted_initial": setup.adjusted,
              "scaling": {"pos": setup.scaling.pos, "vel": setup.scaling.vel},
              "delta": setup.problem.delta, "cov_floor": setup.problem.cov_floor,
              "density_weight": setup.problem.density_weight, "encoding": encoding, "p_role": p_role,
              "P": None if model.metric_is_identity else model.metric.tolist(),
              "seed": seed, "solver_options": solver_options or {}, "error": run.error_text,
              "python": sys.version.split()[0]},
    )
    if out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        write_text_atomic(Path(log_path), run.log_text)
        result.write(out_dir)
    return result


@contextlib.contextmanager
def interruptible(recorder):
    """Ctrl-C and SIGTERM during a solve: mark the recorder and stop the solver.

    CasADi checks for Python signals during the solve and ends it with a solver error
    ("NonIpopt_Exception_Thrown"), swallowing the KeyboardInterrupt; the mark lets
    :func:`solve` (and the rollout refinement) raise it again instead of reporting a solver
    failure.
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        recorder.interrupted = True
        raise KeyboardInterrupt(f"signal {signum}")

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


class _Capture:
    """A minimal text sink for the SQP log (CasADi prints through ``sys.stdout``)."""

    def __init__(self):
        self._parts: list[str] = []

    def write(self, text: str) -> int:
        self._parts.append(text)
        return len(text)

    def flush(self) -> None:
        pass

    def getvalue(self) -> str:
        return "".join(self._parts)
