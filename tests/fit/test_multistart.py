"""The choice among starts, written without a solver."""

from types import SimpleNamespace

from seds_casadi.fit.multistart import StartRecord, best_start


def _start(certified, objective):
    record = StartRecord(2, 0, "optimal", objective, objective + 1, 10, 0.1, certified)
    return record, SimpleNamespace(objective_value=objective), f"out{objective}"


def test_certified_first_then_the_lowest_objective_then_the_first_of_equals():
    failed = (StartRecord(2, 1, "failed", float("nan"), float("nan"), 0, float("nan"), False), None,
              "x")
    starts = [_start(False, 0.1), failed, _start(True, 0.5), _start(True, 0.3), _start(True, 0.3)]
    record, result, out = best_start(starts)
    assert record.certified and result.objective_value == 0.3 and out == "out0.3"
    assert best_start(starts[3:]) [0] is starts[3][0]
    assert best_start([failed]) is None
    assert best_start([_start(False, 2.0), _start(False, 1.0)])[1].objective_value == 1.0


def test_start_record_is_json_ready():
    record = _start(True, 1.0)[0].to_dict()
    assert record["metric_start"] == "identity" and record["failure"] is None
