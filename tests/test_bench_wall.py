"""How benchmarks/bench_wall.py splits a process's time by stage (pure, no process run)."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from bench_wall import STAGES, split  # noqa: E402


def test_a_solve_is_split_into_its_stages_and_the_parts_add_up_to_the_wall_time():
    stages = {"data": 0.1, "em": 0.3, "start": 0.2, "build": 0.1, "solve": 0.4, "fit": 1.3,
              "verify": 0.5, "accuracy": 0.1, "report": 0.6}
    parts = split({"wall_s": 5.0, "run_s": 4.0, "stages": stages})
    assert parts["startup_import"] == pytest.approx(1.0)
    assert parts["fit_other"] == pytest.approx(0.3)  # the fit beyond EM, start, build, solve
    assert parts["verify"] == pytest.approx(0.6)  # with the accuracy table
    assert parts["other"] == pytest.approx(4.0 - 0.1 - 1.3 - 0.6 - 0.6)
    assert sum(parts[k] for k in STAGES) + parts["startup_import"] == pytest.approx(5.0)


def test_a_command_without_stage_records_is_start_up_and_the_rest():
    parts = split({"wall_s": 1.0, "run_s": 0.25, "stages": {}})
    assert parts["startup_import"] == pytest.approx(0.75) and parts["other"] == pytest.approx(0.25)
    assert all(parts[k] == 0.0 for k in STAGES[:-1])
