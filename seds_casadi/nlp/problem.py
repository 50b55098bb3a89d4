"""The SEDS NLP: symbolic build once, solve many times.

``build_problem`` writes the NLP for a size and structure ``(K, d, T, objective, encoding)``;
the data (scaled positions and velocities, attractor) and the scaled margin are NLP
parameters, so :meth:`SEDSProblem.solver` builds each solver once and it serves every data
set of that size and every initial guess.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..core.checks import check_positive_int
from ..core.exceptions import InputError
from ..model.encodings import resolve_encoding
from .lagrangian import ObjectiveGraph, likelihood_graph, mse_graph, stability_symbols, structured_hessian
from .layout import OBJECTIVES, P_ROLES, Layout, ParameterVector
from .natural import data_feature_rows, data_features
from .objectives import component_terms, constraint_bounds, sample_function
from .scaling import Scaling
from .settings import (
    DEFAULT_COV_FLOOR,
    DEFAULT_DELTA,
    DEFAULT_DENSITY_WEIGHT,
    DEFAULT_MARGIN,
    RATE_BOUND,
    SOLVERS,
    check_density_weight,
)
from .solvers import BuiltSolver, build_solver

LOGIT_BOUND = float(np.log(1e6))
"""Bound on the prior logits (the last is 0): priors stay within a ratio of 1e6 of each other.

A redundant component otherwise drifts to a prior of ~1e-17, with a logit that never
converges (500 iterations on two-component fits of linear data).
"""


@dataclass
class SEDSProblem:
    """A symbolic SEDS NLP with the data as parameters.

    Parameters
    ----------
    eval_fg : casadi.Function
        ``(theta, p) -> (f, g)``.
    minor_rows : ndarray of bool
        The rows of ``g`` that are stability minors.
    hess_lag, hess_full : casadi.Function, optional
        The Lagrangian's Hessian, upper triangle (Ipopt) and full (sqpmethod).
    gauss_newton_builder : callable, optional
        Builds the Gauss-Newton pair (MSE).
    grad_f : casadi.Function, optional
        ``(x, p) -> (f, grad f)`` from the structure.
    solver_f : casadi.MX, optional
        The objective as the solver evaluates it (compiled kernels, no derivatives; None:
        ``nlp["f"]``).

    Attributes
    ----------
    layout : Layout
        Decision-vector index map.
    n_samples : int
    margin : float
        Stability margin in user units (scaled per data set: ``margin * pos / vel``).
    delta, cov_floor : float
        Minor floor and covariance floor (scaled units).
    density_weight : float
        Weight of the MSE objective's density term (0 for the other objectives).
    nlp : dict
        ``x``, ``p``, ``f``, ``g`` (CasADi MX).
    lbg, ubg : ndarray
        Constraint bounds.
    """

    layout: Layout
    n_samples: int
    margin: float
    delta: float
    cov_floor: float
    density_weight: float
    nlp: dict
    lbg: np.ndarray
    ubg: np.ndarray
    eval_fg: ca.Function
    minor_rows: np.ndarray
    hess_lag: ca.Function | None = None  # triu, for Ipopt
    hess_full: ca.Function | None = None  # symmetric, for sqpmethod
    gauss_newton_builder: object = None  # builds the (triu, full) Gauss-Newton Hessian, MSE only
    grad_f: ca.Function | None = None  # (x, p) -> (f, grad f) from the structure, for Ipopt
    solver_f: ca.MX | None = None  # nlp["f"] with compiled kernels, for the solver
    _solvers: dict = field(default_factory=dict, repr=False)
    _gauss_newton: tuple | None = field(default=None, repr=False)

    @property
    def gauss_newton(self) -> tuple | None:
        """``(triu, full)`` Gauss-Newton Lagrangian Hessian (MSE only), built on first use."""
        if self._gauss_newton is None and self.gauss_newton_builder is not None:
            self._gauss_newton = self.gauss_newton_builder()
        return self._gauss_newton

    @property
    def objective(self) -> str:
        return self.layout.objective

    @property
    def encoding(self) -> str:
        return self.layout.encoding

    @property
    def p_role(self) -> str:
        """How ``P`` enters the NLP (:data:`~seds_casadi.nlp.layout.P_ROLES`)."""
        return self.layout.p_role

    @property
    def parameter_vector(self) -> ParameterVector:
        d = self.layout.n_dims
        return ParameterVector(d, self.n_samples, data_feature_rows(self.objective, d))

    @property
    def solver_nlp(self) -> dict:
        """``nlp`` with the objective the solver evaluates (:attr:`solver_f`, the same
        function); ``nlp["f"]`` stays differentiable for checks and derived problems."""
        return self.nlp if self.solver_f is None else dict(self.nlp, f=self.solver_f)

    @property
    def n_variables(self) -> int:
        """Length of the decision vector."""
        return self.layout.size

    def scaling(self, X: np.ndarray, Xd: np.ndarray, attractor: np.ndarray) -> Scaling:
        """The scaling the problem applies to this data set."""
        return Scaling.from_data(X, Xd, attractor)

    def parameters(self, X: np.ndarray, Xd: np.ndarray, scaling: Scaling,
                   P: np.ndarray) -> np.ndarray:
        """NLP parameter vector (:class:`~seds_casadi.nlp.layout.ParameterVector`).

        Parameters
        ----------
        X, Xd : ndarray, shape (n_samples, n_dims)
            User units.
        P : ndarray, shape (n_dims, n_dims)
            The ``P`` of a ``"fixed"`` problem (unused by the other roles).
        """
        T, d = self.n_samples, self.layout.n_dims
        if X.shape != (T, d) or Xd.shape != (T, d):
            raise InputError(
                f"Expected X and Xd with shape ({T}, {d}) for this problem, got {X.shape} "
                f"and {Xd.shape}"
            )
        Xs, Xds = scaling.data(X, Xd)
        xs = np.zeros(d)
        return self.parameter_vector.assemble(Xs, Xds, xs, P, self.margin * scaling.rate,
                                              data_features(self.objective, Xs, Xds, xs))

    def bounds(self, theta0: np.ndarray, rate_bound: float = RATE_BOUND) -> tuple[np.ndarray, np.ndarray]:
        """Box bounds on ``theta``: prior logits within LOGIT_BOUND, the rates of ``A_k``
        within ``rate_bound`` (scaled units; see :data:`RATE_BOUND`).

        Parameters
        ----------
        theta0 : ndarray, shape (layout.size,)
            The start. The logits' box, and with the minors encoding the rates' box, is widened to
            contain it so that a feasible start stays feasible; with the Cholesky encoding
            every ``theta`` is stable, and a start outside the box is moved into it.
        rate_bound : float
            The bound (at most :data:`RATE_BOUND`; a control period asks for less).
        """
        lbx, ubx = np.full(self.layout.size, -np.inf), np.full(self.layout.size, np.inf)
        n_logits = self.layout.n_components - 1
        if n_logits:
            b = max(LOGIT_BOUND, 1.5 * float(np.abs(theta0[:n_logits]).max()))
            lbx[:n_logits], ubx[:n_logits] = -b, b
        boxes = rate_boxes(self.layout.n_dims, self.encoding, rate_bound)
        for k in range(self.layout.n_components):
            start = self.layout.component_slices(k)["a"].start
            for offset, size, b in boxes:
                idx = np.arange(start + offset, start + offset + size)
                if self.encoding == "minors":
                    b = max(b, 1.5 * float(np.abs(theta0[idx]).max()))
                lbx[idx], ubx[idx] = -b, b
        # a joint metric's factor needs no box: its trace is fixed by an equality constraint
        return lbx, ubx

    def solver(self, solver: str = "ipopt", options: dict | None = None) -> BuiltSolver:
        """A built solver, cached by ``(solver, options)``.

        Parameters
        ----------
        solver : {"ipopt", "ipopt-lbfgs", "sqp"}
        options : dict, optional
            The solver's own options (Ipopt options, or sqpmethod options), merged over
            the defaults; the key ``"expand"`` (bool) is CasADi's MX-to-SX expansion.
        """
        if solver not in SOLVERS:
            raise InputError(f"Expected solver in {SOLVERS}, got {solver!r}")
        options = dict(options or {})
        key = (solver, json.dumps(options, sort_keys=True, default=str))
        if key not in self._solvers:
            self._solvers[key] = build_solver(self, solver, options)
        return self._solvers[key]


def rate_boxes(d: int, encoding: str, rate_bound: float) -> list[tuple[int, int, float]]:
    """``(offset, size, bound)`` of the boxes on one component's ``A`` entries of ``theta``.

    Minors: the ``d^2`` entries of ``A_k`` within ``rate_bound``.  Cholesky: ``A = P^-1 (-L L^T
    - ... + S - S^T)``; ``|L|_F^2 <= rate_bound`` bounds the symmetric part's norm and
    ``|S - S^T|_F <= rate_bound`` the skew part's, by boxes on their entries.

    >>> [(o, n, round(b, 3)) for o, n, b in rate_boxes(2, "cholesky", 50.0)]
    [(0, 3, 4.082), (3, 1, 35.355)]
    """
    if encoding == "minors":
        return [(0, d * d, rate_bound)]
    n_tri, n_skew = d * (d + 1) // 2, d * (d - 1) // 2
    boxes = [(0, n_tri, math.sqrt(rate_bound / n_tri))]
    if n_skew:
        boxes.append((n_tri, n_skew, rate_bound / math.sqrt(2.0 * n_skew)))
    return boxes


def resolve_density_weight(objective: str, density_weight: float | None) -> float:
    """The density term's weight: :data:`DEFAULT_DENSITY_WEIGHT` for ``None`` and MSE, 0 for
    ``None`` and the other objectives; a given value is checked (``>= 0``, MSE only)."""
    if density_weight is None:
        return DEFAULT_DENSITY_WEIGHT if objective == "mse" else 0.0
    return check_density_weight(objective, density_weight)


def build_problem(n_components: int, n_dims: int, n_samples: int, objective: str = "likelihood",
                  margin: float = DEFAULT_MARGIN, encoding: str = "auto",
                  delta: float = DEFAULT_DELTA, cov_floor: float = DEFAULT_COV_FLOOR,
                  p_role: str = "identity", density_weight: float | None = None) -> SEDSProblem:
    """Write the SEDS NLP symbolically.

    Parameters
    ----------
    n_components, n_dims, n_samples : int
        ``K``, ``d`` and ``T``.
    objective : {"likelihood", "mse", "direction"}
    margin : float
        ``Vdot <= -margin V`` required per component, user units (1/time), ``>= 0``.
    encoding : {"auto", "minors", "cholesky"}
        ``"minors"``: Sylvester's leading minors of ``-(P A_k + A_k^T P) - margin P`` as
        explicit constraints ``>= delta``; ``"cholesky"``: ``A_k`` stable by construction
        (:mod:`seds_casadi.model.lyapunov`).
    delta : float
        Minor floor (``> 0``; non-strict minors admit indefinite matrices).
    cov_floor : float
        Covariance floor (``> 0``) in scaled units.
    p_role : {"identity", "fixed", "joint"}
        How the Lyapunov metric ``P`` enters: the paper's identity, an NLP parameter, or decision
        variables (``trace P = d``, ``cond P <= METRIC_COND_BOUND``).
    density_weight : float, optional
        MSE only: weight of the density term (:data:`DEFAULT_DENSITY_WEIGHT` if None; 0 is
        eq. 21 alone).  Other objectives take None or 0.

    Returns
    -------
    SEDSProblem
    """
    K = check_positive_int("n_components", n_components)
    d = check_positive_int("n_dims", n_dims)
    T = check_positive_int("n_samples", n_samples)
    if objective not in OBJECTIVES:
        raise InputError(f"Expected objective in {OBJECTIVES}, got {objective!r}")
    encoding = resolve_encoding(encoding, d)
    for name, value, low_ok in (("margin", margin, True), ("delta", delta, False),
                                ("cov_floor", cov_floor, False)):
        if not (np.isfinite(value) and (value >= 0 if low_ok else value > 0)):
            raise InputError(f"Expected {name} {'>=' if low_ok else '>'} 0, got {value!r}")
    if p_role not in P_ROLES:
        raise InputError(f"Expected p_role in {P_ROLES}, got {p_role!r}")
    density_weight = resolve_density_weight(objective, density_weight)
    layout = Layout(K, d, objective, encoding, p_role)

    pv = ParameterVector(d, T, data_feature_rows(objective, d))
    theta = ca.MX.sym("theta", layout.size)
    p = ca.MX.sym("p", pv.size)
    X, Xd, xs, _, margin_mx = pv.split(p)
    vec_metric = pv.metric_part(p)[0]
    stab_mx = (margin_mx, vec_metric)
    if objective == "likelihood":
        graph = likelihood_graph(layout, T, theta, p, xs, *pv.features(p), cov_floor, delta,
                                 stab_mx)
    elif objective == "mse":
        graph = mse_graph(layout, T, theta, p, X, Xd, xs, *pv.features(p), cov_floor, delta,
                          stab_mx, density_weight)
    else:
        theta_sx, stab_sx = ca.SX.sym("theta", layout.size), stability_symbols(layout)
        terms, g = component_terms(theta_sx, layout, cov_floor, stab_sx[0], delta, stab_sx[1])
        comp = ca.Function("components", [theta_sx, *stab_sx], [terms, g],
                           ["theta", "margin", "metric"], ["terms", "g"])
        mapped = sample_function(layout, objective).map("samples", "serial", T, [2, 3], [0])
        terms_mx, g_mx = comp(theta, *stab_mx)
        graph = ObjectiveGraph(mapped(X, Xd, xs, terms_mx) / T, g_mx, None,
                               structured_hessian(layout, T, theta, p, X, Xd, xs, theta_sx,
                                                  stab_sx, stab_mx, terms, g))
    lbg, ubg, minor_rows = constraint_bounds(layout, delta)
    f, g_mx = graph.f, graph.g
    eval_fg = ca.Function("eval_fg", [theta, p], [f, g_mx], ["theta", "p"], ["f", "g"])
    return SEDSProblem(layout, T, float(margin), float(delta), float(cov_floor), density_weight,
                       {"x": theta, "p": p, "f": f, "g": g_mx}, lbg, ubg, eval_fg, minor_rows,
                       *graph.hessians, graph.gauss_newton, graph.grad_f, graph.f_solver)
