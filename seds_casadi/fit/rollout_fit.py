"""Refine a fitted SEDS model by its rollouts: :func:`fit_rollout`.

The NLP (:func:`seds_casadi.nlp.rollout.build_rollout_problem`) minimises the distance between
the model's rollouts and the demos at the demos' own sample times, in shooting windows started
on the demos' points (by default 10 RK4 steps on every 5th sample, end to end), plus the MSE
velocity term; each term is divided by its value at the start, so the start scores
``1 + velocity_weight``.  By default only the linear systems ``A_k`` move: the gating (priors,
means, covariances) and the metric ``P`` are the start's.  The encoding and the constraints
are the SEDS-MSE NLP's, so every iterate is certified by the same theorem.

Why this formulation (measured on 8 LASA shapes, protocol P2, K = 6, from SEDS-Likelihood
and SEDS-MSE starts, docs/theory.md): with every block of ``theta`` free the solves took 140 to
500 iterations (the MSE's flat gating valleys) and the held-out DTW got worse more often;
with the ``A_k`` alone they take 6 to 60.  Single shooting over whole demos, and longer or
overlapping windows, made the held-out DTW worse on more shapes than short windows did.
Short windows are blind to what happens between them, though: a model can stall, or leave
the wrong way, just off the demos (held-out DTW 5 to 20 times the start's on two shapes
from the MSE start).  So, as :func:`seds_casadi.fit.solve.solve` returns its best certified
point, a refinement is returned only if it also passes a guard on the training demos
(:func:`_passes`): a lower objective, a window term no larger than the start's, the DTW
distance between each demo and the rollout from its start no larger, and the target reached
from as many perturbed starts.  The guard is tried on the solver's point and on the way back
to the start (:data:`BACKTRACK_STEPS`); if none passes, the start itself is returned.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import os
import time
import warnings
from dataclasses import dataclass

import numpy as np

from ..core.exceptions import InputError, SolverWarning
from ..core.status import OPTIMAL, OPTIMAL_INACCURATE, SOLVER_ERROR
from ..model.encodings import resolve_encoding
from ..model.gmm import GMM, parameter_count
from ..model.lyapunov import normalize_metric
from ..nlp.objectives import numpy_objective
from ..nlp.parametrize import (
    blocks_from_theta,
    metric_from_theta,
    model_from_blocks,
    residual_covariances,
    theta_from_model,
)
from ..nlp.rollout import RolloutProblem, build_rollout_problem
from ..nlp.scaling import Scaling
from ..nlp.settings import DEFAULT_MARGIN
from ..nlp.shooting import WindowVector, shooting_windows
from ..nlp.solvers import map_status
from .result import SolveResult, iteration_history
from .rollout_guard import reproduction
from .rollout_inputs import check_demos, check_options, check_start
from .solve import certificate, choose_order, interruptible

DEFAULT_VELOCITY_WEIGHT = 1.0
"""Weight of the (normalised) MSE velocity term against the (normalised) rollout term."""
DEFAULT_SUBSAMPLE = 5
"""The shooting grid keeps every 5th sample of each demo."""
DEFAULT_HORIZON = 10
"""Steps per shooting window on that grid."""
DEFAULT_STRIDE = None
"""Grid points between window starts: ``None`` is the horizon (windows end to end)."""
DEFAULT_INTEGRATOR = "rk4"
IMPROVEMENT_RTOL = 1e-9
"""A point is better than the start when its objective is lower by this fraction."""
BACKTRACK_STEPS = (1.0, 0.5, 0.25, 0.125)
"""Fractions of the step from the start to the solver's point tried, in order, until one passes
the reproduction guard (:func:`~seds_casadi.fit.rollout_guard.reproduction`)."""
def fit_rollout(demos, start_model: GMM, *, margin: float | None = None,
                velocity_weight: float = DEFAULT_VELOCITY_WEIGHT,
                subsample: int = DEFAULT_SUBSAMPLE, horizon: int | None = DEFAULT_HORIZON,
                stride: int | None = DEFAULT_STRIDE, integrator: str = DEFAULT_INTEGRATOR,
                hessian: str = "exact", solver: str = "ipopt", variables: str = "linear",
                solver_options: dict | None = None, log=None) -> SolveResult:
    """Refine ``start_model`` by the distance of its rollouts to the demos (module docstring).

    Parameters
    ----------
    demos : Demos or sequence of Demo or of (positions, velocities, times)
        Positions and velocities ``(n_steps, n_dims)``, times ``(n_steps,)`` strictly
        increasing, user units.  A ``Demos``' target must be the model's attractor.
    start_model : GMM
        A fitted model certified for ``margin`` with its metric ``P``; its ``K``, ``P`` and
        encoding (``meta["encoding"]``) are kept.
    margin : float, optional
        ``Vdot <= -margin V`` per component (1/time); default the start's ``meta["margin"]``,
        else :data:`~seds_casadi.nlp.settings.DEFAULT_MARGIN`.
    velocity_weight : float
        Weight of the normalised MSE term (0: the rollout term alone).
    subsample, horizon, stride : int
        The grid keeps every ``subsample``-th sample of each demo; windows of ``horizon`` grid
        steps (``None``: one per demo, single shooting) start every ``stride`` grid points
        (``None``: ``horizon``, end to end).
    integrator, hessian : str
        ``"rk4"`` or ``"euler"`` (one step per grid interval); the rollout term's Hessian,
        ``"exact"`` or ``"gauss-newton"`` (:mod:`seds_casadi.nlp.rollout`).
    solver : {"ipopt", "ipopt-lbfgs", "sqp"}
    variables : {"linear", "all"}
        Refine the ``A_k`` under the start's gating, or every block of ``theta``.
    solver_options : dict, optional
        The solver's own options over the defaults (:mod:`seds_casadi.nlp.solvers`).
    log : callable, optional
        Progress lines.

    Returns
    -------
    SolveResult
        ``objective_value`` is unit-free (the start's is ``1 + velocity_weight``); ``info``
        has the window term, the MSE and the guard's measures before and after.

    Raises
    ------
    InputError
        A demo the windows cannot be built from (named), an uncertified start, a bad option.
    """
    demo_list = check_demos(demos, start_model)
    opts = check_options(start_model.meta.get("margin", DEFAULT_MARGIN) if margin is None
                          else margin, velocity_weight, subsample, horizon, stride, integrator,
                          hessian, solver, variables)
    check_start(start_model, opts["margin"])
    t0 = time.perf_counter()
    setup = _Refinement.create(demo_list, start_model, opts)
    built = setup.rp.problem.solver(solver, solver_options)
    build_s = time.perf_counter() - t0
    run = _run(built, setup, log)
    status, source, theta = _returned_iterate(setup, built.recorder, run)
    result = _result(setup, run, status, source, theta, build_s, solver_options)
    _report(result, run, log)
    return result


def _report(result: SolveResult, run, log) -> None:
    """The summary line, and a :class:`SolverWarning` unless the solver's final point is
    returned from an optimal solve."""
    source = result.info["returned_iterate"]
    if log is not None:
        r = result.info["reproduction"]
        log(f"rollout refinement: {result.status}, {result.iterations} iterations, returned "
            f"{source}; DTW of the training reproductions {r['dtw_start']:.4g} -> {r['dtw']:.4g}")
    if result.status != OPTIMAL:
        warnings.warn(f"rollout refinement ended with status {result.status!r} "
                      f"({run.raw_status}); returned the {source} point", SolverWarning,
                      stacklevel=3)


# ------------------------------------------------------------------ the refinement
@functools.lru_cache(maxsize=8)
def _problem(K: int, d: int, T: int, W: int, H: int, margin: float, encoding: str,
             p_role: str, integrator: str, hessian: str, variables: str) -> RolloutProblem:
    """One built NLP per structure (a refit of the same sizes reuses it and its solvers)."""
    return build_rollout_problem(K, d, T, WindowVector(d, W, H), margin=margin,
                                 encoding=encoding, p_role=p_role, integrator=integrator,
                                 hessian=hessian, variables=variables)


def _bounds(rp: RolloutProblem, theta0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The MSE problem's boxes, widened to contain the start (a refinement starts there, even
    from a model fitted with other boxes); the blocks that are not refined are held."""
    lbx, ubx = rp.problem.bounds(theta0)
    out = (theta0 < lbx) | (theta0 > ubx)
    lbx[out], ubx[out] = -1.5 * np.abs(theta0[out]), 1.5 * np.abs(theta0[out])
    lbx[~rp.free], ubx[~rp.free] = theta0[~rp.free], theta0[~rp.free]
    return lbx, ubx


@dataclass
class _Refinement:
    """One refinement's data: scaling, NLP, parameters, start and the maps back to models."""

    rp: RolloutProblem
    start: GMM
    X: np.ndarray
    Xd: np.ndarray
    scaling: Scaling
    p: np.ndarray
    theta0: np.ndarray
    opts: dict
    start_parts: tuple  # unweighted (J_mse, J_roll) at theta0, scaled units
    lbx: np.ndarray
    ubx: np.ndarray
    demo_list: list
    start_repro: tuple  # reproduction() of the start
    P: np.ndarray  # the start's metric, normalised

    @classmethod
    def create(cls, demo_list: list, start: GMM, opts: dict) -> _Refinement:
        X = np.vstack([pos for pos, _, _ in demo_list])
        Xd = np.vstack([vel for _, vel, _ in demo_list])
        scaling = Scaling.from_data(X, Xd, start.attractor)
        windows = shooting_windows(
            [(pos - scaling.center) / scaling.pos for pos, _, _ in demo_list],
            [(t - t[0]) / scaling.rate for _, _, t in demo_list],  # time in scaled units
            opts["subsample"], opts["horizon"], opts["stride"])
        W, H = windows[1].shape
        p_role = "identity" if start.metric_is_identity else "fixed"
        encoding = resolve_encoding(start.meta.get("encoding", "auto"), start.n_dims)
        rp = _problem(start.n_components, start.n_dims, X.shape[0], W, H, opts["margin"],
                      encoding, p_role, opts["integrator"], opts["hessian"], opts["variables"])
        P = normalize_metric(start.metric)  # trace d, as the encodings and the NLP store it
        p_v = rp.velocity.parameters(X, Xd, scaling, P)
        p_r = rp.windows.assemble(*windows)
        scaled = scaling.model_to_scaled(dataclasses.replace(start, metric=P))
        theta0, _ = theta_from_model(scaled, rp.problem.layout,
                                     rp.problem.cov_floor, opts["margin"] * scaling.rate,
                                     rp.problem.delta)
        parts = tuple(float(v) for v in rp.parts(theta0, rp.parameters(p_v, p_r, 1.0, 1.0)))
        # each term over its start value (a term that is 0 there, a perfect fit, is kept as is)
        p = rp.parameters(p_v, p_r, opts["velocity_weight"] / (parts[0] if parts[0] > 0 else 1.0),
                          1.0 / (parts[1] if parts[1] > 0 else 1.0))
        lbx, ubx = _bounds(rp, theta0)
        return cls(rp, start, X, Xd, scaling, p, theta0, opts, parts, lbx, ubx, demo_list,
                   reproduction(start, demo_list), P)

    def parts(self, theta) -> tuple[float, float]:
        """Unweighted ``(J_mse, J_roll)`` at ``theta`` (scaled units)."""
        return tuple(float(v) for v in self.rp.parts(theta, self.p))

    def objective(self, theta) -> float:
        return float(self.rp.problem.eval_fg(theta, self.p)[0])

    def to_model(self, theta) -> GMM:
        """The user-unit model of ``theta`` (MSE layout: ``Sigma_r`` from the residuals)."""
        pr, layout = self.rp.problem, self.rp.problem.layout
        margin_s = self.opts["margin"] * self.scaling.rate
        priors, mu, sx, A, _ = blocks_from_theta(theta, layout, pr.cov_floor, margin_s, pr.delta,
                                                 self.P)
        Xs, Xds = self.scaling.data(self.X, self.Xd)
        xs = np.zeros(layout.n_dims)
        sr = residual_covariances(priors, mu, sx, A, Xs, Xds, xs, pr.cov_floor)
        scaled = model_from_blocks(priors, mu, sx, A, sr, xs)
        scaled = dataclasses.replace(scaled, metric=metric_from_theta(theta, layout, self.P))
        return self.scaling.model_to_user(scaled)

    def certified(self, theta) -> GMM | None:
        """The model of ``theta`` if it passes the minors screen and the certificate."""
        f, g = self.rp.problem.eval_fg(theta, self.p)
        g = np.asarray(g).ravel()
        rows = self.rp.problem.minor_rows
        if not np.isfinite(float(f)) or (g.size and (g[rows] < 0.5 * self.rp.problem.delta).any()):
            return None
        try:  # priors can underflow or covariances lose definiteness far out
            model = self.to_model(theta)
        except InputError:
            return None
        return model if certificate(model, self.opts["margin"])["ok"] else None


@dataclass
class _Run:
    """One solver call: its final point, status, statistics and log."""

    x_final: np.ndarray | None
    status: str
    raw_status: str
    stats: dict
    log_text: str
    solve_s: float
    error_text: str


def _run(built, setup: _Refinement, log) -> _Run:
    """Call the built solver from the start; its private log and the status table's status."""
    rec = built.recorder
    rec.reset(log)
    path = built.log_file
    offset = os.path.getsize(path) if path and os.path.exists(path) else 0
    printed, error_text, x_final = io.StringIO(), "", None
    t0 = time.perf_counter()
    try:
        with interruptible(rec), contextlib.redirect_stdout(printed):  # sqpmethod prints
            res = built.function(x0=setup.theta0, p=setup.p, lbx=setup.lbx, ubx=setup.ubx,
                                 lbg=setup.rp.problem.lbg, ubg=setup.rp.problem.ubg)
        x_final = np.asarray(res["x"]).ravel()
    except RuntimeError as exc:  # evaluation errors, QP failures raised by the plugin
        error_text = str(exc)
    solve_s = time.perf_counter() - t0
    built.n_solves += 1
    if rec.interrupted:
        raise KeyboardInterrupt("interrupted during the rollout refinement")
    stats = built.function.stats()
    raw = str(stats.get("return_status", "Exception" if error_text else "unknown"))
    status = SOLVER_ERROR if error_text else map_status(raw, stats.get("unified_return_status"))
    text = printed.getvalue()
    if path and os.path.exists(path):
        with open(path, errors="replace") as fh:
            fh.seek(offset)
            text = fh.read()
    return _Run(x_final, status, raw, stats, text + (f"\nEXCEPTION: {error_text}\n" if error_text
                                                       else ""), solve_s, error_text)


def _passes(setup: _Refinement, theta, f0: float) -> GMM | None:
    """The certified model of ``theta`` if it is lower in objective than the start, no worse in
    the window term, in the DTW of whole reproductions of the training demos, and reaches the
    target from as many guard starts (:func:`~seds_casadi.fit.rollout_guard.reproduction`)."""
    if not setup.objective(theta) < f0 * (1 - IMPROVEMENT_RTOL) or \
            setup.parts(theta)[1] > setup.start_parts[1]:
        return None
    model = setup.certified(theta)
    if model is None:
        return None
    dtw, _, reached = reproduction(model, setup.demo_list)
    dtw0, _, reached0 = setup.start_repro
    return model if dtw <= dtw0 and reached >= reached0 else None


def _returned_iterate(setup: _Refinement, recorder, run) -> tuple:
    """``(status, source, theta | None)``: the solver's point (final if optimal, else the best),
    or the first point on the way back to the start (:data:`BACKTRACK_STEPS`) that passes
    :func:`_passes`; ``theta = None``: none does, the start itself."""
    f0 = setup.objective(setup.theta0)
    candidates = [(f0, setup.theta0, "start")]
    if recorder.best_x is not None:
        candidates.append((setup.objective(recorder.best_x), recorder.best_x,
                           f"iteration {recorder.best_iter}"))
    if run.x_final is not None and np.all(np.isfinite(run.x_final)):
        candidates.append((setup.objective(run.x_final), run.x_final, "final"))
    inaccurate = OPTIMAL_INACCURATE if run.status == OPTIMAL else run.status
    for _, theta, source in choose_order(candidates, run.status):
        if source == "start":
            break
        for step in BACKTRACK_STEPS:
            point = setup.theta0 + step * (theta - setup.theta0)
            if _passes(setup, point, f0) is not None:
                exact = source == "final" and step == 1.0
                return (run.status if exact else inaccurate,
                        source if step == 1.0 else f"{source}, step {step:g}", point)
    return inaccurate, "start", None


def _result(setup: _Refinement, run, status: str, source: str, theta, build_s: float,
            solver_options) -> SolveResult:
    """The :class:`SolveResult` of the returned point (the start model itself if ``theta`` is
    None)."""
    opts = setup.opts
    model = setup.start if theta is None else setup.certified(theta)
    theta = setup.theta0 if theta is None else theta
    g = np.asarray(setup.rp.problem.eval_fg(theta, setup.p)[1]).ravel()[setup.rp.problem.minor_rows]
    cert = certificate(model, opts["margin"])
    iterations = int(run.stats.get("iter_count", len(iteration_history(run.stats))))
    meta = dict(setup.start.meta, objective="rollout", status=status, raw_status=run.raw_status,
                iterations=iterations, returned_iterate=source, margin=opts["margin"],
                encoding=setup.rp.problem.encoding, p_role=setup.rp.problem.p_role,
                refined_from=setup.start.meta.get("objective"))
    model = dataclasses.replace(model, meta=meta)
    K, d = model.n_components, model.n_dims
    return SolveResult(
        model=model, status=status, raw_status=run.raw_status,
        returned_best_feasible=status != OPTIMAL, objective_value=setup.objective(theta),
        initial_objective_value=setup.objective(setup.theta0), iterations=iterations,
        history=iteration_history(run.stats),
        timings={"build_s": build_s, "solve_s": run.solve_s},
        constraint_values=g.tolist(), min_minor=float(g.min()) if g.size else None,
        lambda_max=cert["lambda_max"], margin=opts["margin"],
        n_parameters=parameter_count(K, d, "mse"), n_variables=int(setup.rp.free.sum()),
        log_text=run.log_text, info=_info(setup, model, theta, source, solver_options, run))


def _info(setup: _Refinement, model: GMM, theta, source: str, solver_options, run) -> dict:
    """The window term's RMS error (user units), the MSE, the guard's measures
    (:func:`~seds_casadi.fit.rollout_guard.reproduction`) before and after, and the settings."""
    rp, s = setup.rp, setup.scaling
    roll = setup.parts(theta)[1]
    dtw, rms, reached = reproduction(model, setup.demo_list)
    return {"rollout": {"rms_start": s.pos * float(np.sqrt(2 * setup.start_parts[1])),
                        "rms": s.pos * float(np.sqrt(2 * roll)),
                        "mse_start": numpy_objective(setup.start, setup.X, setup.Xd, "mse"),
                        "mse": numpy_objective(model, setup.X, setup.Xd, "mse")},
            "reproduction": {"dtw_start": setup.start_repro[0], "dtw": dtw,
                             "rms_start": setup.start_repro[1], "rms": rms,
                             "reached_start": setup.start_repro[2], "reached": reached,
                             "n_starts": len(setup.demo_list) * (1 + 2 * model.n_dims)},
            "returned_iterate": source, "windows": rp.windows.n_windows,
            "horizon": rp.windows.horizon, **{k: v for k, v in setup.opts.items()},
            "encoding": rp.problem.encoding, "p_role": rp.problem.p_role,
            "scaling": {"pos": s.pos, "vel": s.vel}, "solver_options": solver_options or {},
            "error": run.error_text}
