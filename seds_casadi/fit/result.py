"""What one solve returns (:class:`SolveResult`, written as ``solve.json``) and what is read
from the solver's own statistics: the iteration history and Ipopt's timing block."""

from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..core.fileio import jsonable, write_text_atomic
from ..core.versions import library_versions
from ..model.gmm import GMM
from ..nlp.settings import DEFAULT_MARGIN


@dataclass
class SolveResult:
    """Outcome of :func:`~seds_casadi.fit.solve.solve` (all values JSON-ready through :meth:`to_dict`).

    Parameters
    ----------
    model : GMM
        User units.
    status, raw_status : str
        The status table's and the solver's own.
    returned_best_feasible : bool
    objective_value, initial_objective_value : float
        User units.
    iterations : int
    history : list of dict
        Per iteration: objective, inf_pr, inf_du, ...
    timings : dict
        Build, solve and the solver's own timings.
    constraint_values : list
        The stability constraints at the returned iterate.
    min_minor : float, optional
    lambda_max : list
        Per component, the largest generalised eigenvalue of ``(P A_k + A_k^T P, P)``.
    margin : float
    n_parameters, n_variables : int
        Free parameters (docs/design.md) and the decision vector's length.
    log_path : str, optional
        The solver log.
    log_text : str
        Its text.
    info : dict
        Scaled objectives, the scaling, the floors, ``p_role`` and ``P``, the seed, the
        options.
    """

    model: GMM
    status: str
    raw_status: str
    returned_best_feasible: bool
    objective_value: float
    initial_objective_value: float
    iterations: int
    history: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    constraint_values: list = field(default_factory=list)
    min_minor: float | None = None
    lambda_max: list = field(default_factory=list)
    margin: float = DEFAULT_MARGIN
    n_parameters: int = 0
    n_variables: int = 0
    log_path: str | None = None
    log_text: str = field(default="", repr=False)
    info: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """What goes in ``solve.json`` (the model itself goes in ``model.json``)."""
        out = asdict(self)
        out.pop("model")
        out.pop("log_text")
        out["versions"] = library_versions()
        return jsonable(out)

    def write(self, out_dir) -> Path:
        """Write ``solve.json`` (and the solver log, if not yet there) atomically."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        if self.log_text and self.log_path:
            log = Path(self.log_path)
            if not log.exists():
                write_text_atomic(log, self.log_text)
        path = out / "solve.json"
        write_text_atomic(path, json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n")
        return path


TIMING_RE = re.compile(r"^\s*(\w+)\.+:\s+[\d.]+ \(sys:\s+[\d.]+ wall:\s+([\d.]+)\)")


def ipopt_timing(log_text: str) -> dict:
    """Wall seconds of Ipopt's own timing statistics (last block in ``log_text``).

    Parameters
    ----------
    log_text : str
        Ipopt's log with ``print_timing_statistics``.

    Returns
    -------
    dict
        Section name (e.g. ``OverallAlgorithm``) -> wall seconds.
    """
    out = {}
    for line in log_text.splitlines():
        m = TIMING_RE.match(line)
        if m:
            out[m.group(1)] = float(m.group(2))
    return out


def iteration_history(stats: dict) -> list[dict]:
    """Per iteration, the objective and the solver's convergence measures.

    Parameters
    ----------
    stats : dict
        The solver's ``stats()``; its ``iterations`` entry holds one list per measure.

    Returns
    -------
    list of dict
        One dict per iteration: ``objective``, ``inf_pr``, ``inf_du``, ... (those recorded).
    """
    it = stats.get("iterations") or {}
    keys = [k for k in ("obj", "inf_pr", "inf_du", "mu", "alpha_pr", "d_norm", "step_size")
            if k in it]
    n = len(it.get("obj", []))
    return [{("objective" if k == "obj" else k): float(it[k][i]) for k in keys} for i in range(n)]
