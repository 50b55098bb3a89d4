"""Benchmark provenance (benchmarks/_results.py, _common.header): rows carry their runs."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import _results  # noqa: E402
from _common import header  # noqa: E402


def run_record(date, commit, machine="2 cores, CPU A", **extra):
    return {"date": date, "commit": commit, "dirty": False, "machine": machine,
            "versions": {"python": "3.11", "casadi": "3.8"}, "command": "python benchmarks/b.py",
            "note": "", **extra}


@pytest.fixture
def fresh_run(monkeypatch, tmp_path):
    """A new process's run: its own id and record."""
    monkeypatch.setattr(_results, "RESULTS", tmp_path)
    monkeypatch.setattr(_results, "_RUN", {})
    return tmp_path


def test_store_tags_rows_with_the_run_and_keeps_earlier_runs(fresh_run):
    path = fresh_run / "b.json"
    path.write_text(json.dumps({"format": _results.FORMAT,
                                "runs": {"old": run_record("2026-01-01T00:00:00+00:00", "aaaaaaa")},
                                "rows": [{"name": "Angle", "e": 0.3, "runs": ["old"]}]}))
    _results.store(path, {"name": "Sine"}, {"e": 0.2}, note="idle cores")
    stored = _results.load(path)
    by_name = {r["name"]: r for r in stored.rows}
    assert by_name["Angle"]["runs"] == ["old"]
    (new_id,) = by_name["Sine"]["runs"]
    assert new_id != "old" and stored.runs[new_id]["note"] == "idle cores"
    for key in ("date", "commit", "dirty", "machine", "versions", "load_average", "command"):
        assert key in stored.runs[new_id]
    assert [r["commit"] for r in stored.runs_of()][0] == "aaaaaaa"  # oldest first


def test_runs_no_row_refers_to_are_dropped(fresh_run):
    path = fresh_run / "b.json"
    _results.save(path, [{"name": "Angle"}], runs={"gone": run_record("2026-01-01", "bbbbbbb")})
    assert "gone" not in _results.load(path).runs


def test_a_file_of_bare_rows_loads_without_runs(tmp_path):
    path = tmp_path / "old.json"
    path.write_text(json.dumps([{"name": "Angle"}]))
    stored = _results.load(path)
    assert stored.rows == [{"name": "Angle"}] and stored.runs_of() == []
    assert header(stored.runs_of()) == "Provenance: not recorded."


def test_the_header_names_every_run_and_groups_by_machine():
    runs = [run_record("2026-01-01T10:00:00+00:00", "aaaaaaa"),
            run_record("2026-01-02T10:00:00+00:00", "bbbbbbb", dirty=True),
            run_record("2026-01-03T10:00:00+00:00", "ccccccc", machine="2 cores, CPU B")]
    text = header(runs)
    assert "Measured in 2 runs on 2026-01-01 to 2026-01-02 at commits aaaaaaa, " \
           "bbbbbbb with uncommitted changes. Machine: 2 cores, CPU A." in text
    assert "Measured on 2026-01-03 at commit ccccccc. Machine: 2 cores, CPU B." in text
    assert "python 3.11, casadi 3.8" in text


def test_the_command_keeps_its_flags_but_not_the_note():
    assert _results._flags(["--tag", "x", "--note", "busy cores", "--resume", "--note=y"]) == \
        ["--tag", "x", "--resume"]
