"""Degenerate data is found before EM, and the finding does not depend on the units."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.demos import DEGENERATE_SPREAD, Demo, check_times, degenerate_problem
from seds_casadi.data.lasa import load_lasa, protocol_p1
from seds_casadi.fit.initial import fit_em

UNITS = [(1.0, 1.0), (1e-3, 1.0), (1e3, 1 / 3600), (1e-6, 3600.0), (1e6, 1e-6)]
"""(length, time) factors: mm/s as given, m/s, um/h, km/h, and far beyond."""


def test_the_lasa_demos_pass_in_every_unit():
    for shape in ("Angle", "Sine", "CShape"):
        demos = protocol_p1(load_lasa(shape))
        for length, time in UNITS:
            scaled = demos.rescaled(length, time)
            assert degenerate_problem(scaled.X, scaled.Xd, 7) is None, (shape, length, time)


def _line(n=30):
    t = np.linspace(0.0, 1.0, n)[:, None]
    return np.hstack([1.0 - t, (1.0 - t) ** 2])


CASES = {
    "zero velocities": (_line(), np.zeros((30, 2)), None, "velocities: expected velocities that are "
                        "not all zero, got all zero"),
    "constant velocities": (_line(), np.tile([1.0, -2.0], (30, 1)), None,
                            "velocities: expected velocities that vary"),
    "one position": (np.ones((30, 2)), -_line(), None, "positions: expected positions that vary"),
    "too few distinct": (np.tile(_line(3), (5, 1)), np.tile(-_line(3), (5, 1)), 4,
                         "expected at least K = 4 distinct samples for 4 components, got 3"),
}


@pytest.mark.parametrize("length, time", UNITS)
@pytest.mark.parametrize("name", sorted(CASES))
def test_each_degenerate_case_is_found_in_every_unit(name, length, time):
    X, Xd, k, message = CASES[name]
    found = degenerate_problem(X * length, Xd * length / time, k)
    assert found is not None and message in found


def test_overflowing_squares_are_refused_and_near_misses_are_not():
    X = _line()
    assert "positions: expected values whose squares are finite" in degenerate_problem(1e300 * X, -X)
    assert "velocities: expected values whose squares" in degenerate_problem(X, -1e160 * X)
    assert degenerate_problem(1e140 * X, -1e140 * X) is None  # large, but the squares fit


def test_the_spread_bound_is_relative():
    X, Xd = _line(), np.tile([1.0, -2.0], (30, 1))
    noisy = Xd + 10 * DEGENERATE_SPREAD * np.random.default_rng(0).standard_normal(Xd.shape)
    assert degenerate_problem(X, noisy) is None  # spread 1e-8 of the size: data, not a constant
    assert degenerate_problem(X, Xd + 0.1 * DEGENERATE_SPREAD) is not None


def test_em_refuses_degenerate_data_itself():
    with pytest.raises(InputError, match="velocities: expected velocities that are not all zero"):
        fit_em(_line(), np.zeros((30, 2)), 2)


@pytest.mark.parametrize("times, match", [
    ([0.0, 1.0, 1.0, 2.0], r"got t\[1\] = 1 and t\[2\] = 1 \(a repeated time stamp\)"),
    ([0.0, 2.0, 1.0], r"got t\[1\] = 2 and t\[2\] = 1 \(time going back\)"),
])
def test_times_that_repeat_or_go_back_are_named(times, match):
    with pytest.raises(InputError, match=match):
        check_times(np.array(times))
    with pytest.raises(InputError, match=match):
        Demo.from_positions(np.zeros((len(times), 2)) + np.arange(len(times))[:, None], times)
