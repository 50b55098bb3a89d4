"""How a refusal of the command line looks, checked the same way by every table of bad input.

A refusal is exit 3 with one line on stderr, ``seds-casadi: error: PLACE: expected X, got Y``:
no traceback, no solver's source paths, the place (a file, a ``[section]`` or key, a flag or
the output path) named once, lower-case ``expected``, and nothing left behind.
"""

import re
from pathlib import Path

from seds_casadi.app.cli import main

PREFIX = "seds-casadi: error: "
PLACE = re.compile(r"/|\.(toml|json|npz|csv|yaml|yml|mat|txt)\b|--[a-z]|\[[a-z.]+\]|^argument |"
                   r"^output (folder|file)")
"""A message names where the problem is: a path, a file name, a flag or a [section]."""
LEAKS = ("Traceback", ".cpp:", "casadi/core", "internal error", "Error calling", "\n")


def style_problems(line: str) -> list[str]:
    """What is wrong with the style of one refusal line (empty when it is right)."""
    problems = []
    if not line.startswith(PREFIX):
        problems.append(f"does not start with {PREFIX!r}")
    message = line[len(PREFIX):]
    if not PLACE.search(message):
        problems.append("names no file, section, key, flag or output path")
    if re.search(r"\bExpected\b", message):
        problems.append("capital 'Expected' (the style is 'PLACE: expected X, got Y')")
    problems += [f"leaks {leak!r}" for leak in LEAKS if leak in message]
    paths = re.findall(r"(?:^|(?<=[\s'\"(]))(/[^\s:'\",()]+)", message)
    repeated = sorted({p for p in paths if paths.count(p) > 1 and len(p) > 8})
    if repeated:
        problems.append(f"repeats the path {repeated[0]}")
    return problems


def tree(folder: Path) -> dict:
    """Every file and folder under ``folder`` with its bytes (``None`` for a folder)."""
    return {str(p.relative_to(folder)): p.read_bytes() if p.is_file() else None
            for p in sorted(folder.rglob("*"))}


def assert_refused(argv: list, code: int, pattern: str, capsys, folder: Path) -> str:
    """Run ``argv``; assert the exit code, the one line, its style and that ``folder`` is as it was."""
    before = tree(folder)
    capsys.readouterr()
    assert main(argv) == code
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert lines, "no message on stderr"
    assert len(lines) == 1, err
    assert re.search(pattern, lines[0]), lines[0]
    assert style_problems(lines[0]) == [], (lines[0], style_problems(lines[0]))
    assert tree(folder) == before
    return lines[0]
