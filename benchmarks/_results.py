"""Raw benchmark rows in benchmarks/results/, each tagged with the run that measured it.

A results file is ``{"format": FORMAT, "runs": {id: record}, "rows": [row, ...]}``.  A run
record holds what the measurement depended on: the UTC date and the load average when the
script started, the commit (and whether the working tree had uncommitted changes), the machine,
the library versions and the command.  Every row carries ``"runs"``, the ids
of the runs that wrote it, so a table merged from partial runs can name all of them.
Rendering reads the provenance from here (``_common.header``), never from the rendering
machine.
"""

from __future__ import annotations

import datetime
import fcntl
import json
import os
import subprocess
import sys
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from _common import ROOT
from seds_casadi.core.versions import library_versions, machine_description

RESULTS = ROOT / "benchmarks" / "results"
FORMAT = "seds-casadi/bench-results@1"
_RUN: dict = {}


@dataclass
class Results:
    """The rows of one results file and the records of the runs that wrote them."""

    rows: list[dict] = field(default_factory=list)
    runs: dict[str, dict] = field(default_factory=dict)

    def ordered(self, key: str, order: list[str]) -> list[dict]:
        """The rows in ``order`` of their ``key`` field (values not stored are skipped)."""
        by_key = {r[key]: r for r in self.rows}
        return [by_key[k] for k in order if k in by_key]

    def runs_of(self, rows: list[dict] | None = None) -> list[dict]:
        """The run records ``rows`` (default: all rows) came from, oldest first."""
        ids = {i for r in (self.rows if rows is None else rows) for i in r.get("runs", [])}
        return sorted((self.runs[i] for i in ids if i in self.runs), key=lambda run: run["date"])


def combine(parts: list[Results]) -> Results:
    """Several files' rows and runs as one (a section rendered from several files)."""
    return Results(rows=[r for part in parts for r in part.rows],
                   runs={i: run for part in parts for i, run in part.runs.items()})


def _git(*args: str) -> str:
    try:
        out = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""


def _start_record() -> dict:
    """What the measurement depends on, read when the script starts (not when it saves).

    ``dirty`` ignores benchmarks/results/ and docs/benchmarks.md, which a run writes itself.
    """
    status = _git("status", "--porcelain", "--untracked-files=no", "--", ".",
                  ":!benchmarks/results", ":!docs/benchmarks.md")
    script = Path(sys.argv[0]).resolve()
    try:
        script = script.relative_to(ROOT)
    except ValueError:
        pass
    return {"date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "commit": _git("rev-parse", "--short", "HEAD") or "unknown", "dirty": bool(status),
            "machine": machine_description(), "versions": library_versions(),
            "load_average": round(os.getloadavg()[0], 2),
            "command": " ".join(["python", str(script), *_flags(sys.argv[1:])]), "note": ""}


def current_run(note: str = "") -> tuple[str, dict]:
    """This process's run id and record (every store of a run shares them)."""
    if not _RUN:
        record = dict(_START)
        _RUN.update(id=f"{record['date']} {os.getpid()}", record=record)
    if note:
        _RUN["record"]["note"] = note
    return _RUN["id"], _RUN["record"]


def _flags(argv: list[str]) -> list[str]:
    """The command's arguments without ``--note TEXT`` (the note is recorded on its own), an
    absolute path as ``DIR`` (it names one machine's folder, e.g. ``--baseline DIR``)."""
    out, skip = [], False
    for arg in argv:
        if skip:
            skip = False
        elif arg == "--note":
            skip = True
        elif not arg.startswith("--note="):
            out.append("DIR" if os.path.isabs(arg) else arg)
    return out


def load(path: Path) -> Results:
    """The stored rows and runs; a missing file is empty, a bare list (older files) has no runs."""
    if not path.exists():
        return Results()
    data = json.loads(path.read_text())
    if isinstance(data, list):
        return Results(rows=data)
    return Results(rows=data["rows"], runs=data["runs"])


def _write(path: Path, results: Results) -> None:
    used = {i for r in results.rows for i in r.get("runs", [])}
    data = {"format": FORMAT, "runs": {i: run for i, run in sorted(results.runs.items()) if i in used},
            "rows": results.rows}
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=float))
    os.replace(tmp, path)


@contextmanager
def _locked(path: Path):
    RESULTS.mkdir(parents=True, exist_ok=True)
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield load(path)


def _tag(row: dict, run_id: str) -> None:
    if run_id not in row.setdefault("runs", []):
        row["runs"].append(run_id)


def store(path: Path, key: dict, results: dict, note: str = "") -> None:
    """Merge ``results`` into the row whose fields match ``key`` (a new row if none), under a lock.

    Several processes may store into one file at once; the row records this run.
    """
    run_id, record = current_run(note)
    with _locked(path) as stored:
        row = next((r for r in stored.rows if all(r.get(k) == v for k, v in key.items())), None)
        if row is None:
            row = dict(key)
            stored.rows.append(row)
        row.update(results)
        _tag(row, run_id)
        stored.runs[run_id] = record
        _write(path, stored)


def unsaved(rows: list[dict]) -> Results:
    """``rows`` as this run's, not written: a subset run is a check, not the published table."""
    run_id, record = current_run()
    return Results(rows=[{**r, "runs": [run_id]} for r in rows], runs={run_id: record})


def save(path: Path, rows: list[dict], runs: dict | None = None, note: str = "") -> None:
    """Replace the file's rows by ``rows``; rows without ``"runs"`` are this run's.

    ``runs`` holds the records of rows kept from earlier runs (``Results.runs`` of a resumed file).
    """
    run_id, record = current_run(note)
    for row in rows:
        if not row.get("runs"):
            row["runs"] = [run_id]
    with _locked(path):
        _write(path, Results(rows=rows, runs={**(runs or {}), run_id: record}))


_START = _start_record()
