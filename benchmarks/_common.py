"""Shared pieces of the benchmark scripts: machine header, markdown tables, docs section writer."""

from __future__ import annotations

import datetime
import re
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seds_casadi._io import write_text_atomic  # noqa: E402
from seds_casadi._versions import library_versions, machine_description  # noqa: E402

DOC = ROOT / "docs" / "benchmarks.md"


def published_setup(objective: str = "likelihood") -> dict:
    """The fit settings the published paper-reproduction tables were measured with.

    The paper's Algorithm 1 start, its minors encoding, Ipopt's iteration limit of 500 and, for
    SEDS-MSE, eq. 21 alone (no density term): the defaults of that time.  bench_convergence.py
    measures today's defaults.
    """
    setup = {"initial_guess": "algorithm1", "encoding": "minors", "solver_options": {"max_iter": 500}}
    if objective == "mse":
        setup["density_weight"] = 0.0
    return setup


def header() -> str:
    """Machine, versions and date: every table states them."""
    v = library_versions()
    versions = ", ".join(f"{k} {val}" for k, val in v.items())
    return (f"Machine: {machine_description()}. Versions: {versions}. "
            f"Run on {datetime.date.today().isoformat()}.")


def table(columns: list[str], rows: list[list]) -> str:
    """A markdown table; floats to 3 significant digits unless preformatted."""
    def cell(x):
        if isinstance(x, float):
            return f"{x:.3g}" if abs(x) < 1000 else f"{x:.0f}"
        return str(x)
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(cell(x) for x in row) + " |" for row in rows]
    return "\n".join(lines)


def summary(values) -> dict:
    values = list(values)
    return {"mean": statistics.fmean(values), "median": statistics.median(values),
            "min": min(values), "max": max(values)}


def write_section(name: str, body: str) -> None:
    """Replace the ``<!-- name:start -->`` .. ``<!-- name:end -->`` block of docs/benchmarks.md."""
    start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
    text = DOC.read_text() if DOC.exists() else "# Benchmarks\n"
    block = f"{start}\n{body.strip()}\n{end}"
    pattern = re.compile(re.escape(start) + ".*?" + re.escape(end), re.S)
    if pattern.search(text):
        text = pattern.sub(lambda _: block, text)
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    write_text_atomic(DOC, text)


def median_time(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls after one warm-up (imports, caches)."""
    import time

    fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)
