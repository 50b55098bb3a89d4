"""Progress lines: the ``log`` callbacks every long-running function takes."""

from __future__ import annotations


def progress(message: str) -> None:
    """One progress line on stderr (stdout stays for results)."""
    import sys

    print(f"[seds-casadi] {message}", file=sys.stderr, flush=True)


def quiet(message: str) -> None:
    """The default ``log`` callback: discard progress lines."""
