"""Reading the package's TOML files (problem files, obstacle files) within bounds checked before
parsing: the parser's time and memory grow fast with the depth and length of a key (50,000
dotted parts exhaust it), and no file of this package has a key near the bounds."""

from __future__ import annotations

import re
import tomllib

from ..core.exceptions import InputError
from ..core.fileio import read_utf8

MAX_KEY_PARTS = 8
"""The most dotted parts of one TOML key or table header (``[data.preprocess]`` has 2)."""
MAX_KEY_LENGTH = 200
"""The most characters of one TOML key or table header."""
_DOTTED_CHAIN = re.compile(r"(?<![A-Za-z0-9_\"'-])(?:(?:[A-Za-z0-9_-]++|\"[^\"\n]*+\"|'[^'\n]*+')"
                           r"[ \t]*+\.[ \t]*+)" f"{{{MAX_KEY_PARTS}}}")
"""MAX_KEY_PARTS dotted parts and more.  Linear time: a chain starts only where no key
character precedes it, and no part gives back what it matched (a 60,000-character value
made the naive pattern take a minute)."""
_STRING = re.compile(r"\"(?:[^\"\\\n]|\\.)*+\"|'[^'\n]*+'")
"""One-line TOML strings, emptied before keys are looked for."""


def check_key_sizes(text: str, path, error=InputError) -> None:
    """Refuse a key of more than :data:`MAX_KEY_PARTS` dotted parts or :data:`MAX_KEY_LENGTH`
    characters before parsing: the TOML parser's time and memory grow fast with them (50,000
    parts exhaust it), and no key of the schema comes near.

    Dotted chains are looked for anywhere (inline tables too); lengths on the lines that start
    with a key or a ``[header]``, outside multi-line strings.

    Parameters
    ----------
    text : str
        The TOML text.
    path : str or Path
        The file, for the message.
    error : type
        The :class:`~seds_casadi.core.exceptions.InputError` subclass raised.
    """
    keys = _STRING.sub('""', text)  # a dotted value is no key
    chain = _DOTTED_CHAIN.search(keys)
    if chain is not None:
        number = keys.count("\n", 0, chain.start()) + 1
        raise error(f"{path}: line {number}: expected a key of at most {MAX_KEY_PARTS} "
                               f"dotted parts, got more ({chain.group(0)[:40]!r}...)")
    in_string = None
    for number, line in enumerate(text.splitlines(), start=1):
        if in_string:
            in_string = None if in_string in line else in_string
            continue
        key = _line_key(line)
        if key is not None and len(key) > MAX_KEY_LENGTH:
            raise error(f"{path}: line {number}: expected a key of at most "
                                   f"{MAX_KEY_LENGTH} characters, got {len(key)}")
        in_string = _opens_multiline(line)


def _line_key(line: str) -> str | None:
    """The key or table header a TOML line starts with, or ``None``."""
    stripped = line.strip()
    if stripped.startswith("["):
        return stripped.lstrip("[").split("]")[0].strip()
    if "=" in stripped and not stripped.startswith("#"):
        return stripped.split("=", 1)[0].strip()
    return None


def _opens_multiline(line: str) -> str | None:
    """The delimiter of a multi-line string the line leaves open, or ``None``."""
    for quote in ('"""', "'''"):
        if line.count(quote) % 2 == 1:
            return quote
    return None


def load_toml(path, what: str, error=InputError) -> dict:
    """The parsed TOML file at ``path``: read within its size limit, keys bounded, and a parse
    failure as one ``error`` naming the file.

    Parameters
    ----------
    path : Path
    what : str
        The kind of file, for the messages (``"problem file"``).
    error : type
        The :class:`~seds_casadi.core.exceptions.InputError` subclass to raise.
    """
    text = read_utf8(path, what, error)
    check_key_sizes(text, path, error)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML ({exc})") from None
    except RecursionError:
        raise error(f"{path}: not valid TOML (nested too deeply)") from None
