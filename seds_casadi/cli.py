"""Command line: ``seds-casadi solve | verify | batch | import | export | repair | simulate``; exit codes in
:mod:`seds_casadi.errors`."""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
import tempfile
import traceback
import warnings
from pathlib import Path

from ._io import progress, quiet
from .deploy_commands import DATA_KINDS
from .errors import (
    EXIT_CODES,
    EXIT_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_NOT_CERTIFIED,
    EXIT_OK,
    error_message,
    exit_code,
    stage,
    write_error_log,
)
from .exceptions import Terminated

DESCRIPTION = ("Learn a globally stable dynamical system from demonstrations (SEDS) and verify it "
               "independently.")
EPILOG = "exit codes:\n" + "\n".join(f"  {code:<4} {text}" for code, text in EXIT_CODES.items())


def _log(args):
    """Progress lines on stderr, or nothing with ``--quiet``."""
    return quiet if getattr(args, "quiet", False) else progress


def _cmd_solve(args) -> int:
    from .pipeline import run_problem
    from .report import accuracy_text

    outcome = run_problem(Path(args.problem), args.out, log=_log(args), force=args.force)
    print(f"Verdict: {outcome['verdict']}")
    print(accuracy_text(outcome["accuracy"]))
    return outcome["exit_code"]


def _cmd_verify(args) -> int:
    from .accuracy import accuracy
    from .deploy_commands import load_demos
    from .model import GMM
    from .report import accuracy_text, write_report
    from .rundir import RunFolder
    from .verify import verify

    with RunFolder(args.out, args.force) as run:
        with stage("input"):
            model = GMM.load(args.model)
            demos = load_demos(args.data, model) if args.data else None
        log = _log(args)
        log(f"verifying {args.model} (K={model.n_components}, d={model.n_dims})")
        with stage("verify"):
            if args.lyapunov == "search":
                from .metric import verify_with_search

                report, search, model = verify_with_search(model, demos, margin=args.margin)
                report.metric_search = search
                log(f"Lyapunov metric search: {search['message']}")
            else:
                report = verify(model, demos, margin=args.margin)
        table = None
        if demos is not None:
            with stage("accuracy"):
                table = accuracy(model, demos)
        with stage("report"):
            paths = write_report(run.path, model, report, demos=demos, title=Path(args.model).stem,
                                 accuracy=table)
            if args.lyapunov == "search" and report.metric_search.get("certified_with_P"):
                paths["model with the metric found"] = run.path / "model.json"
                model.save(paths["model with the metric found"])
    print(report.summary())
    if table is not None:
        print(accuracy_text(table))
    for name, path in paths.items():
        log(f"wrote {name}: {run.shown / path.name}")
    return EXIT_OK if report.certified else EXIT_NOT_CERTIFIED


def _cmd_batch(args) -> int:
    from .batch import run_batch

    return run_batch(args.problems, args.out, jobs=args.jobs, scheduler=args.scheduler,
                     force=args.force, log=_log(args))["exit_code"]


def _margin(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return value


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


class _Parser(argparse.ArgumentParser):
    """Bad usage is bad input: one line and exit 3 (argparse's own 2 means solver failure here)."""

    def error(self, message):
        self.exit(EXIT_INPUT, f"seds-casadi: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    fmt = argparse.RawDescriptionHelpFormatter
    # --debug on every subcommand too, so that it is accepted anywhere on the line
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks")
    common.add_argument("--quiet", action="store_true", default=argparse.SUPPRESS,
                        help="no progress lines on stderr (errors and warnings still show)")
    parser = _Parser(prog="seds-casadi", description=DESCRIPTION, epilog=EPILOG, formatter_class=fmt)
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress lines on stderr (errors and warnings still show)")
    parser.add_argument("--version", action="version", version=f"seds-casadi {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    def command(name: str, help_text: str, func):
        p = sub.add_parser(name, help=help_text, description=help_text, epilog=EPILOG,
                           formatter_class=fmt, parents=[common])
        p.set_defaults(func=func)
        return p

    def out_options(p, what: str):
        p.add_argument("--out", required=True, help=f"{what} to write; refused if it exists and is "
                       "not empty, unless --force")
        p.add_argument("--force", action="store_true",
                       help=f"replace an existing {what} written by seds-casadi, whole")

    p = command("solve", "learn a model from a TOML problem file, verify it, write a run folder",
                _cmd_solve)
    p.add_argument("problem", help="problem file (.toml, docs/problem_format.md)")
    out_options(p, "run folder")
    p = command("verify", "verify a model file independently", _cmd_verify)
    p.add_argument("model", help="model file (.json, seds-casadi/model@1 or @2)")
    p.add_argument("--data", help=f"demos: {DATA_KINDS}; adds the accuracy table")
    p.add_argument("--margin", type=_margin, default=0.0,
                   help="required rate m of Vdot <= -m V per component, in 1/time (default 0)")
    p.add_argument("--lyapunov", choices=("model", "search"), default="model",
                   help="the model's own metric P (default), or search for a certifying P when "
                        "the model meets condition (a) but fails (b)")
    out_options(p, "report folder (verify.json, report.md, report.html)")
    p = command("batch", "solve many problem files, one run folder each, plus a summary table",
                _cmd_batch)
    p.add_argument("problems", nargs="+", metavar="PROBLEM", help="problem files (.toml)")
    out_options(p, "batch folder")
    p.add_argument("--jobs", type=_jobs, help="local worker processes (default: the cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on this dask.distributed scheduler (e.g. tcp://host:8786) instead")
    _add_deploy_commands(command)
    _add_simulate_command(command, out_options)
    return parser


def _speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def _add_simulate_command(command, out_options) -> None:
    """``simulate`` (:mod:`seds_casadi.simulate_command`)."""
    from .simulate_command import cmd_simulate

    p = command("simulate", "roll a model out as a controller would: moving target, pushes, "
                "velocity limit; writes rollouts.csv, simulate.json, rollouts.png", cmd_simulate)
    p.add_argument("model", help="model file (.json)")
    p.add_argument("--start", type=float, nargs="+", action="append", metavar="X",
                   help="a start (d numbers); repeat for more")
    p.add_argument("--data", help=f"demos whose first points are starts too: {DATA_KINDS}")
    p.add_argument("--push", action="append", metavar="T:DX,DY",
                   help="the state jumps by (DX, DY, ..) at time T; repeatable")
    p.add_argument("--target-path", metavar="FILE",
                   help="moving target: CSV with the header t,x1,..,xd (linear in between, held "
                        "after the last row); convergence is judged after it stops")
    p.add_argument("--feed-forward", action="store_true",
                   help="add the target's velocity to the command (no lag behind a moving target)")
    p.add_argument("--max-speed", type=_speed, help="velocity limit (data units per time)")
    p.add_argument("--time", type=_speed, help="time limit (default: automatic)")
    p.add_argument("--method", choices=("euler", "solve_ivp"), default="euler",
                   help="integrator (default euler)")
    out_options(p, "output folder (rollouts.csv, simulate.json, rollouts.png)")


def _add_deploy_commands(command) -> None:
    """``import``, ``export`` and ``repair`` (:mod:`seds_casadi.deploy_commands`)."""
    from .deploy_commands import EXPORT_FORMATS, cmd_export, cmd_import, cmd_repair

    p = command("import", "import a SEDS library model (.mat, .txt) or a YAML model", cmd_import)
    p.add_argument("file", help="model to import (.mat, .txt, .yaml or .yml)")
    p.add_argument("--out", required=True, help="model file to write (.json)")
    p.add_argument("--target", type=float, nargs="+", metavar="X",
                   help="where the library frame's origin (its target) goes (default: the origin)")
    p = command("export", "export a model: SEDS library layouts, YAML, C or CasADi", cmd_export)
    p.add_argument("model", help="model file (.json)")
    p.add_argument("--format", required=True, choices=EXPORT_FORMATS)
    p.add_argument("--out", required=True, help="folder to write NAME.<ext> into")
    p.add_argument("--name", help="base name of the files and C symbols (default: the model's stem)")
    p = command("repair", "nearest model meeting Theorem 1 with a margin, verified", cmd_repair)
    p.add_argument("model", help="model file (.json)")
    p.add_argument("--margin", type=_margin, default=0.0,
                   help="required margin, 1/time (default 0)")
    p.add_argument("--max-change", type=float,
                   help="largest accepted relative change of any A_k or b_k (default 0.05)")
    p.add_argument("--data", help=f"demos: {DATA_KINDS}")
    p.add_argument("--out", required=True, help="run folder: model.json, repair.json, verify reports")


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"seds-casadi: warning: {message}", file=sys.stderr, flush=True)


def _report_crash(exc: BaseException, debug: bool) -> None:
    """Write the traceback of a bug to error.log (if no run folder took it) and say where."""
    if getattr(exc, "seds_error_log", None) is None:
        with contextlib.suppress(OSError):
            write_error_log(tempfile.mkdtemp(prefix="seds-casadi-error-"), exc)
    if debug or getattr(exc, "seds_error_log", None) is None:
        traceback.print_exception(exc)


@contextlib.contextmanager
def _terminate_as_interrupt():
    """SIGTERM raises :class:`~seds_casadi.exceptions.Terminated` (a KeyboardInterrupt), so the
    run folder's staging is removed as on Ctrl-C; the previous handler is restored after."""
    import signal

    def handler(signum, frame):
        raise Terminated(f"signal {signum}")

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread (e.g. a test runner's worker): leave it alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv=None) -> int:
    """Run the command line; returns the exit code (also for usage errors, ``--help`` and ``--version``)."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else EXIT_INPUT
    with warnings.catch_warnings(), _terminate_as_interrupt():
        warnings.showwarning = _show_warning
        try:
            return args.func(args)
        except KeyboardInterrupt:
            print("seds-casadi: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        except Exception as exc:
            code = exit_code(exc)
            if code == EXIT_INTERNAL:
                _report_crash(exc, args.debug)
            elif args.debug:
                traceback.print_exception(exc)
            print(f"seds-casadi: error: {error_message(exc)}", file=sys.stderr)
            return code


if __name__ == "__main__":
    sys.exit(main())
