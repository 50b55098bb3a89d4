"""Command line: ``seds-casadi solve | verify | batch | import | export | repair | simulate``;
exit codes in :mod:`seds_casadi.app.errors`."""

from __future__ import annotations

import argparse
import contextlib
import re
import sys
import tempfile
import traceback
import warnings
from pathlib import Path

from ..core.exceptions import Terminated
from ..core.log import progress, quiet
from ..core.params import Integer, Real
from .errors import (
    EXIT_CODES,
    EXIT_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    clear_signals,
    error_message,
    exit_code,
    note_signal,
    write_error_log,
)
from .inputs import DATA_KINDS, number

DESCRIPTION = ("Learn a globally stable dynamical system from demonstrations (SEDS) and verify it "
               "independently.")
EPILOG = "exit codes:\n" + "\n".join(f"  {code:<4} {text}" for code, text in EXIT_CODES.items())


def _log(args):
    """Progress lines on stderr, or nothing with ``--quiet``."""
    return quiet if getattr(args, "quiet", False) else progress


def _cmd_solve(args, log) -> int:
    from .pipeline import run_problem
    from .report import accuracy_text

    outcome = run_problem(Path(args.problem_file), args.out, log=log, force=args.force,
                          report=not args.no_report)
    print(f"Verdict: {outcome['verdict']}")
    print(accuracy_text(outcome["accuracy"]))
    return outcome["exit_code"]


def _cmd_verify(args, log) -> int:
    from .verify_command import cmd_verify

    return cmd_verify(args, log)


def _cmd_batch(args, log) -> int:
    from .batch import run_batch

    return run_batch(args.problem_files, args.out, jobs=args.jobs, scheduler=args.scheduler,
                     force=args.force, log=log, report=not args.no_report)["exit_code"]


NON_NEGATIVE = number(Real(0))
POSITIVE = number(Real(0, strict=True))
WORKERS = number(Integer(1), int)


NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.I)
"""What argparse must read as a negative number, not an option: ``-10``, ``-1.5``, ``-1e1``,
``-.5E-3`` (argparse's own pattern misses the exponent); ``-inf`` too, refused by the number's
rule with its own message."""


class _Parser(argparse.ArgumentParser):
    """Bad usage is bad input: one line and exit 3 (argparse's own 2 means solver failure here).

    Every number an option takes may be negative in any float spelling (:data:`NEGATIVE_NUMBER`).
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message):
        self.exit(EXIT_INPUT, f"seds-casadi: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    from ..core.versions import VERSION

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
    parser.add_argument("--version", action="version", version=f"seds-casadi {VERSION}")
    sub = parser.add_subparsers(dest="command", required=True)

    def command(name: str, help_text: str, func):
        p = sub.add_parser(name, help=help_text, description=help_text, epilog=EPILOG,
                           formatter_class=fmt, parents=[common])
        p.set_defaults(func=func)
        return p

    _add_learn_commands(command)
    _add_deploy_commands(command)
    _add_simulate_command(command)
    return parser


def _no_report_option(p) -> None:
    p.add_argument("--no-report", action="store_true",
                   help="write verify.json but not report.md / report.html (no figures: faster)")


def _out_options(p, what: str) -> None:
    p.add_argument("--out", required=True, help=f"{what} to write; refused if it exists and is "
                   "not empty, unless --force")
    p.add_argument("--force", action="store_true",
                   help=f"replace an existing {what} written by seds-casadi, whole")


def _add_learn_commands(command) -> None:
    """``solve``, ``verify`` and ``batch``."""
    p = command("solve", "learn a model from a TOML problem file, verify it, write a run folder",
                _cmd_solve)
    p.add_argument("problem_file", metavar="PROBLEM", help="problem file (.toml, docs/problem_format.md)")
    _out_options(p, "run folder")
    _no_report_option(p)
    p = command("verify", "verify a model file independently", _cmd_verify)
    p.add_argument("model", help="model file (.json, seds-casadi/model@1 or @2)")
    p.add_argument("--data", help=f"demos: {DATA_KINDS}; adds the accuracy table")
    p.add_argument("--margin", type=NON_NEGATIVE, default=0.0,
                   help="required rate m of Vdot <= -m V per component, in 1/time (default 0)")
    p.add_argument("--control-period", type=POSITIVE, default=None,
                   help="the controller's step, time units of the data: explicit Euler must be "
                        "stable at it over the data box (default: the demos' sample interval)")
    p.add_argument("--lyapunov", choices=("model", "search"), default="model",
                   help="the model's own metric P (default), or search for a certifying P when "
                        "the model meets condition (a) but fails (b)")
    _out_options(p, "report folder (verify.json, report.md, report.html)")
    p = command("batch", "solve many problem files, one run folder each, plus a summary table",
                _cmd_batch)
    p.add_argument("problem_files", nargs="+", metavar="PROBLEM", help="problem files (.toml)")
    _out_options(p, "batch folder")
    _no_report_option(p)
    p.add_argument("--jobs", type=WORKERS, help="local worker processes (default: the cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on this dask.distributed scheduler (e.g. tcp://host:8786) instead")


def _add_simulate_command(command) -> None:
    """``simulate`` (:mod:`seds_casadi.app.simulate_command`)."""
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
    p.add_argument("--max-speed", type=POSITIVE, help="velocity limit (data units per time)")
    p.add_argument("--time", type=POSITIVE, help="time limit (default: automatic)")
    p.add_argument("--method", choices=("euler", "solve_ivp"), default="euler",
                   help="integrator (default euler)")
    p.add_argument("--obstacles", metavar="FILE",
                   help="avoid the obstacles of this TOML file ([[obstacle]] tables, "
                        "docs/problem_format.md) by modulating the field; starts inside are refused")
    _out_options(p, "output folder (rollouts.csv, simulate.json, rollouts.png)")


def _add_deploy_commands(command) -> None:
    """``import``, ``export`` and ``repair`` (:mod:`seds_casadi.app.deploy`)."""
    from .deploy import EXPORT_FORMATS, cmd_export, cmd_import, cmd_repair

    p = command("import", "import a SEDS library model (.mat, .txt) or a YAML model", cmd_import)
    p.add_argument("file", help="model to import (.mat, .txt, .yaml or .yml)")
    p.add_argument("--out", required=True, help="model file to write (.json); refused if it "
                   "exists, unless --force")
    p.add_argument("--force", action="store_true",
                   help="replace an existing model file of seds-casadi")
    p.add_argument("--target", type=float, nargs="+", metavar="X",
                   help="where the library frame's origin (its target) goes (default: the origin)")
    p = command("export", "export a model: SEDS library layouts, YAML, C or CasADi", cmd_export)
    p.add_argument("model", help="model file (.json)")
    p.add_argument("--format", required=True, choices=EXPORT_FORMATS)
    p.add_argument("--name", help="base name of the files and C symbols (default: the model's stem)")
    _out_options(p, "export folder (NAME.<ext>, export.json)")
    p = command("repair", "nearest model meeting Theorem 1 with a margin, verified", cmd_repair)
    p.add_argument("model", help="model file (.json)")
    p.add_argument("--margin", type=NON_NEGATIVE, default=0.0,
                   help="required margin, 1/time (default 0)")
    p.add_argument("--max-change", type=NON_NEGATIVE,
                   help="largest accepted relative change of any A_k or b_k (default 0.05)")
    p.add_argument("--data", help=f"demos: {DATA_KINDS}")
    _out_options(p, "repair folder (model.json, repair.json, verify reports)")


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
    """SIGTERM raises :class:`~seds_casadi.core.exceptions.Terminated` (a KeyboardInterrupt), so the
    run folder's staging is removed as on Ctrl-C; the previous handler is restored after."""
    import signal

    def handler(signum, frame):
        note_signal(signum)
        raise Terminated(f"signal {signum}")

    clear_signals()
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
    """Run the command line; returns the exit code (also for usage errors, ``--help`` and ``--version``).

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).
    """
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else EXIT_INPUT
    with warnings.catch_warnings(), _terminate_as_interrupt():
        warnings.showwarning = _show_warning
        try:
            return args.func(args, _log(args))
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
