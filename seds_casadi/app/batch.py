"""``seds-casadi batch``: many problem files, one run folder each, on local processes or Dask.

Each problem runs in a worker (a local process, or a task on a ``dask.distributed``
cluster) inside a private temporary folder; the worker sends back its summary row and
the files of its run folder, and this process writes them, so the workers need to read
the problem files and their data but not to share the output folder.  A failing problem file
becomes a row of the summary (with its machine-readable ``error`` object, also in its
run folder's solve.json) and never stops the others.

Output: ``OUT/<problem name>/`` per problem file, ``OUT/summary.csv``, ``OUT/summary.md`` and
``OUT/batch.json``.  The batch's exit code is 0 when every run exits 0, else the largest
run exit code (4 internal error, 3 bad input, 2 solver failure, 1 not certified).
"""

from __future__ import annotations

import csv
import datetime as _dt
import io
import json
import os
import socket
import tempfile
import time
from pathlib import Path

from ..core.checks import check_positive_int
from ..core.exceptions import InputError
from ..core.extras import require
from ..core.fileio import jsonable, write_json_atomic, write_text_atomic
from ..core.log import quiet
from ..core.versions import library_versions
from .errors import EXIT_OK, error_record
from .rundir import RunFolder

BATCH_MARKERS = ("batch.json",)
"""A folder holding this file is a batch folder that ``--force`` may replace."""
SUMMARY_COLUMNS = ("problem", "run", "exit_code", "status", "verdict", "reproduction", "eq23", "time_s",
                   "error")
THREADS_PER_TASK = 1  # BLAS threads per task: local workers x threads never exceed the cores
DASK_CONNECT_TIMEOUT_S = 10


def available_cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_names(problem_files: list[str]) -> list[str]:
    """One run folder name per problem file: its stem, made unique with ``-2``, ``-3``, ..."""
    names, seen = [], {}
    for problem_file in problem_files:
        stem = Path(problem_file).stem or "problem"
        seen[stem] = seen.get(stem, 0) + 1
        names.append(stem if seen[stem] == 1 else f"{stem}-{seen[stem]}")
    return names


def _error_files(problem_file: str, name: str, exc: BaseException) -> tuple[dict, dict]:
    """The ``error`` record of a failed run, and its run folder: solve.json (and error.log)."""
    files = {}
    log_path = getattr(exc, "seds_error_log", None)
    if log_path is not None and Path(log_path).is_file():
        files["error.log"] = Path(log_path).read_bytes()
        exc.seds_error_log = f"{name}/error.log"  # where it ends up, relative to the batch folder
    record = error_record(exc)
    solve = {"problem": problem_file, "exit_code": record["code"], "error": record}
    files["solve.json"] = (json.dumps(solve, indent=1) + "\n").encode()
    return record, files


def run_one(problem_file: str, name: str) -> tuple[dict, dict]:
    """Worker task: solve one problem file in a private temporary folder.

    Returns
    -------
    row : dict
        The summary row (``SUMMARY_COLUMNS``; ``error`` is an error object or None).
    files : dict of str to bytes
        The run folder's files.
    """
    from threadpoolctl import threadpool_limits

    from .pipeline import run_problem

    t0 = time.perf_counter()
    row = dict.fromkeys(SUMMARY_COLUMNS)
    row.update(problem=problem_file, run=name)
    with tempfile.TemporaryDirectory(prefix="seds-batch-") as tmp, threadpool_limits(THREADS_PER_TASK):
        out = Path(tmp) / name
        try:
            outcome = run_problem(Path(problem_file), out)
        except Exception as exc:  # reported in the table; the other problem files go on
            row["error"], files = _error_files(problem_file, name, exc)
            row["exit_code"] = row["error"]["code"]
        else:
            files = {p.name: p.read_bytes() for p in sorted(out.iterdir())}
            row.update(exit_code=outcome["exit_code"], status=outcome["status"],
                       verdict="certified" if outcome["certified"] else "not certified",
                       reproduction=outcome["reproduction"],
                       eq23=outcome["accuracy"]["all"]["eq23"],
                       error=json.loads(files["solve.json"]).get("error"))
    row["time_s"] = time.perf_counter() - t0
    return row, files


def _failed_task(problem_file: str, name: str, exc: BaseException) -> tuple[dict, dict]:
    """A task whose worker itself failed (a crashed process, a lost Dask worker)."""
    record, files = _error_files(problem_file, name, exc)
    record["stage"] = "worker"
    row = dict.fromkeys(SUMMARY_COLUMNS)
    row.update(problem=problem_file, run=name, exit_code=record["code"], error=record)
    return row, files


def _run_local(tasks: list, jobs: int, log):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    log(f"batch: {len(tasks)} problem files on {jobs} local worker process(es), "
        f"{THREADS_PER_TASK} thread each")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(run_one, problem_file, name): (problem_file, name)
                   for problem_file, name in tasks}
        for future in as_completed(futures):
            try:
                yield future.result()
            except Exception as exc:  # the worker process died
                yield _failed_task(*futures[future], exc)


def _check_scheduler(address: str) -> None:
    """Refuse a malformed or unreachable address before a Client is made (a failed Client
    prints a traceback when it is garbage collected)."""
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, location = parse_address(address)
        if scheme in ("tcp", "tls"):
            socket.create_connection(parse_host_port(location), DASK_CONNECT_TIMEOUT_S).close()
    except (OSError, ValueError) as exc:
        raise InputError(f"--scheduler {address}: cannot connect to a Dask scheduler "
                         f"({exc.strerror if isinstance(exc, OSError) and exc.strerror else exc})"
                         ) from None


def _run_dask(tasks: list, address: str, log):
    from distributed import Client, as_completed

    _check_scheduler(address)
    try:
        client = Client(address, timeout=DASK_CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"--scheduler {address}: cannot connect to a Dask scheduler ({exc})") from None
    with client:
        threads = client.nthreads()
        log(f"batch: {len(tasks)} problem files on the Dask cluster at {address}: {len(threads)} worker(s), "
            f"{sum(threads.values())} thread(s)")
        futures = {client.submit(run_one, problem_file, name, pure=False): (problem_file, name)
                   for problem_file, name in tasks}
        for future in as_completed(futures):
            try:
                yield future.result()
            except Exception as exc:  # a lost worker or a task that could not run
                yield _failed_task(*futures[future], exc)


def _cell(row: dict, key: str) -> str:
    value = row[key]
    if key == "error":
        return "" if value is None else f"{value['stage']}: {value['message']}"
    if isinstance(value, float):
        return f"{value:.4g}"
    return "" if value is None else str(value)


def summary_csv(rows: list) -> str:
    """The summary table as CSV text (``SUMMARY_COLUMNS``)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(SUMMARY_COLUMNS)
    writer.writerows([_cell(row, key) for key in SUMMARY_COLUMNS] for row in rows)
    return buf.getvalue()


def summary_markdown(rows: list) -> str:
    """The summary table as markdown, with a count of outcomes first."""
    certified = sum(row["verdict"] == "certified" for row in rows)
    failed = sum(row["error"] is not None for row in rows)
    poor = sum(str(row.get("reproduction") or "").startswith("poor") for row in rows)
    lines = [f"# Batch of {len(rows)} problem file(s)", "",
             f"{certified} certified, {len(rows) - certified - failed} not certified without error, "
             f"{failed} with an error (see the error column and each run's solve.json); "
             f"{poor} with a poor reproduction of their demos.", "",
             "| " + " | ".join(SUMMARY_COLUMNS) + " |", "|" + "---|" * len(SUMMARY_COLUMNS)]
    for row in rows:
        lines.append("| " + " | ".join(_cell(row, k).replace("|", "\\|") for k in SUMMARY_COLUMNS) + " |")
    return "\n".join(lines) + "\n"


def batch_exit_code(rows: list) -> int:
    """0 when every run exits 0, else the largest run exit code."""
    return max((row["exit_code"] for row in rows), default=EXIT_OK)


def run_batch(problem_files, out, *, jobs: int | None = None, scheduler: str | None = None,
              force: bool = False, log=quiet) -> dict:
    """Run every problem file and write the batch folder.

    Parameters
    ----------
    problem_files : list of str or Path
        Problem files (TOML).
    out : str or Path
        The batch folder (checked before any work, see :mod:`seds_casadi.app.rundir`).
    jobs : int, optional
        Local worker processes (default: one per core, at most one per problem file); more than
        the cores is reduced to the cores.  Ignored with ``scheduler``.
    scheduler : str, optional
        Address of a ``dask.distributed`` scheduler (e.g. ``tcp://host:8786``); needs the
        ``dask`` extra (``pip install 'seds_casadi[dask]'``).
    force : bool
        Replace an existing batch folder.
    log : callable
        Gets the progress lines (default: discarded).

    Returns
    -------
    dict
        ``rows`` (one summary row per problem file, in the given order) and ``exit_code``.
    """
    problem_files = [os.path.abspath(p) for p in problem_files]  # workers may run in another folder
    if not problem_files:
        raise InputError("Expected at least one problem file, got none")
    if scheduler:
        require("dask")  # before the batch folder is made: nothing written without it
    cores = available_cores()
    if jobs is not None:
        jobs = check_positive_int("--jobs", jobs)
        if jobs > cores:
            log(f"note: --jobs {jobs} is more than the {cores} cores; using {cores}")
    jobs = min(jobs or cores, cores, len(problem_files))
    tasks = list(zip(problem_files, run_names(problem_files), strict=True))
    with RunFolder(out, force, markers=BATCH_MARKERS, inputs=problem_files) as run:
        results = _run_dask(tasks, scheduler, log) if scheduler else _run_local(tasks, jobs, log)
        rows = {}
        for row, files in results:
            folder = run.path / row["run"]
            folder.mkdir()
            for name, data in files.items():
                write_text_atomic(folder / name, data)
            rows[row["run"]] = row
            log(f"{row['run']}: exit {row['exit_code']}"
                + (f", {row['verdict']}" if row["verdict"] else f", {_cell(row, 'error')}"))
        ordered = [rows[name] for _, name in tasks]
        code = batch_exit_code(ordered)
        write_text_atomic(run.path / "summary.csv", summary_csv(ordered))
        write_text_atomic(run.path / "summary.md", summary_markdown(ordered))
        write_json_atomic(run.path / "batch.json", jsonable({
            "format": "seds-casadi/batch@1", "exit_code": code, "rows": ordered,
            "engine": {"scheduler": scheduler} if scheduler else {"local_processes": jobs},
            "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "versions": library_versions()}))
    log(f"wrote {run.shown}/: {len(ordered)} run folders, summary.csv, summary.md, batch.json")
    return {"rows": ordered, "exit_code": code}
