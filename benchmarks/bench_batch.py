"""The 30 LASA shapes with the recommended configuration in ``seds-casadi batch`` on 2 local
worker processes: the whole command's wall time, with and without ``--no-report``.

Each shape gets a problem file that names only its data (protocol P1), like
``problems/lasa_angle_default.toml``, so the fit is ``fit.config.RECOMMENDED`` of the tree that
runs; the rows keep which it was, so earlier recommendations stay in the table.  The command
runs as a new process, timed from outside; per run, ``batch.json``'s ``time_s`` (the worker's
time for that problem file).

Usage: python benchmarks/bench_batch.py [--jobs 2] [--render-only] [--no-write]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import ROOT, header, table, write_section
from _results import RESULTS, load, store
from seds_casadi.data.lasa import lasa_names
from seds_casadi.fit.config import RECOMMENDED

PATH = RESULTS / "bench_batch.json"
PROBLEM = """[data]
source = "lasa"
shape = "{shape}"

[data.preprocess]
subsample = 10
trim_speed = 1.0
"""


def run_batch(jobs: int, report: bool) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp:
        files = []
        for shape in lasa_names():
            path = Path(tmp) / f"{shape}.toml"
            path.write_text(PROBLEM.format(shape=shape))
            files.append(str(path))
        out = Path(tmp) / "out"
        argv = [sys.executable, "-m", "seds_casadi.app.cli", "--quiet", "batch", *files, "--out",
                str(out), "--jobs", str(jobs)] + ([] if report else ["--no-report"])
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        t0 = time.perf_counter()
        proc = subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        rows = json.loads((out / "batch.json").read_text())["rows"]
    return {"report": report, "jobs": jobs, "wall_s": wall, "exit_code": proc.returncode,
            "n": len(rows), "certified": sum(r["verdict"] == "certified" for r in rows),
            "errors": sum(r["error"] is not None and r.get("status") is None for r in rows),
            "median_task_s": statistics.median(r["time_s"] for r in rows),
            "sum_task_s": sum(r["time_s"] for r in rows)}


def recommended_label() -> str:
    """``fit.config.RECOMMENDED`` as the table names it, e.g. ``n_components 6, ...``."""
    return ", ".join(f"{k} {v}" for k, v in RECOMMENDED.items())


def render(stored) -> str:
    body = [[r["configuration"], "full report" if r["report"] else "--no-report", r["jobs"], r["n"],
             r["wall_s"], r["median_task_s"], r["sum_task_s"], r["certified"], r["exit_code"]]
            for r in stored.rows]
    return "\n\n".join([
        "## The 30 LASA shapes in `seds-casadi batch` (bench_batch.py)", header(stored.runs_of()),
        "The recommended configuration of the tree that ran, in the first column (problem files "
        "that name only their data; `fit.config.RECOMMENDED`, today "
        f"`{recommended_label()}`), `seds-casadi batch --jobs 2`, one process timed "
        "from outside; `task s` is a worker's time per problem file (`batch.json`). The earlier "
        "recommendation fits once; today's fits 4 validation folds, the chosen one and its "
        "rollout refinement, and its rows ran beside other benchmarks (load 4 on 2 cores).",
        table(["recommended configuration", "report", "jobs", "problems", "wall s",
               "median task s", "sum of tasks s", "certified", "batch exit code"], body)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--note", default="")
    args = ap.parse_args()
    if not args.render_only:
        for report in (True, False):
            row = dict(run_batch(args.jobs, report), configuration=recommended_label())
            print(row, flush=True)
            store(PATH, {k: row[k] for k in ("configuration", "report", "jobs")}, row, args.note)
    text = render(load(PATH))
    print(text)
    if not args.no_write:
        write_section("bench_batch", text)


if __name__ == "__main__":
    main()
