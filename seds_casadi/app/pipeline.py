"""Problem file -> run folder: the job behind ``seds-casadi solve``.

Everything is computed first and written last, into a staging folder that is moved
into place whole, so bad input or a crash leaves no half-written run folder.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

from ..core.exceptions import SolverError
from ..core.fileio import jsonable, write_json_atomic
from ..core.log import quiet
from ..core.status import OPTIMAL, SOLVED_STATUSES, USER_LIMIT
from ..core.threads import run_threads
from ..core.timing import reset, timed, totals
from ..core.versions import library_versions
from ..fit.initial import fit_em, select_k_bic
from ..fit.learn import learn
from ..io.problem_file import ProblemSpec, load_init_model, load_problem_data, parse_problem
from ..verification.accuracy import accuracy
from ..verification.verify import verify
from .errors import outcome_code, stage
from .report import write_report
from .rundir import RunFolder


def fit_em_problem(spec: ProblemSpec, demos, log=quiet, log_dir: Path | None = None):
    """Unconstrained GMR (``kind = "em"``): EM at a fixed K or K by BIC (no solver, no log).

    Parameters
    ----------
    spec : ProblemSpec
    demos : Demos
        The problem's preprocessed demos.
    log : callable
        Gets the progress lines (default: discarded).
    log_dir : Path, optional
        Not used: EM writes no solver log.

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
    record["status"] = OPTIMAL if model.meta.get("converged", True) else USER_LIMIT
    return model, record


def fit_seds_problem(spec: ProblemSpec, demos, log=quiet, log_dir: Path | None = None):
    """SEDS (likelihood / mse / direction) as the problem file asks: multi-start, K sweep.

    Parameters
    ----------
    spec : ProblemSpec
    demos : Demos
        The problem's preprocessed demos.
    log : callable
        Gets the progress lines (default: discarded).
    log_dir : Path, optional
        Where the chosen solve's solver log is copied (the run folder).

    Returns
    -------
    model : GMM
    record : dict
        solve.json content: the chosen solve's own record plus starts and BIC curve.
    """
    config = spec.fit_config(n_demos=len(demos.demos))
    outcome = learn(demos.X, demos.Xd, demos.target, config, log=log, log_dir=log_dir,
                    init_model=load_init_model(spec), demos=demos)
    result = outcome.result
    if spec["solver"]["strict"] and result.status != OPTIMAL:  # as solve(strict=True)
        raise SolverError(f"solver status {result.status} ({result.raw_status}) and strict = true "
                          "(which accepts 'optimal' only)")
    record = dict(result.to_dict(), selection=outcome.to_dict(), seed=config.seed,
                  n_starts=config.n_starts, margin=result.margin,
                  control_period=config.control_period)
    record["train_time_s"] = outcome.wall_s
    if result.log_path:
        record["log_path"] = Path(result.log_path).name  # relative to the run folder
    if outcome.k_at_range_edge:
        log(f"note: BIC chose K={outcome.n_components}, the top of the range")
    return result.model, record


def run_problem(problem_path: Path, out_dir, log=quiet, force: bool = False,
                report: bool = True) -> dict:
    """Solve the problem file, verify the model and write the run folder.

    ``out_dir`` is checked before any work (:class:`~seds_casadi.app.rundir.RunFolder`); files
    are staged beside it and moved in whole at the end.

    Parameters
    ----------
    problem_path : Path
        The TOML problem file.
    out_dir : str or Path
        The run folder to write.
    log : callable
        Gets the progress lines (default: discarded).
    force : bool
        Replace an existing run folder of seds-casadi, whole.
    report : bool
        Write report.md and report.html (with their figures); ``False`` writes verify.json only.

    Returns
    -------
    dict
        ``status`` (solver status table entry), ``certified`` (bool), ``exit_code``,
        ``verdict`` (the verification statement) and ``accuracy``
        (:func:`~seds_casadi.verification.accuracy.accuracy` on the training demos).

    Raises
    ------
    InputError, SolverError
        Nothing is written.  Any other exception is a bug: its ``seds_stage`` names the
        stage and ``seds_error_log`` the kept ``error.log``.
    """
    t_start = time.perf_counter()
    reset()
    with run_threads(), RunFolder(out_dir, force, inputs=[problem_path]) as run:
        with stage("input"), timed("data"):
            spec = parse_problem(problem_path)
            run.add_inputs(problem_inputs(spec))
            demos = load_problem_data(spec)
        kind = spec["objective"]["kind"]
        log(f"data {spec.name!r}: {len(demos.demos)} demos, {demos.n_samples} samples, "
            f"d={demos.n_dims}; objective {kind}")
        t_fit = time.perf_counter()
        with stage("solve"), timed("fit"):
            fit = fit_em_problem if kind == "em" else fit_seds_problem
            model, record = fit(spec, demos, log, log_dir=run.path)
        # the whole fit: validation folds and refinement included, not only the chosen solve
        log(f"fitted K={model.n_components} in {time.perf_counter() - t_fit:.2f} s; verifying")
        with stage("verify"), timed("verify"):
            verification = verify(model, demos, margin=record.get("margin", 0.0),
                                  control_period=record.get("control_period"))
        with stage("accuracy"), timed("accuracy"):
            table = accuracy(model, demos)
        code = outcome_code(record["status"], verification.certified)
        error = solver_status_error(record["status"], code)
        if error is not None:
            log(error["message"])
        with stage("report"):
            model = dataclasses.replace(model, meta=_model_meta(model, spec, problem_path,
                                                                verification, error),
                                        order=demos.meta.get("order", 1))
            record.update(
                problem=str(problem_path), data={"name": spec.name, "n_demos": len(demos.demos),
                                                 "n_samples": demos.n_samples},
                versions=library_versions(), wall_time_s=time.perf_counter() - t_start,
                verification=verification.statement, accuracy=jsonable(table), exit_code=code,
                error=error, reproduction=jsonable(verification.reproduction),
                speed_and_stiffness=jsonable(verification.stiffness),
                quality_warnings=verification.quality_lines,
            )
            model.save(run.path / "model.json")
            with timed("report"):
                write_report(run.path, model, verification, demos=demos, title=spec.name,
                             training=record, accuracy=table, error=error, full=report)
            record["stage_s"] = totals()
            write_json_atomic(run.path / "solve.json", record)
            names = sorted(p.name for p in run.path.iterdir())
    log(f"wrote {run.shown}/: " + ", ".join(names))
    log(verification.statement)
    verification.warn()
    return {"status": record["status"], "certified": verification.certified, "exit_code": code,
            "verdict": verification.statement, "accuracy": table,
            "reproduction": reproduction_summary(verification)}


def problem_inputs(spec: ProblemSpec) -> list:
    """The files a problem file names (its data and initial model), relative to its folder."""
    names = [spec["data"]["path"] if spec["data"]["source"] != "lasa" else None,
             spec["model"]["init"]]
    return [spec.path.parent / name for name in names if name]


def reproduction_summary(verification) -> str:
    """``"good"``, ``"poor: demos 2, 5"`` or ``"not checked"``: the reproduction verdict in a cell."""
    if verification.reproduces is None:
        return "not checked"
    return "good" if verification.reproduces else "poor: demos " + ", ".join(
        map(str, verification.poor_demos))


def solver_status_error(status: str, code: int) -> dict | None:
    """The ``error`` object of a run whose solver did not end solved (its model is still written)."""
    if status in SOLVED_STATUSES:
        return None
    message = f"solver stopped with status {status}: this is the best feasible iterate, not an optimum"
    return {"code": code, "stage": "solve", "message": message, "type": "SolverStatus"}


def _model_meta(model, spec: ProblemSpec, problem_path, verification, error) -> dict:
    meta = dict(model.meta, data=spec.name, problem=str(problem_path),
                verification=verification.statement,
                reproduction=reproduction_summary(verification))
    if error is not None:
        meta["warning"] = error["message"]
    return meta
