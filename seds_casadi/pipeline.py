"""Problem file -> run folder: the job behind ``seds-casadi solve``.

Everything is computed first and written last, each file atomically, so bad
input or a crash leaves no half-written run folder.
"""

from __future__ import annotations

import time
from pathlib import Path

from ._io import write_json_atomic
from ._versions import library_versions
from .init import fit_em, select_k_bic
from .problem_file import ProblemSpec, load_problem_data, parse_problem


def _quiet(message: str) -> None:
    pass


def fit_em_problem(spec: ProblemSpec, demos, log=_quiet):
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


def run_problem(problem_path: Path, out_dir: Path, log=_quiet) -> dict:
    """Solve the problem file, verify the model and write the run folder.

    Returns
    -------
    dict
        ``status`` (solver status table entry) and ``certified`` (bool).
    """
    from .report import write_report
    from .verify import verify

    t_start = time.perf_counter()
    spec = parse_problem(problem_path)
    demos = load_problem_data(spec)
    log(f"data {spec.name!r}: {len(demos.demos)} demos, {demos.n_samples} samples, "
        f"d={demos.n_dims}")
    model, record = fit_em_problem(spec, demos, log)
    log(f"fitted K={model.n_components} in {record['train_time_s']:.2f} s; verifying")
    verification = verify(model, demos)
    meta = dict(model.meta, data=spec.name, problem=str(problem_path),
                verification=verification.verdict)
    model = type(model)(model.priors, model.means, model.covariances, model.attractor, meta)
    record.update(
        problem=str(problem_path), data={"name": spec.name, "n_demos": len(demos.demos),
                                         "n_samples": demos.n_samples},
        versions=library_versions(), wall_time_s=time.perf_counter() - t_start,
        verification=verification.verdict,
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    model.save(out_dir / "model.json")
    write_json_atomic(out_dir / "solve.json", record)
    paths = write_report(out_dir, model, verification, demos=demos, title=spec.name)
    log(f"wrote {out_dir}/model.json, solve.json, " + ", ".join(p.name for p in paths.values()))
    log(verification.verdict)
    return {"status": record["status"], "certified": verification.certified}
