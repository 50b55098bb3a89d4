"""Atomic file writes: a crash or an error never leaves half a file behind."""

from __future__ import annotations

import json
import os
from pathlib import Path


def write_text_atomic(path, text: str) -> Path:
    """Write ``text`` to ``path`` via a temporary file and a rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        tmp.write_text(text)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def write_json_atomic(path, data) -> Path:
    """Write ``data`` as indented JSON; NaN and inf are refused (not valid JSON)."""
    return write_text_atomic(path, json.dumps(data, indent=1, allow_nan=False) + "\n")


def progress(message: str) -> None:
    """One progress line on stderr (stdout stays for results)."""
    import sys

    print(f"[seds-casadi] {message}", file=sys.stderr, flush=True)
