"""The rollout (shooting) term of a SEDS objective, and the NLP that refines a model with it.

Shooting windows, in scaled units (:class:`~seds_casadi.nlp.scaling.Scaling`; time is scaled
by ``pos / vel`` so that ``dx/dt = f(x)`` holds there too): window ``w`` starts at one of a
demo's own points ``y_w0`` and is integrated ``H`` fixed steps on the demo's own (subsampled)
time grid, ``x_w0 = y_w0``, ``x_w,j+1 = Phi(x_wj, dt_wj)`` with ``Phi`` one explicit-Euler or
RK4 step of the GMR field (:func:`~seds_casadi.nlp.gmr.gmr_expression` from the packed terms of
:func:`~seds_casadi.nlp.objectives.component_terms`, condition (a) eliminated).  The term is
``J_roll = sum_wj c_wj |x_wj - y_wj|^2 / 2`` with weights ``c`` (one over the number of
compared points; 0 on the padding of a window cut short by its demo's end, whose steps have
``dt = 0``).  One window per demo over its whole length is single shooting; short windows
restarting on the demo's points are multiple shooting without extra variables or continuity
constraints.

The NLP of :func:`build_rollout_problem` minimises ``J = s_v J_mse(theta) + s_r J_roll(theta)``,
``J_mse`` the MSE objective of :mod:`seds_casadi.nlp.problem` (with its density term) and
``s_v, s_r`` NLP parameters (the caller divides each term by its value at the start).
``theta``, the stability encodings, ``P`` and the constraints are that MSE problem's, so every
feasible iterate is certified by the same theorem.  The decision variables are the blocks
:func:`free_variables` names (by default the ``A_k``; the caller holds the others by equal
bounds).  The exact Hessian of ``J_roll`` is assembled through the packed terms, as for the
direction objective (docs/theory.md section 5): one mapped per-window SX Hessian in the terms
the decision variables move, ``Jc^T (sum_w H_w) Jc + Hess_theta(a . terms(theta))``; the
Gauss-Newton form keeps ``Jc^T (sum_w J_w^T J_w) Jc``.  Its cost grows with the number of
those terms (``K d^2`` for the ``A_k``, a third of all of them in 2-D) times the integrator
steps ``W H``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..core.exceptions import InputError
from .gmr import gmr_expression
from .layout import Layout
from .objectives import component_terms, packed_size, unpack_terms
from .problem import SEDSProblem, build_problem
from .settings import DEFAULT_MARGIN
from .shooting import INTEGRATORS, WindowVector

ROLLOUT_VARIABLES = ("linear", "all")
"""What a refinement changes: the linear systems ``A_k`` under the start's gating (priors,
means, covariances held), or every block of ``theta``."""
ROLLOUT_HESSIANS = ("exact", "gauss-newton")
"""How the rollout term enters the Lagrangian's Hessian: exact (through the packed terms) or
Gauss-Newton (``J^T J`` of the weighted residuals in ``theta``)."""


# ------------------------------------------------------------------ symbolic pieces
def velocity_function(layout: Layout) -> ca.Function:
    """The GMR field from the packed terms, ``(x (d), xs (d), terms) -> f (d)``: the shared
    :func:`~seds_casadi.nlp.gmr.gmr_expression` with ``b_k = -A_k xi*`` (zero offsets about
    ``xs``).

    Parameters
    ----------
    layout : Layout
        Its ``K`` and ``d`` (:func:`~seds_casadi.nlp.objectives.unpack_terms`).
    """
    d = layout.n_dims
    x, xs = ca.SX.sym("x", d), ca.SX.sym("xs", d)
    terms = ca.SX.sym("terms", packed_size(layout))
    comps = unpack_terms(terms, layout)
    zero = ca.DM.zeros(d, 1)
    f = gmr_expression(x, [c["cx"] for c in comps], [c["mu"] for c in comps],
                       [c["cxinv"] for c in comps], [c["A"] for c in comps],
                       [zero] * len(comps), origin=xs)
    return ca.Function("gmr_velocity", [x, xs, terms], [f], ["x", "xs", "terms"], ["f"])


def step_function(layout: Layout, integrator: str = "rk4") -> ca.Function:
    """One fixed step of ``dx/dt = f(x)``: ``(x (d), dt, xs (d), terms) -> x_next (d)``.

    Parameters
    ----------
    layout : Layout
    integrator : {"euler", "rk4"}
        Explicit Euler, or the classical fourth-order Runge-Kutta step.
    """
    if integrator not in INTEGRATORS:
        raise InputError(f"Expected integrator in {INTEGRATORS}, got {integrator!r}")
    d = layout.n_dims
    x, dt, xs = ca.SX.sym("x", d), ca.SX.sym("dt"), ca.SX.sym("xs", d)
    terms = ca.SX.sym("terms", packed_size(layout))
    f = velocity_function(layout)
    k1 = f(x, xs, terms)
    if integrator == "euler":
        x_next = x + dt * k1
    else:
        k2 = f(x + 0.5 * dt * k1, xs, terms)
        k3 = f(x + 0.5 * dt * k2, xs, terms)
        k4 = f(x + dt * k3, xs, terms)
        x_next = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function(f"{integrator}_step", [x, dt, xs, terms], [x_next],
                       ["x", "dt", "xs", "terms"], ["x_next"])


def trajectory_function(layout: Layout, horizon: int, integrator: str = "rk4") -> ca.Function:
    """``(x0 (d), dt (H), xs (d), terms) -> X (d, H)``: the ``H`` states after ``x0``.

    Parameters
    ----------
    layout : Layout
    horizon : int
        ``H``, the steps (unrolled: SX keeps a window one flat expression).
    integrator : {"euler", "rk4"}
    """
    d = layout.n_dims
    x0, dt, xs = ca.SX.sym("x0", d), ca.SX.sym("dt", horizon), ca.SX.sym("xs", d)
    terms = ca.SX.sym("terms", packed_size(layout))
    step = step_function(layout, integrator)
    x, states = x0, []
    for j in range(horizon):
        x = step(x, dt[j], xs, terms)
        states.append(x)
    return ca.Function("trajectory", [x0, dt, xs, terms], [ca.horzcat(*states)],
                       ["x0", "dt", "xs", "terms"], ["X"])


def _window_symbols(layout: Layout, horizon: int, integrator: str) -> tuple:
    """Inputs ``(x0, dt, y, c, xs, terms)`` of one window and its weighted residuals."""
    d = layout.n_dims
    x0, dt, xs = ca.SX.sym("x0", d), ca.SX.sym("dt", horizon), ca.SX.sym("xs", d)
    y, c = ca.SX.sym("y", d * horizon), ca.SX.sym("c", horizon)
    terms = ca.SX.sym("terms", packed_size(layout))
    X = trajectory_function(layout, horizon, integrator)(x0, dt, xs, terms)
    # c holds the square roots of the weights (sqrt itself has no derivative at a 0 weight)
    res = ca.vertcat(*[c[j] * (X[:, j] - y[d * j:d * (j + 1)]) for j in range(horizon)])
    return (x0, dt, y, c, xs, terms), res


@functools.lru_cache(maxsize=32)
def window_loss_function(layout: Layout, horizon: int, integrator: str = "rk4") -> ca.Function:
    """One window's ``sum_j c_j^2 |x_j - y_j|^2 / 2`` (``c`` the root weights):
    ``(x0 (d), dt (H), y (d H), c (H), xs (d), terms) -> loss``.

    Parameters
    ----------
    layout : Layout
    horizon : int
    integrator : {"euler", "rk4"}
    """
    inputs, res = _window_symbols(layout, horizon, integrator)
    return ca.Function("window_loss", list(inputs), [0.5 * ca.dot(res, res)],
                       ["x0", "dt", "y", "c", "xs", "terms"], ["loss"])


@functools.lru_cache(maxsize=32)
def window_derivatives_function(layout: Layout, horizon: int, integrator: str = "rk4",
                                hessian: str | None = "exact",
                                free: tuple | None = None) -> ca.Function:
    """One window's loss and its derivatives in the packed terms ``terms[free]``.

    ``(x0, dt, y, c, xs, terms) -> (loss, grad (n_free))``, and a third output unless
    ``hessian`` is None: ``hess (n_free, n_free)``, the exact Hessian, or for
    ``"gauss-newton"`` the transposed Jacobian of the weighted residuals ``jt (n_free, d H)``
    (``sum_w jt_w jt_w^T`` is then one matrix product over all windows).

    Parameters
    ----------
    layout : Layout
    horizon : int
    integrator : {"euler", "rk4"}
    hessian : {"exact", "gauss-newton"}, optional
    free : tuple of int, optional
        The packed terms differentiated (default all): the cost of the Hessian grows with
        their number.
    """
    if hessian is not None and hessian not in ROLLOUT_HESSIANS:
        raise InputError(f"Expected hessian in {ROLLOUT_HESSIANS}, got {hessian!r}")
    inputs, res = _window_symbols(layout, horizon, integrator)
    terms = inputs[-1]
    wrt = terms if free is None else ca.vertcat(*[terms[i] for i in free])
    loss = 0.5 * ca.dot(res, res)
    names = ["loss", "grad"]
    if hessian is None:
        outputs = [loss, ca.gradient(loss, wrt)]
    elif hessian == "exact":
        hess, grad = ca.hessian(loss, wrt)
        outputs, names = [loss, grad, hess], [*names, "hess"]
    else:
        jt = ca.jacobian(res, wrt).T  # reverse mode: d H sweeps of one window
        outputs, names = [loss, jt @ res, jt], [*names, "jt"]
    return ca.Function("window_derivatives", list(inputs), outputs,
                       ["x0", "dt", "y", "c", "xs", "terms"], names)


def _terms_maps(layout: Layout, floor: float, delta: float, free_theta: np.ndarray) -> tuple:
    """SX Functions of ``(theta, margin, metric)``: the packed terms with the stability
    constraints ``g`` (those of the MSE problem: the same :func:`component_terms`); the
    Jacobian of the terms that depend on ``theta[free_theta]`` and ``(.., a) ->
    Hess_theta(a . those terms)``; and their indices."""
    theta = ca.SX.sym("theta", layout.size)
    margin, metric = ca.SX.sym("margin"), ca.SX.sym("metric", layout.n_dims ** 2)
    terms, g = component_terms(theta, layout, floor, margin, delta, metric)
    jac = ca.jacobian(terms, theta)
    pattern = np.array(ca.DM(jac.sparsity(), 1.0))
    free = tuple(int(i) for i in np.flatnonzero(pattern[:, free_theta].any(axis=1)))
    t_free = ca.vertcat(*[terms[i] for i in free])
    a = ca.SX.sym("a", len(free))
    inputs = [theta, margin, metric]
    return (ca.Function("rollout_terms", inputs, [terms, g]),
            ca.Function("rollout_terms_jac", inputs, [jac[list(free), :]]),
            ca.Function("rollout_terms_hess", [*inputs, a],
                        [ca.hessian(ca.dot(a, t_free), theta)[0]]), free)


@dataclass
class RolloutGraph:
    """The rollout term in ``(theta, p)`` (MX): value, gradient, the Hessian as a function of
    the objective's multiplier, and the stability constraints ``g``."""

    f: ca.MX
    grad: ca.MX
    hessian: object  # callable: lam (MX scalar) -> MX (n_theta, n_theta)
    g: ca.MX


def rollout_graph(layout: Layout, windows: WindowVector, theta, p_r, xs, stab_mx: tuple,
                  floor: float, delta: float, integrator: str = "rk4", hessian: str = "exact",
                  free_theta: np.ndarray | None = None) -> RolloutGraph:
    """``J_roll(theta)`` with its structured gradient and Hessian.

    ``H = Jc^T (sum_w H_w) Jc + Hess_theta(a . terms(theta))`` with ``Jc = d terms / d theta``,
    ``H_w`` each window's Hessian in the terms and ``a = lam sum_w grad_w`` (the second part
    dropped for Gauss-Newton).  Only the terms that depend on ``theta[free_theta]`` are
    differentiated, so the gradient and Hessian are exact in those entries of ``theta`` (the
    decision variables; the others are held fixed by the caller).

    Parameters
    ----------
    layout : Layout
    windows : WindowVector
    theta : casadi.MX, shape (layout.size, 1)
    p_r : casadi.MX, shape (windows.size, 1)
    xs : casadi.MX, shape (n_dims, 1)
        The attractor (scaled units).
    stab_mx : tuple
        ``(margin, vec P)`` from the MSE problem's parameters.
    floor, delta : float
    integrator : {"euler", "rk4"}
    hessian : {"exact", "gauss-newton"}
    free_theta : ndarray of bool, shape (layout.size,), optional
        The decision variables (default all of ``theta``).
    """
    W, H = windows.n_windows, windows.horizon
    X0, DT, Y, C = windows.split(p_r)
    free_theta = np.ones(layout.size, bool) if free_theta is None else np.asarray(free_theta, bool)
    terms_fun, jac_fun, curv_fun, free = _terms_maps(layout, floor, delta, free_theta)
    terms, g = terms_fun(theta, *stab_mx)
    loss = window_loss_function(layout, H, integrator).map("windows", "serial", W, [4, 5], [0])
    first = window_derivatives_function(layout, H, integrator, None, free).map(
        "windows_grad", "serial", W, [4, 5], [0, 1])
    jac = jac_fun(theta, *stab_mx)
    grad = jac.T @ first(X0, DT, Y, C, xs, terms)[1]
    if hessian == "exact":
        second = window_derivatives_function(layout, H, integrator, hessian, free).map(
            "windows_hess", "serial", W, [4, 5], [0, 1, 2])
    else:  # the windows' residual Jacobians side by side, (n_free, d H W)
        second = window_derivatives_function(layout, H, integrator, hessian, free).map(
            "windows_jac", "serial", W, [4, 5], [0, 1])

    def hess_of(lam):
        _, g_t, h_t = second(X0, DT, Y, C, xs, terms)
        if hessian != "exact":
            return lam * (jac.T @ (h_t @ h_t.T) @ jac)
        return lam * (jac.T @ h_t @ jac) + curv_fun(theta, *stab_mx, lam * g_t)

    return RolloutGraph(loss(X0, DT, Y, C, xs, terms), grad, hess_of, g)


# ------------------------------------------------------------------ the refinement NLP
def free_variables(layout: Layout, variables: str = "linear") -> np.ndarray:
    """Mask (layout.size,) of the entries of ``theta`` a refinement changes.

    Parameters
    ----------
    layout : Layout
    variables : {"linear", "all"}
        The blocks of the ``A_k`` (the gating and a learned ``P`` held), or all of ``theta``.
    """
    if variables not in ROLLOUT_VARIABLES:
        raise InputError(f"Expected variables in {ROLLOUT_VARIABLES}, got {variables!r}")
    free = np.full(layout.size, variables == "all")
    for k in range(layout.n_components):
        free[layout.component_slices(k)["a"]] = True
    if layout.n_metric:
        free[layout.metric_slice] = variables == "all"
    return free

@dataclass
class RolloutProblem:
    """The refinement NLP: a :class:`~seds_casadi.nlp.problem.SEDSProblem` whose objective is
    ``s_v J_mse + s_r J_roll``, with the MSE problem it shares ``theta`` and ``g`` with.

    ``p = [p_mse, p_roll, s_v, s_r]``: the MSE problem's parameter vector, the windows'
    (:class:`WindowVector`) and the two weights.

    Attributes
    ----------
    problem : SEDSProblem
        What the solver is built from (its ``layout``, bounds and constraints are the MSE
        problem's).
    velocity : SEDSProblem
        The MSE problem (its ``parameters`` give ``p_mse``).
    windows : WindowVector
    integrator, hessian, variables : str
    parts : casadi.Function
        ``(theta, p) -> (J_mse, J_roll)``, unweighted.
    """

    problem: SEDSProblem
    velocity: SEDSProblem
    windows: WindowVector
    integrator: str
    hessian: str
    variables: str
    parts: ca.Function

    @property
    def free(self) -> np.ndarray:
        """Mask of the decision variables in ``theta`` (:func:`free_variables`)."""
        return free_variables(self.problem.layout, self.variables)

    def parameters(self, p_velocity: np.ndarray, p_windows: np.ndarray, velocity_scale: float,
                   rollout_scale: float) -> np.ndarray:
        """``p`` from the MSE problem's ``p``, the windows' (:meth:`WindowVector.assemble`) and
        the two weights."""
        return np.concatenate([p_velocity, p_windows, [velocity_scale, rollout_scale]])


def build_rollout_problem(n_components: int, n_dims: int, n_samples: int,
                          windows: WindowVector, *, margin: float = DEFAULT_MARGIN,
                          encoding: str = "auto", p_role: str = "identity",
                          integrator: str = "rk4", hessian: str = "exact",
                          variables: str = "linear",
                          density_weight: float | None = None) -> RolloutProblem:
    """Write the rollout refinement NLP (module docstring) for one structure.

    Parameters
    ----------
    n_components, n_dims, n_samples : int
        ``K``, ``d`` and the number ``T`` of pooled samples of the velocity term.
    windows : WindowVector
    margin : float
        User units (1/time); the MSE problem's.
    encoding : {"auto", "minors", "cholesky"}
    p_role : {"identity", "fixed", "joint"}
    integrator : {"euler", "rk4"}
    hessian : {"exact", "gauss-newton"}
        The rollout term's part of the Lagrangian's Hessian (the MSE part is exact).
    variables : {"linear", "all"}
        The decision variables (:func:`free_variables`; the caller holds the others by their
        bounds); the derivatives are exact in those.
    density_weight : float, optional
        The MSE term's density weight (default
        :data:`~seds_casadi.nlp.settings.DEFAULT_DENSITY_WEIGHT`).
    """
    if windows.n_dims != n_dims:
        raise InputError(f"Expected windows with n_dims={n_dims}, got {windows.n_dims}")
    velocity = build_problem(n_components, n_dims, n_samples, "mse", margin, encoding,
                             p_role=p_role, density_weight=density_weight)
    layout, pv = velocity.layout, velocity.parameter_vector
    theta = ca.MX.sym("theta", layout.size)
    p = ca.MX.sym("p", pv.size + windows.size + 2)
    p_v, p_r = p[:pv.size], p[pv.size:pv.size + windows.size]
    stab_mx = (pv.metric_part(p_v)[1], pv.metric_part(p_v)[0])
    roll = rollout_graph(layout, windows, theta, p_r, pv.split(p_v)[2], stab_mx,
                         velocity.cov_floor, velocity.delta, integrator, hessian,
                         free_variables(layout, variables))
    combined, parts = _combined(velocity, roll, theta, p, p_v)
    return RolloutProblem(combined, velocity, windows, integrator, hessian, variables, parts)


def _combined(velocity: SEDSProblem, roll: RolloutGraph, theta, p, p_v) -> tuple:
    """The SEDSProblem of ``s_v J_mse + s_r J_roll`` (``s_v, s_r`` the last two entries of
    ``p``) with the MSE problem's constraints, its structured gradient and Lagrangian
    Hessians, and the Function of the two unweighted terms."""
    s_v, s_r = p[-2], p[-1]
    # the MSE value from its differentiable graph (its grad_f kernel is compiled, without AD)
    f_v = ca.Function("mse_f", [velocity.nlp["x"], velocity.nlp["p"]],
                      [velocity.nlp["f"]])(theta, p_v)
    f = s_v * f_v + s_r * roll.f
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", velocity.lbg.shape[0])
    h_r = roll.hessian(lam_f * s_r)
    names, args = ["x", "p", "lam_f", "lam_g"], [theta, p, lam_f, lam_g]
    hess_lag = ca.Function("nlp_hess_l", args, [velocity.hess_lag(theta, p_v, lam_f * s_v, lam_g)
                                                + ca.triu(h_r)], names, ["triu_hess_gamma_x_x"])
    hess_full = ca.Function("nlp_hess_l", args, [velocity.hess_full(theta, p_v, lam_f * s_v, lam_g)
                                                 + h_r], names, ["hess_gamma_x_x"])
    grad = s_v * velocity.grad_f(theta, p_v)[1] + s_r * roll.grad
    grad_f = ca.Function("nlp_grad_f", [theta, p], [f, grad], ["x", "p"], ["f", "grad_f_x"])
    eval_fg = ca.Function("eval_fg", [theta, p], [f, roll.g], ["theta", "p"], ["f", "g"])
    parts = ca.Function("rollout_parts", [theta, p], [f_v, roll.f], ["theta", "p"],
                        ["velocity", "rollout"])
    problem = SEDSProblem(velocity.layout, velocity.n_samples, velocity.margin, velocity.delta,
                          velocity.cov_floor, velocity.density_weight,
                          {"x": theta, "p": p, "f": f, "g": roll.g}, velocity.lbg, velocity.ubg,
                          eval_fg, velocity.minor_rows, hess_lag, hess_full, None, grad_f)
    return problem, parts
