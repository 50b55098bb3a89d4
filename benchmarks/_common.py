"""Shared pieces of the benchmark scripts: machine header, markdown tables, docs section writer."""

from __future__ import annotations

import json
import re
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seds_casadi.core.fileio import write_text_atomic  # noqa: E402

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


def header(runs: list[dict]) -> str:
    """Where, when and with what the rows were measured, read from their run records.

    ``runs`` are ``_results`` run records, oldest first; runs on one machine with one set of
    versions share a sentence.
    """
    if not runs:
        return "Provenance: not recorded."
    groups: dict = {}
    for run in runs:
        groups.setdefault((run["machine"], json.dumps(run["versions"], sort_keys=True)), []).append(run)
    return " ".join(_provenance(group) for group in groups.values())


def _provenance(runs: list[dict]) -> str:
    versions = ", ".join(f"{k} {v}" for k, v in runs[0]["versions"].items())
    dates = sorted({run["date"][:10] for run in runs})
    when = dates[0] if len(dates) == 1 else f"{dates[0]} to {dates[-1]}"
    commits = list(dict.fromkeys(
        run["commit"] + (" with uncommitted changes" if run.get("dirty") else "") for run in runs))
    count = "" if len(runs) == 1 else f" in {len(runs)} runs"
    text = (f"Measured{count} on {when} at commit{'s' if len(commits) > 1 else ''} "
            f"{', '.join(commits)}. Machine: {runs[0]['machine']}. Versions: {versions}.")
    if any(run.get("backfilled") for run in runs):
        text += (" (Provenance recovered from the repository history and the tables' earlier "
                 "headers.)")
    return text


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


def run_notes(runs: list[dict]) -> list[str]:
    """The runs' own notes (how a run was made, e.g. the load), as list items."""
    return [f"- Note: {run['note']}" for run in runs if run.get("note")]
