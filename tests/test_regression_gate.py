"""The CI regression gate's decision (benchmarks/regression_gate.py), without a solver."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from regression_gate import EQ23_SLACK, judge  # noqa: E402

REF = {"eq23": 0.20}
KNOWN = {"eq23": 0.15, "known_status": "user_limit", "known_issue": "MSE stalls"}


def got(status="optimal", eq23=0.20, certified=True):
    return {"status": status, "eq23": eq23, "certified": certified}


def test_an_optimal_certified_run_at_the_reference_passes():
    assert judge("a.toml", got(eq23=0.20 + 0.5 * EQ23_SLACK), REF) == []


@pytest.mark.parametrize("run,words", [
    (got(status="user_limit"), "expected 'optimal'"),
    (got(eq23=0.20 + 2 * EQ23_SLACK), "worse than the reference"),
    (got(certified=False), "not certified"),
])
def test_each_regression_fails_the_gate(run, words):
    failures = judge("a.toml", run, REF)
    assert len(failures) == 1 and words in failures[0]


def test_a_known_status_must_stay_as_recorded_either_way():
    assert judge("s.toml", got(status="user_limit", eq23=0.15), KNOWN) == []
    assert "refresh the reference" in judge("s.toml", got(status="optimal", eq23=0.15), KNOWN)[0]
    assert judge("s.toml", got(status="user_limit", eq23=0.2), KNOWN)[0].endswith(
        f"by more than {EQ23_SLACK}")
