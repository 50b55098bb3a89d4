"""The ``seds-casadi verify`` command (argparse wiring is in cli.py): verify a model file, with
its own metric or a searched one, and write the reports."""

from __future__ import annotations

from pathlib import Path

from ..core.threads import run_threads
from ..core.timing import timed
from ..model.gmm import GMM
from ..verification.accuracy import accuracy
from ..verification.verify import verify
from .errors import EXIT_NOT_CERTIFIED, EXIT_OK, stage
from .inputs import data_files, load_demos
from .report import accuracy_text, write_report
from .rundir import RunFolder


def cmd_verify(args, log) -> int:
    """``seds-casadi verify MODEL.json [--data SPEC] [--margin M] [--lyapunov search] --out DIR``."""
    with run_threads(), RunFolder(args.out, args.force, inputs=data_files(args.model, args.data)) as run:
        with stage("input"), timed("data"):
            model = GMM.load(args.model)
            demos = load_demos(args.data, model) if args.data else None
        log(f"verifying {args.model} (K={model.n_components}, d={model.n_dims})")
        with stage("verify"), timed("verify"):
            report, model = _verified(model, demos, args, log)
        table = None
        if demos is not None:
            with stage("accuracy"), timed("accuracy"):
                table = accuracy(model, demos)
        with stage("report"), timed("report"):
            paths = write_report(run.path, model, report, demos=demos, title=Path(args.model).stem,
                                 accuracy=table)
            if args.lyapunov == "search" and report.metric_search.get("certified_with_P"):
                paths["model with the metric found"] = run.path / "model.json"
                model.save(paths["model with the metric found"])
    print(report.summary())
    report.warn()
    if table is not None:
        print(accuracy_text(table))
    for name, path in paths.items():
        log(f"wrote {name}: {run.shown / path.name}")
    return EXIT_OK if report.certified else EXIT_NOT_CERTIFIED


def _verified(model: GMM, demos, args, log):
    """``(report, model)``: the model verified with its own metric, or with a searched one."""
    if args.lyapunov != "search":
        return verify(model, demos, margin=args.margin, control_period=args.control_period), model
    from ..verification.metric_search import verify_with_search

    report, search, model = verify_with_search(model, demos, margin=args.margin,
                                               control_period=args.control_period)
    report.metric_search = search
    log(f"Lyapunov metric search: {search['message']}")
    return report, model
