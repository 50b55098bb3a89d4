"""Wall time per stage (EM, build, solve, verification, report, ...), summed in this process:
``solve.json``'s ``stage_s`` and ``benchmarks/bench_wall.py`` read it."""

from __future__ import annotations

import contextlib
import time

_TOTALS: dict[str, float] = {}


@contextlib.contextmanager
def timed(stage: str):
    """Add the wall time of the ``with`` block to ``stage``'s total (also when it raises).

    >>> reset()
    >>> with timed("em"):
    ...     pass
    >>> list(totals())
    ['em']
    """
    t0 = time.perf_counter()
    try:
        yield
    finally:
        _TOTALS[stage] = _TOTALS.get(stage, 0.0) + time.perf_counter() - t0


def totals() -> dict[str, float]:
    """Seconds per stage since the last :func:`reset` (stages run in worker processes are not
    seen here)."""
    return dict(_TOTALS)


def reset() -> None:
    """Start counting afresh (a run does, at its start)."""
    _TOTALS.clear()
