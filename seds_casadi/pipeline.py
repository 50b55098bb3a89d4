"""Problem file -> run folder: the job behind ``seds-casadi solve``.

Everything is computed first and written last, into a staging folder that is moved
into place whole, so bad input or a crash leaves no half-written run folder.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

from ._io import jsonable, quiet, write_json_atomic
from ._versions import library_versions
from .errors import SOLVED_STATUSES, outcome_code, stage
from .init import fit_em, select_k_bic
from .problem_file import ProblemSpec, load_problem_data, parse_problem
from .rundir import RunFolder


def fit_em_problem(spec: ProblemSpec, demos, log=quiet):
    """Unconstrained GMR (``kind = "em"``): EM at a fixed K or K by BIC.

    Returns
    -------
    model : GMM
    record : dict
        What ran, for solve.json.
    """
    m = spec["model"]
    t0 = time.perf_counter()
    record = {"objective": "em", "seed": m["seed"], "reg_covar": m["reg_covar"]}
    if m["k_range"] is not None:
        k_min, k_max = m["k_range"]
        log(f"EM: choosing K by BIC over {k_min}..{k_max}")
        best, curve, fits = select_k_bic(demos.X, demos.Xd, range(k_min, k_max + 1),
                                         attractor=demos.target, random_state=m["seed"],
                                         reg_covar=m["reg_covar"])
        model = fits[best]
        record["bic"] = {str(k): v for k, v in curve.items()}
        record["k_at_range_edge"] = best == max(curve)
        if record["k_at_range_edge"]:
            log(f"note: BIC chose K={best}, the top of the range; a larger K may fit better")
    else:
        model = fit_em(demos.X, demos.Xd, m["n_components"], attractor=demos.target,
                       random_state=m["seed"], reg_covar=m["reg_covar"])
    record["n_components"] = model.n_components
    record["train_time_s"] = time.perf_counter() - t0
    record["status"] = "optimal" if model.meta.get("converged", True) else "user_limit"
    return model, record


def fit_seds_problem(spec: ProblemSpec, demos, log=quiet, log_dir: Path | None = None):
    """SEDS (likelihood / mse / direction) as the problem file asks: multi-start, K sweep.

    Returns
    -------
    model : GMM
    record : dict
        solve.json content: the chosen solve's own record plus starts and BIC curve.
    """
    from .problem_file import load_init_model
    from .selection import fit_seds
    from .solve import DEFAULT_MARGIN

    m, c, sv = spec["model"], spec["constraints"], spec["solver"]
    solver = sv["name"]
    options = dict(spec["solver.sqp"] if solver == "sqp" else spec["solver.ipopt"])
    margin = DEFAULT_MARGIN if c["margin"] is None else c["margin"]
    fit = fit_seds
    if demos.meta.get("order") == 2:  # [data] order = 2: per-block scaled states
        from .second_order import fit_states as fit
    outcome = fit(demos.X, demos.Xd, demos.target, n_components=m["n_components"],
                       k_range=m["k_range"], objective=spec["objective"]["kind"],
                       n_starts=m["n_starts"], seed=m["seed"], margin=margin,
                       encoding=c["encoding"], solver=solver, solver_options=options or None,
                       reg_covar=m["reg_covar"], log=log, log_dir=log_dir,
                       lyapunov=c["lyapunov"], lyapunov_solve=c["lyapunov_solve"],
                       n_jobs=sv["n_jobs"], init_model=load_init_model(spec),
                       initial_guess=m["initial_guess"],
                       density_weight=spec["objective"]["density_weight"])
    result = outcome.result
    if sv["strict"] and result.status != "optimal":  # strict: "optimal" only, as solve(strict=True)
        from .exceptions import SolverError

        raise SolverError(f"solver status {result.status} ({result.raw_status}) and strict = true "
                          "(which accepts 'optimal' only)")
    record = dict(result.to_dict(), selection=outcome.to_dict(), seed=m["seed"],
                  n_starts=m["n_starts"], margin=margin)
    record["train_time_s"] = outcome.wall_s
    if result.log_path:
        record["log_path"] = Path(result.log_path).name  # relative to the run folder
    if outcome.k_at_range_edge:
        log(f"note: BIC chose K={outcome.n_components}, the top of the range")
    return result.model, record


def run_problem(problem_path: Path, out_dir, log=quiet, force: bool = False) -> dict:
    """Solve the problem file, verify the model and write the run folder.

    ``out_dir`` is checked before any work (:class:`~seds_casadi.rundir.RunFolder`); files
    are staged beside it and moved in whole at the end.

    Returns
    -------
    dict
        ``status`` (solver status table entry), ``certified`` (bool), ``exit_code``,
        ``verdict`` (the verification statement) and ``accuracy``
        (:func:`~seds_casadi.accuracy.accuracy` on the training demos).

    Raises
    ------
    InputError, SolverError
        Nothing is written.  Any other exception is a bug: its ``seds_stage`` names the
        stage and ``seds_error_log`` the kept ``error.log``.
    """
    from .accuracy import accuracy
    from .report import write_report
    from .verify import verify

    t_start = time.perf_counter()
    with RunFolder(out_dir, force) as run:
        with stage("input"):
            spec = parse_problem(problem_path)
            demos = load_problem_data(spec)
        kind = spec["objective"]["kind"]
        log(f"data {spec.name!r}: {len(demos.demos)} demos, {demos.n_samples} samples, "
            f"d={demos.n_dims}; objective {kind}")
        with stage("solve"):
            if kind == "em":
                model, record = fit_em_problem(spec, demos, log)
                margin = 0.0
            else:
                model, record = fit_seds_problem(spec, demos, log, log_dir=run.path)
                margin = record["margin"]
        log(f"fitted K={model.n_components} in {record['train_time_s']:.2f} s; verifying")
        with stage("verify"):
            verification = verify(model, demos, margin=margin)
        with stage("accuracy"):
            table = accuracy(model, demos)
        code = outcome_code(record["status"], verification.certified)
        meta = dict(model.meta, data=spec.name, problem=str(problem_path),
                    verification=verification.statement)
        error = None
        if record["status"] not in SOLVED_STATUSES:
            meta["warning"] = (f"solver stopped with status {record['status']}: this is the best "
                               "feasible iterate, not an optimum")
            error = {"code": code, "stage": "solve", "message": meta["warning"], "type": "SolverStatus"}
            log(meta["warning"])
        with stage("report"):
            model = dataclasses.replace(model, meta=meta, order=demos.meta.get("order", 1))
            record.update(
                problem=str(problem_path), data={"name": spec.name, "n_demos": len(demos.demos),
                                                 "n_samples": demos.n_samples},
                versions=library_versions(), wall_time_s=time.perf_counter() - t_start,
                verification=verification.statement, accuracy=jsonable(table), exit_code=code,
                error=error,
            )
            model.save(run.path / "model.json")
            write_json_atomic(run.path / "solve.json", record)
            write_report(run.path, model, verification, demos=demos, title=spec.name, training=record,
                         accuracy=table, error=error)
            names = sorted(p.name for p in run.path.iterdir())
    log(f"wrote {run.shown}/: " + ", ".join(names))
    log(verification.statement)
    return {"status": record["status"], "certified": verification.certified, "exit_code": code,
            "verdict": verification.statement, "accuracy": table}
