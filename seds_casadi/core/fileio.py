"""Atomic file writes and bounded, strict reads: a crash or an error never leaves half a file
behind, and no input file is read past its size limit (:data:`READ_LIMITS`)."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

MiB = 1 << 20
READ_LIMITS = {
    "problem file": 1 * MiB,
    "obstacle file": 1 * MiB,
    "model file": 64 * MiB,
    "YAML model": 16 * MiB,
    "text model": 64 * MiB,
    ".mat model": 256 * MiB,
    "csv file": 512 * MiB,
    "npz file": 1024 * MiB,
    "target path CSV": 64 * MiB,
}
"""The largest file, in bytes, read of each kind (an npz archive: also its arrays unpacked).
Far above any real model or demo set, low enough that a wrong path (a disk image, a log)
is refused in a line instead of filling the memory."""
DEFAULT_READ_LIMIT = 64 * MiB


def read_limit(kind: str) -> int:
    """The size limit, in bytes, of a file of ``kind`` (:data:`READ_LIMITS`)."""
    return READ_LIMITS.get(kind, DEFAULT_READ_LIMIT)


def path_problem(path) -> str | None:
    """What makes ``path`` unusable as a file name (a NUL or another control character), or ``None``."""
    text = os.fspath(path)
    if isinstance(text, bytes):
        text = text.decode("utf-8", "replace")
    for i, char in enumerate(text):
        if ord(char) < 32 or ord(char) == 127:
            return f"a control character {char!r} at position {i}"
    return None


def check_path_text(path, what: str, error=None) -> None:
    """Refuse a path holding a NUL or another control character, naming ``what`` it is.

    Parameters
    ----------
    path : str, bytes or Path
    what : str
        What the path is, for the message (``"output folder"``, ``"p.toml: [data] path"``).
    error : type, optional
        The :class:`~seds_casadi.core.exceptions.InputError` subclass raised.
    """
    problem = path_problem(path)
    if problem is not None:
        if error is None:
            from .exceptions import InputError as error
        raise error(f"{what} {os.fspath(path)!r}: expected a path without control characters, "
                    f"got {problem}")


_FILE_TYPES = ((stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"),
               (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a named pipe"),
               (stat.S_ISSOCK, "a socket"))


def check_input_file(path, kind: str, error=None, limit: int | None = None) -> int:
    """Check that ``path`` is a readable regular file within the size limit; return its size.

    Parameters
    ----------
    path : str or Path
    kind : str
        What the file is (``"problem file"``, ``"npz file"``, ...): the message and the limit.
    error : type, optional
        The :class:`~seds_casadi.core.exceptions.InputError` subclass raised.
    limit : int, optional
        Bytes (default :func:`read_limit` of ``kind``).

    Raises
    ------
    InputError
        A control character in the path, a missing file, a folder, a device, a pipe or a socket,
        or a file over the limit.
    """
    if error is None:
        from .exceptions import InputError as error
    check_path_text(path, kind, error)
    limit = read_limit(kind) if limit is None else limit
    try:
        info = os.stat(path)
    except OSError as exc:
        raise error(f"{path}: cannot read {kind} ({exc.strerror})") from None
    for test, name in _FILE_TYPES:
        if test(info.st_mode):
            raise error(f"{path}: expected {_a(kind)} (a regular file), got {name}")
    if info.st_size > limit:
        raise error(f"{path}: expected {_a(kind)} of at most {_size(limit)}, got {_size(info.st_size)}")
    return info.st_size


def read_bounded(path, kind: str, error=None, limit: int | None = None) -> bytes:
    """The bytes of ``path`` after :func:`check_input_file`, never more than the limit (a file
    that grows, or claims size 0 as in /proc, is still cut off).

    Parameters
    ----------
    path : str or Path
    kind : str
        What the file is: the message and the limit (:data:`READ_LIMITS`).
    error : type, optional
        The :class:`~seds_casadi.core.exceptions.InputError` subclass raised.
    limit : int, optional
        Bytes (default :func:`read_limit` of ``kind``).
    """
    if error is None:
        from .exceptions import InputError as error
    limit = read_limit(kind) if limit is None else limit
    check_input_file(path, kind, error, limit)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(limit + 1)
    except OSError as exc:
        raise error(f"{path}: cannot read {kind} ({exc.strerror})") from None
    if len(raw) > limit:
        raise error(f"{path}: expected {_a(kind)} of at most {_size(limit)}, got more")
    return raw


def _a(kind: str) -> str:
    """``kind`` with its article, as it is said ("an obstacle file", "an npz file")."""
    return f"{'an' if kind[:1] in 'aeiou' or kind.startswith('npz') else 'a'} {kind}"


def _size(n: int) -> str:
    return f"{n / MiB:.4g} MiB" if n >= MiB else f"{n} bytes"


def write_text_atomic(path, text: str | bytes) -> Path:
    """Write ``text`` (str or bytes) to ``path`` via a temporary file and a rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        if isinstance(text, bytes):
            tmp.write_bytes(text)
        else:
            tmp.write_text(text)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def read_utf8(path: Path, kind: str, error=None) -> str:
    """The text of ``path``; an unreadable or non-UTF-8 file raises ``error`` (an
    :class:`~seds_casadi.core.exceptions.InputError` class) naming the file and the first bad byte.

    A leading byte-order mark is dropped; the file is read as :func:`read_bounded` does.

    Parameters
    ----------
    path : Path
    kind : str
        What the file is, for the message.
    error : type, optional
        The :class:`InputError` subclass raised (default :class:`InputError`).
    """
    if error is None:
        from .exceptions import InputError as error
    raw = read_bounded(path, kind, error)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: expected a {kind} in UTF-8 text, got byte {raw[exc.start]:#04x} at "
                    f"offset {exc.start}") from None


def write_json_atomic(path, data) -> Path:
    """Write ``data`` as indented JSON; NaN and inf are refused (not valid JSON)."""
    return write_text_atomic(path, json.dumps(data, indent=1, allow_nan=False) + "\n")


def jsonable(obj):
    """Recursively convert numpy values, tuples and complex numbers to JSON types.

    Non-finite floats become ``None`` (JSON has no NaN); complex numbers ``[re, im]``.
    """
    import math

    import numpy as np

    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, complex):
        return [jsonable(obj.real), jsonable(obj.imag)]
    if isinstance(obj, Path):
        return str(obj)
    return obj
