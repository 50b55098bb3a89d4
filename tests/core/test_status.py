"""The solver status names."""

from seds_casadi.core import status


def test_solved_statuses_are_statuses_and_a_failed_start_is_not_one():
    assert set(status.SOLVED_STATUSES) == {status.OPTIMAL, status.OPTIMAL_INACCURATE}
    assert set(status.SOLVED_STATUSES) < set(status.STATUSES)
    assert status.START_FAILED not in status.STATUSES
    assert len(set(status.STATUSES)) == len(status.STATUSES)
