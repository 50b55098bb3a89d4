"""Exit codes and error records: each exception is classified once."""

import pytest

from seds_casadi.app.errors import (
    EXIT_CODES,
    error_message,
    error_record,
    exit_code,
    outcome_code,
    stage,
)
from seds_casadi.core.exceptions import InputError, NotCertifiedError, SolverError


@pytest.mark.parametrize("exc, code", [(InputError("x"), 3), (SolverError("x"), 2),
                                       (NotCertifiedError("x"), 1), (KeyboardInterrupt(), 130),
                                       (ZeroDivisionError("x"), 4), (ValueError("x"), 4)])
def test_exit_codes(exc, code):
    assert exit_code(exc) == code and code in EXIT_CODES


def test_outcome_code_and_the_error_record():
    assert outcome_code("optimal", True) == 0 and outcome_code("optimal_inaccurate", False) == 1
    assert outcome_code("user_limit", True) == 2
    with pytest.raises(ZeroDivisionError) as info, stage("verify"), stage("report"):
        raise ZeroDivisionError("a bug")
    record = error_record(info.value)
    assert record == {"code": 4, "stage": "report", "message": error_message(info.value),
                      "type": "ZeroDivisionError"}
    assert record["message"].startswith("internal error, a bug in seds-casadi")


def test_a_signal_whose_exception_was_lost_ends_the_run_at_the_stage_end():
    from seds_casadi.app.errors import clear_signals, note_signal, stage
    from seds_casadi.core.exceptions import Terminated

    with stage("solve"):
        pass  # no signal: nothing happens
    note_signal(15)  # as the SIGTERM handler does, before its exception is swallowed
    try:
        with pytest.raises(Terminated, match="signal 15"):
            with stage("solve"):
                pass
    finally:
        clear_signals()
    with stage("solve"):
        pass
