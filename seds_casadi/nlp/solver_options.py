"""The user's solver options checked against the solvers' own option lists, before any build.

Each option is tried alone on a one-variable NLP: Ipopt and CasADi then apply their own rules
(names, types, ranges and valid settings of the installed versions), and what they say is
turned into one line, ``KEY: expected X, got Y``.  Ipopt writes why it refused a value (the
option's type and its range or valid settings) to the C ``stdout``, which is read here; its
option names, for "did you mean", come from its own documentation (``print_options_documentation``).
"""

from __future__ import annotations

import contextlib
import ctypes
import difflib
import functools
import io
import os
import re
import sys
import tempfile
import threading

import casadi as ca

from ..core.exceptions import InputError

PACKAGE_OPTIONS = ("structured_hessian", "hessian", "expand")
"""Keys of ``[solver.ipopt]`` / ``[solver.sqp]`` that are this package's, not the solver's
(:func:`seds_casadi.nlp.solvers.build_solver` takes them out)."""
SQP_BASE = {"qpsol": "qpoases", "print_header": False, "print_iteration": False,
            "print_status": False, "qpsol_options": {"printLevel": "none"}}
_CASADI_TYPES = {"OT_INT": "an integer", "OT_DOUBLE": "a number", "OT_BOOL": "true or false",
                 "OT_STRING": "a string", "OT_DICT": "a table of options"}
_ASSERT_TYPES = {"is_int": "an integer", "is_double": "a number", "is_string": "a string"}


_STDOUT_LOCK = threading.Lock()
"""File descriptor 1 is the process's: one capture at a time (Dask workers are threads)."""


@contextlib.contextmanager
def _c_stdout():
    """Collect what C code writes to file descriptor 1 in the block (the list gets one string)."""
    with _STDOUT_LOCK, _fd1_captured() as captured:
        yield captured


@contextlib.contextmanager
def _fd1_captured():
    captured: list[str] = []
    sys.stdout.flush()
    libc = ctypes.CDLL(None)
    saved = os.dup(1)
    python_side = io.StringIO()  # CasADi routes a solver's journal through sys.stdout
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 1)
        try:
            with contextlib.redirect_stdout(python_side):
                yield captured
        finally:
            libc.fflush(None)
            os.dup2(saved, 1)
            os.close(saved)
            tmp.seek(0)
            captured.append(tmp.read().decode("utf-8", "replace") + python_side.getvalue())


def _tiny_nlp() -> dict:
    x = ca.SX.sym("x")
    return {"x": x, "f": x * x}


def _build(plugin: str, opts: dict) -> tuple[str | None, str]:
    """Build the tiny NLP with ``opts``; ``(CasADi's error or None, what C printed)``."""
    with _c_stdout() as printed:
        try:
            ca.nlpsol("option_check", plugin, _tiny_nlp(), opts)
            error = None
        except RuntimeError as exc:
            error = str(exc)
    return error, printed[0]


@functools.lru_cache(maxsize=1)
def ipopt_option_names() -> tuple[str, ...]:
    """Every option name of the installed Ipopt, from its own documentation (which Ipopt
    prints when a solver is built with ``print_options_documentation``)."""
    _, printed = _build("ipopt", {"print_time": False, "ipopt": {
        "print_options_documentation": "yes", "print_advanced_options": "yes", "sb": "yes"}})
    return tuple(sorted(set(re.findall(r"^([a-z][a-z0-9_]*) +(?:\(|\S+ <)", printed, re.M))))


def ipopt_option_problem(key: str, value) -> str | None:
    """Why Ipopt refuses ``key = value`` (``"expected X, got Y"``), or ``None``."""
    error, printed = _build("ipopt", {"print_time": False,
                                      "ipopt": {"print_level": 0, "sb": "yes", key: value}})
    if error is None:
        return None
    if "No such IPOPT option" in error:
        return f"expected an Ipopt option{_close(key, ipopt_option_names())}, got an unknown key"
    kind = re.search(r"Assertion \"(is_\w+)\(\)\" failed", error)
    if kind:
        return f"expected {_ASSERT_TYPES.get(kind.group(1), kind.group(1))}, got {value!r}"
    return f"expected {_ipopt_expected(printed, key)}, got {value!r}"


def _ipopt_expected(printed: str, key: str) -> str:
    """Ipopt's own account of the option: its type and range, or its valid settings."""
    head = re.search(rf"### {re.escape(key)} \((\w+)[^)]*\)", printed)
    if head is None:
        return "a value Ipopt accepts (see its option documentation)"
    kind = {"Integer": "an integer", "Real": "a number", "String": "one of"}.get(head.group(1),
                                                                                 head.group(1))
    rest = printed[head.end():]
    if kind == "one of":
        settings = re.findall(r"^\t(\S+)", rest.split("Default:")[0], re.M)
        return "one of " + ", ".join(map(repr, settings))
    bound = re.search(r"^(\S+) (<=?) \((.*?)\) (<=?) (\S+)", rest, re.M)
    if bound is None:
        return kind
    low, low_op, default, high_op, high = bound.groups()
    ops = {"<": ">", "<=": ">="}
    if high == "+inf":
        text = f"{kind} {ops[low_op]} {low}"
    else:
        text = f"{kind} with {low} {low_op} {key} {high_op} {high}"
    return f"{text} (Ipopt's default {default.strip()})"


def sqp_option_problem(key: str, value) -> str | None:
    """Why CasADi's sqpmethod refuses ``key = value``, or ``None``."""
    opts = dict(SQP_BASE, print_time=False)
    if isinstance(value, dict) and isinstance(opts.get(key), dict):
        value = {**opts[key], **value}
    opts[key] = value
    error, _ = _build("sqpmethod", opts)
    if error is None:
        return None
    unknown = re.search(r"Unknown option: (\w+)", error)
    if unknown:
        where = "" if unknown.group(1) == key else f" {unknown.group(1)!r} in it"
        close = re.findall(r'^> "(\w+)"', error, re.M)[:1] if not where else []
        hint = f" (did you mean {close[0]!r}?)" if close else ""  # CasADi's guess, top level only
        return f"expected an option of sqpmethod{hint}, got an unknown key{where}"
    cast = re.search(r"Illegal type for \w+: (\w+) cannot be cast to (\w+)", error)
    if cast:
        return f"expected {_CASADI_TYPES.get(cast.group(2), cast.group(2))}, got {value!r}"
    return f"expected a value sqpmethod accepts, got {value!r} ({error.splitlines()[-1].strip()})"


def _close(key: str, names) -> str:
    close = difflib.get_close_matches(key, names, n=1, cutoff=0.75)
    return f" (did you mean {close[0]!r}?)" if close else ""


def solver_option_problems(solver: str, options: dict) -> tuple[str, str] | None:
    """The first of the user's options the solver refuses, as ``(key, "expected X, got Y")``.

    Parameters
    ----------
    solver : {"ipopt", "ipopt-lbfgs", "sqp"}
    options : dict
        The user's options (this package's own keys, :data:`PACKAGE_OPTIONS`, are skipped).
    """
    check = ipopt_option_problem if solver.startswith("ipopt") else sqp_option_problem
    for key, value in options.items():
        if key in PACKAGE_OPTIONS:
            continue
        memo = (check.__name__, str(key), repr(value))
        if memo not in _CHECKED:  # every start of a multi-start builds with the same options
            _CHECKED[memo] = check(str(key), value)
        if _CHECKED[memo] is not None:
            return str(key), _CHECKED[memo]
    return None


_CHECKED: dict = {}


def check_solver_options(solver: str, options: dict | None, where: str = "solver option") -> None:
    """Raise :class:`~seds_casadi.core.exceptions.InputError` ``"{where} KEY: expected X, got Y"``
    for the first option the solver refuses (:func:`solver_option_problems`).

    Parameters
    ----------
    solver : {"ipopt", "ipopt-lbfgs", "sqp"}
    options : dict, optional
    where : str
        What names the options in the message.
    """
    found = solver_option_problems(solver, options or {})
    if found is not None:
        raise InputError(f"{where} {found[0]}: {found[1]}")
