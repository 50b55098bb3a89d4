"""Atomic file writes and strict text reads: a crash or an error never leaves half a file behind."""

from __future__ import annotations

import json
import os
from pathlib import Path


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

    A leading byte-order mark is dropped.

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
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise error(f"{path}: cannot read {kind} ({exc.strerror})") from None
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
