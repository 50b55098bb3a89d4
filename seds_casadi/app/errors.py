"""Exit codes and machine-readable error records, shared by ``solve``, ``verify`` and ``batch``.

An exception is classified once, here: user input (:class:`~seds_casadi.core.exceptions.InputError`)
is exit 3, a solver failure (:class:`~seds_casadi.core.exceptions.SolverError`) exit 2, an
interrupt 130, and anything else is a bug, exit 4, with its traceback written to
``error.log``.  A crash is never exit 1, which means "a valid model, not certified".
"""

from __future__ import annotations

import contextlib
import re
import traceback
from pathlib import Path

from ..core.exceptions import InputError, NotCertifiedError, SEDSError, Terminated
from ..core.status import SOLVED_STATUSES

EXIT_OK = 0
EXIT_NOT_CERTIFIED = 1
EXIT_SOLVER = 2
EXIT_INPUT = 3
EXIT_INTERNAL = 4
EXIT_INTERRUPTED = 130
EXIT_CODES = {
    EXIT_OK: "solved and certified",
    EXIT_NOT_CERTIFIED: "not certified: a valid model that the verification module does not certify",
    EXIT_SOLVER: "solver failure: the best feasible model is still written, and says so",
    EXIT_INPUT: "bad input: one line on stderr naming the problem, nothing written",
    EXIT_INTERNAL: "internal error, a bug: one line on stderr saying where the traceback was written",
    EXIT_INTERRUPTED: "interrupted (Ctrl-C), nothing written",
}

ERROR_LOG = "error.log"


def exit_code(exc: BaseException) -> int:
    """The exit code for an exception that ended a run."""
    if isinstance(exc, KeyboardInterrupt):
        return EXIT_INTERRUPTED
    if isinstance(exc, InputError):
        return EXIT_INPUT
    if isinstance(exc, NotCertifiedError):
        return EXIT_NOT_CERTIFIED
    if isinstance(exc, SEDSError):  # SolverError and any other failure raised on purpose
        return EXIT_SOLVER
    return EXIT_INTERNAL


def outcome_code(status: str, certified: bool) -> int:
    """Exit code of a finished run: 2 unless the solver status is solved, then 0 or 1."""
    if status not in SOLVED_STATUSES:
        return EXIT_SOLVER
    return EXIT_OK if certified else EXIT_NOT_CERTIFIED


_SIGNALLED: list = []
"""Termination signals received: the handler's exception can be swallowed by a C extension
that checks for signals in a place it cannot stop (measured: about one SIGTERM in six during
a solve was lost), so the stage boundaries check this too."""


def note_signal(signum: int) -> None:
    """Record a termination signal (the SIGTERM handler calls this before it raises)."""
    _SIGNALLED.append(signum)


def clear_signals() -> None:
    """Forget the signals of an earlier run in this process (a new command starts)."""
    _SIGNALLED.clear()


@contextlib.contextmanager
def stage(name: str):
    """Tag an exception raised inside the block with the run stage it came from (first tag
    wins); a termination signal received in the block ends the run at its end, even if the
    exception its handler raised was lost."""
    try:
        yield
    except BaseException as exc:
        if getattr(exc, "seds_stage", None) is None:
            with contextlib.suppress(AttributeError):  # a few builtins refuse new attributes
                exc.seds_stage = name
        raise
    if _SIGNALLED:
        raise Terminated(f"signal {_SIGNALLED[0]}")


def error_message(exc: BaseException) -> str:
    """The one line shown for an exception (without the ``seds-casadi: error:`` prefix)."""
    code = exit_code(exc)
    if code == EXIT_INTERRUPTED:
        return "interrupted"
    if code == EXIT_INTERNAL:
        text = f"internal error, a bug in seds-casadi: {type(exc).__name__}: {exc}"
        log = getattr(exc, "seds_error_log", None)
        return text + (f"; traceback written to {log}" if log else "")
    return one_style(str(exc))


def one_style(message: str) -> str:
    """A refusal in the command line's style, ``PLACE: expected X, got Y``, on one line: the
    library's own "Expected ..." (its Python style) is lower-cased after the place that a file
    reader or a command put in front of it, and line breaks are joined."""
    message = " ".join(part.strip() for part in message.splitlines() if part.strip())
    return re.sub(r"(: )Expected\b", r"\1expected", message)


def error_record(exc: BaseException) -> dict:
    """``{"code", "stage", "message", "type"}``: the ``error`` object of solve.json and verify.json."""
    return {"code": exit_code(exc), "stage": getattr(exc, "seds_stage", None) or "unknown",
            "message": error_message(exc), "type": type(exc).__name__}


def write_error_log(folder, exc: BaseException) -> Path:
    """Write the traceback of ``exc`` to ``folder/error.log`` and remember the path on ``exc``."""
    path = Path(folder) / ERROR_LOG
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    path.write_text(f"seds-casadi internal error in stage {getattr(exc, 'seds_stage', None)!r}\n\n{text}")
    with contextlib.suppress(AttributeError):
        exc.seds_error_log = path
    return path
