"""The solvers of a SEDS NLP: Ipopt and sqpmethod with their defaults, what their return
statuses mean (:data:`STATUS_TABLE`), the iteration recorder that keeps the best feasible
iterate, and the built ``nlpsol`` (one per problem and options)."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import tempfile
import time
import weakref
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..core.exceptions import InputError
from ..core.status import INFEASIBLE, OPTIMAL, OPTIMAL_INACCURATE, SOLVER_ERROR, USER_LIMIT
from .settings import HESSIANS
from .solver_options import check_solver_options

PROGRESS_INTERVAL_S = 1.0  # a long solve logs one line this often (iteration, objective, violation)
STATUS_TABLE = {  # the solver's return_status -> core.status
    # Ipopt (ApplicationReturnStatus as CasADi spells it)
    "Solve_Succeeded": OPTIMAL,
    "Solved_To_Acceptable_Level": OPTIMAL_INACCURATE,
    "Search_Direction_Becomes_Too_Small": OPTIMAL_INACCURATE,
    "Feasible_Point_Found": OPTIMAL_INACCURATE,
    "Maximum_Iterations_Exceeded": USER_LIMIT,
    "Maximum_CpuTime_Exceeded": USER_LIMIT,
    "Maximum_WallTime_Exceeded": USER_LIMIT,
    "User_Requested_Stop": USER_LIMIT,
    "Infeasible_Problem_Detected": INFEASIBLE,
    "Diverging_Iterates": SOLVER_ERROR,
    "Restoration_Failed": SOLVER_ERROR,
    "Error_In_Step_Computation": SOLVER_ERROR,
    "Not_Enough_Degrees_Of_Freedom": SOLVER_ERROR,
    "Invalid_Problem_Definition": SOLVER_ERROR,
    "Invalid_Option": SOLVER_ERROR,
    "Invalid_Number_Detected": SOLVER_ERROR,
    "Unrecoverable_Exception": SOLVER_ERROR,
    "NonIpopt_Exception_Thrown": SOLVER_ERROR,
    "Insufficient_Memory": SOLVER_ERROR,
    "Internal_Error": SOLVER_ERROR,
    # sqpmethod
    "Solve_Succeeded_SQP": OPTIMAL,
    "Maximum_Iterations_Exceeded_SQP": USER_LIMIT,
    "Search_Direction_Becomes_Too_Small_SQP": OPTIMAL_INACCURATE,
    "QP_Failure": SOLVER_ERROR,
    "Infeasible_Problem_Detected_SQP": INFEASIBLE,
}
_UNIFIED = {"SOLVER_RET_SUCCESS": OPTIMAL, "SOLVER_RET_LIMITED": USER_LIMIT,
            "SOLVER_RET_INFEASIBLE": INFEASIBLE}


def map_status(raw: str, unified: str | None = None) -> str:
    """One of :data:`seds_casadi.core.status.STATUSES` for a solver's own ``return_status``
    (unknown: solver_error).

    Parameters
    ----------
    raw : str
        The solver's ``return_status``.
    unified : str, optional
        CasADi's ``unified_return_status``, for statuses the table does not know.
    """
    if raw in STATUS_TABLE:
        return STATUS_TABLE[raw]
    return _UNIFIED.get(unified or "", SOLVER_ERROR)


IPOPT_DEFAULTS = {
    "tol": 1e-6,
    "acceptable_tol": 1e-4,
    "acceptable_iter": 0,  # no early "acceptable" exit: degenerate fits (redundant components)
    # otherwise stop at 1e-4 with a worse objective than the 1e-6 solution
    "constr_viol_tol": 1e-10,
    "max_iter": 3000,  # Ipopt's own default; degenerate LASA optima (priors ~1e-4, components on
    # the stability boundary) need 529-744 iterations (docs/theory.md section 5)
    "mu_strategy": "monotone",  # adaptive stalled on LASA CShape (500 iterations)
    "print_level": 0,
    "file_print_level": 5,
    "print_timing_statistics": "yes",
    "sb": "yes",
}
SQP_DEFAULTS = {
    "qpsol": "qpoases",
    "qpsol_options": {"printLevel": "none", "error_on_fail": False},
    "convexify_strategy": "regularize",
    "max_iter": 200,
    "tol_pr": 1e-9,
    "tol_du": 1e-6,
    "print_header": True,
    "print_iteration": True,
    "print_status": True,
}


class IterationRecorder(ca.Callback):
    """Iteration callback: keeps the best feasible iterate (lowest objective).

    An iterate is feasible when every minor is at least half of ``delta`` above zero
    (``g >= lbg / 2`` on the rows ``minor_rows``), which already implies condition (b) with
    the margin; the caller re-checks the returned model in user units.
    """

    def __init__(self, nx: int, ng: int, np_: int, lbg: np.ndarray, ubg: np.ndarray,
                 minor_rows: np.ndarray):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.np_ = nx, ng, np_
        self.lbg, self.ubg = lbg, ubg
        self.threshold = np.where(minor_rows, 0.5 * lbg, -np.inf)
        self.log = None  # a progress callback, set per solve
        self.reset()
        self.construct("iteration_recorder", {})

    def reset(self, log=None) -> None:
        """Forget the last solve; ``log`` gets a progress line about every second.

        Parameters
        ----------
        log : callable, optional
            Progress lines of the next solve.
        """
        self.log = log
        self._last_line = time.perf_counter()
        self.interrupted = False
        self.count = 0
        self.best_f = np.inf
        self.best_x: np.ndarray | None = None
        self.best_iter = -1

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        if name.startswith("lam_"):  # unused: empty, so that no multipliers reach Python
            return ca.Sparsity(0, 0)
        return ca.Sparsity.dense({"x": self.nx, "g": self.ng, "f": 1}[name], 1)

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        """The iterate as buffers (no conversion to DM): ``x``, ``f``, ``g``; the output 0."""
        def view(i):
            return np.zeros(0) if arg[i] is None else np.frombuffer(arg[i], dtype=float)

        self.record(view(0), float(view(1)[0]), view(2))
        np.frombuffer(res[0], dtype=float)[:] = 0.0
        return 0

    def eval(self, arg):
        self.record(np.asarray(arg[0]).ravel(), float(arg[1]), np.asarray(arg[2]).ravel())
        return [0]

    def record(self, x: np.ndarray, f: float, g: np.ndarray) -> None:
        """Keep ``x`` if it is the lowest feasible iterate so far; log progress."""
        if np.isfinite(f) and f < self.best_f and (g.size == 0 or np.all(g >= self.threshold)):
            self.best_f = f
            self.best_x = np.array(x, dtype=float)
            self.best_iter = self.count
        self.count += 1
        if self.log is not None and time.perf_counter() - self._last_line >= PROGRESS_INTERVAL_S:
            self._last_line = time.perf_counter()
            viol = float(np.max(np.maximum(self.lbg - g, g - self.ubg), initial=0.0)) if g.size else 0.0
            self.log(f"  iteration {self.count}: objective {f:.6g} (scaled units), "
                     f"constraint violation {max(viol, 0.0):.2e}")


@dataclass
class BuiltSolver:
    """An ``nlpsol`` with its recorder and private log file (reused across solves).

    Parameters
    ----------
    kind : str
    function : casadi.Function
        The ``nlpsol``.
    recorder : IterationRecorder
    options : dict
    build_s : float
    log_file : str, optional
        Ipopt's private log.
    header : str
        What sqpmethod printed when it was built.
    n_solves : int
        Solves run with it.
    """

    kind: str
    function: ca.Function
    recorder: IterationRecorder
    options: dict
    build_s: float
    log_file: str | None
    header: str = ""
    n_solves: int = 0


def _merge(defaults: dict, options: dict) -> dict:
    out = dict(defaults)
    for k, v in options.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = {**out[k], **v}
        else:
            out[k] = v
    return out


def build_solver(problem, kind: str, options: dict) -> BuiltSolver:
    """An ``nlpsol`` of ``kind`` for a :class:`~seds_casadi.nlp.problem.SEDSProblem`, with the
    iteration recorder and a private log file; the user's ``options`` merged over the defaults."""
    check_solver_options(kind, options)  # one line naming the option, before the build
    options = dict(options)
    recorder = IterationRecorder(problem.layout.size, problem.lbg.shape[0], problem.nlp["p"].shape[0],
                                 problem.lbg, problem.ubg, problem.minor_rows)
    derivatives = _derivative_options(problem, kind, options)
    # the solver's own objective has no derivatives: only with the structured ones handed over
    own = "grad_f" in derivatives and ("hess_lag" in derivatives or kind == "ipopt-lbfgs")
    nlp = problem.solver_nlp if own else problem.nlp
    if own:  # lam_p (unused) would differentiate the objective in p
        derivatives.update(calc_lam_p=False, no_nlp_grad=True)
    common = dict(derivatives, iteration_callback=recorder,
                  expand=bool(options.pop("expand", False)),  # SX expansion costs ~1 s of build
                  print_time=False)
    log_file = None
    if kind.startswith("ipopt"):
        ip = _merge(IPOPT_DEFAULTS, options)
        if kind == "ipopt-lbfgs":
            ip.setdefault("hessian_approximation", "limited-memory")
        log_file = os.path.join(tempfile.mkdtemp(prefix="seds_ipopt_"), "ipopt.log")
        ip["output_file"] = log_file
        opts, plugin = {**common, "ipopt": ip}, "ipopt"
    else:
        opts, plugin = {**common, **_merge(SQP_DEFAULTS, options)}, "sqpmethod"
    t0 = time.perf_counter()
    banner = io.StringIO()  # sqpmethod / qpOASES print their headers at build time
    try:
        with contextlib.redirect_stdout(banner):
            function = ca.nlpsol("seds_" + kind.replace("-", "_"), plugin, nlp, opts)
    except RuntimeError as exc:  # what the one-option checks cannot see, e.g. a combination
        reason = " ".join(str(exc).split("\n")[-1:]).strip()
        raise InputError(f"solver options {options}: expected options {kind} accepts together, "
                         f"got {reason}") from None
    built = BuiltSolver(kind, function, recorder, opts, time.perf_counter() - t0, log_file,
                        header=banner.getvalue())
    if log_file is not None:
        weakref.finalize(built, shutil.rmtree, os.path.dirname(log_file), True)
    return built


def _derivative_options(problem, kind: str, options: dict) -> dict:
    """The structured Hessian and gradient the solver is handed (``options`` loses the keys
    ``structured_hessian`` and ``hessian``, which are this package's, not the solver's)."""
    # False: CasADi's own AD for the gradient and Hessian (a reference for tests and checks)
    structured = bool(options.pop("structured_hessian", True))
    hessian = options.pop("hessian", "exact")
    if hessian not in HESSIANS or (hessian == "gauss-newton" and problem.gauss_newton is None):
        raise InputError(f"Expected option hessian in {HESSIANS} ('gauss-newton' for mse only), "
                         f"got {hessian!r} for objective {problem.objective!r}")
    pair = problem.gauss_newton if hessian == "gauss-newton" else (problem.hess_lag,
                                                                    problem.hess_full)
    out = {}
    if structured and pair[0] is not None and kind != "ipopt-lbfgs":
        out["hess_lag"] = pair[0] if kind == "ipopt" else pair[1]
    if structured and problem.grad_f is not None and kind.startswith("ipopt"):
        out["grad_f"] = problem.grad_f
    return out
