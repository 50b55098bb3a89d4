"""Raw benchmark rows in benchmarks/results/: merged per shape, so partial runs add up."""

from __future__ import annotations

import fcntl
import json
from pathlib import Path

from _common import ROOT

RESULTS = ROOT / "benchmarks" / "results"


def store(path: Path, name: str, results: dict) -> None:
    """Merge one shape's ``results`` into the JSON list at ``path`` under a file lock."""
    RESULTS.mkdir(exist_ok=True)
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        rows = {r["name"]: r for r in json.loads(path.read_text())} if path.exists() else {}
        rows.setdefault(name, {"name": name}).update(results)
        path.write_text(json.dumps(list(rows.values()), indent=1, default=float))


def load(path: Path, order: list[str] | None = None) -> list[dict]:
    """The stored rows, in ``order`` of names when given (names not stored are skipped)."""
    rows = json.loads(path.read_text()) if path.exists() else []
    if order is None:
        return rows
    by_name = {r["name"]: r for r in rows}
    return [by_name[n] for n in order if n in by_name]
