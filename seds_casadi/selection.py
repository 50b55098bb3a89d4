"""Multi-start and model selection on top of :func:`seds_casadi.solve.solve`.

- Multi-start: ``n_starts`` EM seeds, each made feasible by Algorithm 1 and solved with
  the one built NLP (:class:`seds_casadi.problem.SEDSProblem` is reused, so the symbolic
  build is paid once per ``K``); the best objective among feasible, certified results wins.
- Model selection: for SEDS-Likelihood, BIC (eq. 22) of the solved SEDS models over a ``K``
  range; for MSE and direction, whose objectives are not likelihoods, ``K`` comes from the
  BIC of the unconstrained EM fit.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._checks import check_positive_int
from ._io import quiet
from .exceptions import InputError
from .init import DEFAULT_REG_COVAR, fit_em, select_k_bic, stabilize
from .model import parameter_count
from .problem import build_problem
from .solve import DEFAULT_MARGIN, SolveResult, solve
from .verify import is_certified


@dataclass
class StartRecord:
    """One start of a multi-start run, for solve.json."""

    n_components: int
    seed: int
    status: str
    objective_value: float
    initial_objective_value: float
    iterations: int
    solve_s: float
    certified: bool

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class FitOutcome:
    """The chosen solve and everything that led to it.

    Attributes
    ----------
    result : SolveResult
        The best start at the chosen ``K``.
    certified : bool
        Theorem 1 certificate of ``result.model`` (:func:`seds_casadi.verify.is_certified`).
    starts : list of StartRecord
    bic : dict[int, float] or None
        BIC curve over ``K`` (SEDS BIC for likelihood, EM BIC otherwise).
    bic_source : str or None
        ``"seds-likelihood"`` or ``"em"``.
    build_s : dict[int, float]
        Symbolic build time per ``K``.
    """

    result: SolveResult
    certified: bool
    starts: list = field(default_factory=list)
    bic: dict | None = None
    bic_source: str | None = None
    build_s: dict = field(default_factory=dict)
    wall_s: float = 0.0

    @property
    def n_components(self) -> int:
        return self.result.model.n_components

    @property
    def k_at_range_edge(self) -> bool:
        return bool(self.bic) and self.n_components == max(self.bic) and len(self.bic) > 1

    def to_dict(self) -> dict:
        return {
            "n_components": self.n_components,
            "certified": self.certified,
            "starts": [s.to_dict() for s in self.starts],
            "bic": None if self.bic is None else {str(k): v for k, v in self.bic.items()},
            "bic_source": self.bic_source,
            "k_at_range_edge": self.k_at_range_edge,
            "build_s": {str(k): v for k, v in self.build_s.items()},
            "wall_s": self.wall_s,
        }


def multistart(X, Xd, attractor, n_components: int, *, objective: str = "likelihood",
               n_starts: int = 1, seed: int = 0, margin: float = DEFAULT_MARGIN,
               encoding: str = "minors", solver: str = "ipopt", solver_options: dict | None = None,
               reg_covar: float = DEFAULT_REG_COVAR, log=quiet,
               log_dir: Path | None = None) -> FitOutcome:
    """Solve from ``n_starts`` EM seeds (``seed``, ``seed + 1``, ...) and keep the best.

    Parameters
    ----------
    X, Xd : ndarray, shape (n_samples, n_dims)
    attractor : ndarray, shape (n_dims,)
    log_dir : Path, optional
        Where the best start's solver log is copied (as the solver named it).

    Returns
    -------
    FitOutcome
    """
    n_starts = check_positive_int("n_starts", n_starts)
    t0 = time.perf_counter()
    X, Xd = np.asarray(X, float), np.asarray(Xd, float)
    t_build = time.perf_counter()
    problem = build_problem(n_components, X.shape[1], X.shape[0], objective=objective,
                            margin=margin, encoding=encoding)
    build_s = time.perf_counter() - t_build
    best = None
    starts = []
    with tempfile.TemporaryDirectory(prefix="seds-starts-") as tmp:
        for s in range(n_starts):
            start_seed = seed + s
            em = fit_em(X, Xd, n_components, attractor=attractor, random_state=start_seed,
                        reg_covar=reg_covar)
            initial = stabilize(em, attractor, margin=margin)
            out = Path(tmp) / f"start{s}"
            out.mkdir()
            result = solve(X, Xd, attractor, initial, objective=objective, margin=margin,
                           encoding=encoding, solver=solver, solver_options=solver_options,
                           out_dir=out, problem=problem, seed=start_seed)
            certified = is_certified(result.model, margin)
            starts.append(StartRecord(n_components, start_seed, result.status,
                                      float(result.objective_value),
                                      float(result.initial_objective_value), int(result.iterations),
                                      float(result.timings.get("solve_s", np.nan)), certified))
            log(f"K={n_components} start {s + 1}/{n_starts} (seed {start_seed}): {result.status}, "
                f"objective {result.objective_value:.6g} after {result.iterations} iterations"
                + ("" if certified else ", NOT certified"))
            key = (certified, -result.objective_value)
            if best is None or key > best[0]:
                best = (key, result, certified, out)
        _, result, certified, out = best
        if log_dir is not None:
            _copy_logs(out, log_dir, result)
    return FitOutcome(result, certified, starts, build_s={n_components: build_s},
                      wall_s=time.perf_counter() - t0)


def _copy_logs(src: Path, dst: Path, result: SolveResult) -> None:
    """Copy a start's solver log(s) into ``dst`` and point ``result.log_path`` there."""
    dst.mkdir(parents=True, exist_ok=True)
    for path in src.iterdir():
        if path.suffix == ".log":
            shutil.copy(path, dst / path.name)
    if result.log_path is not None:
        result.log_path = str(dst / Path(result.log_path).name)


def seds_bic(result: SolveResult, X, Xd) -> float:
    """BIC (eq. 22) of a SEDS-Likelihood model: ``T J + (n_p / 2) log T``, ``n_p`` from DESIGN.md."""
    T = np.asarray(X).shape[0]
    J = -float(np.mean(result.model.log_likelihood(X, Xd)))
    n_p = parameter_count(result.model.n_components, result.model.n_dims, "likelihood")
    return T * J + 0.5 * n_p * np.log(T)


def fit_seds(X, Xd, attractor, *, n_components: int | None = None, k_range=None,
             objective: str = "likelihood", n_starts: int = 1, seed: int = 0,
             margin: float = DEFAULT_MARGIN, encoding: str = "minors", solver: str = "ipopt",
             solver_options: dict | None = None, reg_covar: float = DEFAULT_REG_COVAR,
             log=quiet, log_dir: Path | None = None) -> FitOutcome:
    """SEDS at a fixed ``K`` (``n_components``) or with ``K`` chosen over ``k_range``.

    Parameters
    ----------
    k_range : tuple (k_min, k_max), optional
        Inclusive.  Exactly one of ``n_components`` and ``k_range`` is given.

    Returns
    -------
    FitOutcome
    """
    if (n_components is None) == (k_range is None):
        raise InputError("Expected exactly one of n_components and k_range")
    t0 = time.perf_counter()
    common = dict(objective=objective, n_starts=n_starts, seed=seed, margin=margin,
                  encoding=encoding, solver=solver, solver_options=solver_options,
                  reg_covar=reg_covar, log=log)
    if n_components is not None:
        outcome = multistart(X, Xd, attractor, check_positive_int("n_components", n_components),
                             log_dir=log_dir, **common)
        outcome.wall_s = time.perf_counter() - t0
        return outcome
    k_min, k_max = (check_positive_int("k_range[0]", k_range[0]),
                    check_positive_int("k_range[1]", k_range[1]))
    if k_min > k_max:
        raise InputError(f"Expected k_range with k_min <= k_max, got {tuple(k_range)}")
    ks = [k for k in range(k_min, k_max + 1) if k <= len(X)]
    if not ks:
        raise InputError(f"No K in {k_min}..{k_max} fits {len(X)} samples")
    if objective != "likelihood":
        best_k, curve, _ = select_k_bic(X, Xd, ks, attractor=attractor, random_state=seed,
                                        reg_covar=reg_covar)
        log(f"K={best_k} from the BIC of the EM fit over {k_min}..{k_max} ({objective} objective)")
        outcome = multistart(X, Xd, attractor, best_k, log_dir=log_dir, **common)
        outcome.bic, outcome.bic_source = curve, "em"
        outcome.wall_s = time.perf_counter() - t0
        return outcome
    outcomes, curve = {}, {}
    with tempfile.TemporaryDirectory(prefix="seds-ksweep-") as tmp:
        for k in ks:
            log(f"K sweep: K={k} ({ks.index(k) + 1}/{len(ks)})")
            outcomes[k] = multistart(X, Xd, attractor, k, log_dir=Path(tmp) / f"K{k}", **common)
            curve[k] = seds_bic(outcomes[k].result, X, Xd) if outcomes[k].certified else np.inf
        best_k = min(curve, key=curve.get)
        if not np.isfinite(curve[best_k]):
            best_k = min(ks, key=lambda k: outcomes[k].result.objective_value)
        log(f"BIC chose K={best_k}" + (" (top of the range: a larger K may fit better)"
                                       if best_k == ks[-1] and len(ks) > 1 else ""))
        chosen = outcomes[best_k]
        if log_dir is not None:
            _copy_logs(Path(tmp) / f"K{best_k}", log_dir, chosen.result)
    chosen.bic = {k: (v if np.isfinite(v) else None) for k, v in curve.items()}
    chosen.bic_source = "seds-likelihood"
    chosen.starts = [s for k in ks for s in outcomes[k].starts]
    chosen.build_s = {k: outcomes[k].build_s[k] for k in ks}
    chosen.wall_s = time.perf_counter() - t0
    return chosen
