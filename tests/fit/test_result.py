"""What a solve returns: solve.json's content and what is read from the solver's statistics."""

import json

import numpy as np

from seds_casadi.fit.result import SolveResult, ipopt_timing, iteration_history
from seds_casadi.model.zoo import random_certified


def result(tmp_path=None, **overrides):
    fields = dict(model=random_certified(2, 2, seed=0), status="optimal", raw_status="Solve_Succeeded",
                  returned_best_feasible=False, objective_value=1.5, initial_objective_value=3.0,
                  iterations=4, timings={"solve_s": np.float64(0.25)}, lambda_max=[np.float64(-1.0)])
    if tmp_path is not None:
        fields.update(log_path=str(tmp_path / "ipopt.log"), log_text="iteration log\n")
    return SolveResult(**{**fields, **overrides})


def test_solve_json_holds_no_model_and_no_log_text_but_the_versions():
    out = result().to_dict()
    assert "model" not in out and "log_text" not in out
    assert out["status"] == "optimal" and out["versions"]["casadi"]
    json.dumps(out, allow_nan=False)  # numpy scalars made plain


def test_write_puts_solve_json_and_the_log_once(tmp_path):
    res = result(tmp_path)
    path = res.write(tmp_path)
    assert json.loads(path.read_text())["iterations"] == 4
    assert (tmp_path / "ipopt.log").read_text() == "iteration log\n"
    (tmp_path / "ipopt.log").write_text("kept")
    res.write(tmp_path)
    assert (tmp_path / "ipopt.log").read_text() == "kept"  # an existing log is not overwritten


def test_ipopt_timing_reads_the_wall_seconds_of_the_last_block():
    log = ("OverallAlgorithm....................:      0.120 (sys:      0.010 wall:      0.131)\n"
           " LinearSystemFactorization.........:      0.020 (sys:      0.000 wall:      0.021)\n"
           "this line is not a timing line\n")
    assert ipopt_timing(log) == {"OverallAlgorithm": 0.131, "LinearSystemFactorization": 0.021}


def test_iteration_history_renames_obj_and_keeps_known_columns():
    stats = {"iterations": {"obj": [3.0, 2.0], "inf_pr": [1e-1, 1e-3], "unknown": [0, 0]}}
    assert iteration_history(stats) == [{"objective": 3.0, "inf_pr": 0.1},
                                        {"objective": 2.0, "inf_pr": 0.001}]
    assert iteration_history({}) == []
