"""Accuracy measures: eq. 23, RMSE, direction error, DTW, swept area, distances; self-crossings."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.synthetic import synthetic_loop
from seds_casadi.verification.measures import (
    direction_error,
    dtw_distance,
    eq23,
    eq23_pointwise,
    final_distance,
    self_crossings,
    swept_error_area,
    velocity_rmse,
)
from tests.tolerances import TOL_EXACT


def test_eq23_hand_computed():
    true = np.array([[1.0, 0.0], [0.0, 2.0], [3.0, 4.0]])
    pred = np.array([[1.0, 0.0], [0.0, 1.0], [-3.0, -4.0]])
    # point 1 exact: 0; point 2 same direction, half speed: sqrt(0.4 * 1/4);
    # point 3 reversed: sqrt(0.6 * 2^2 + 0.4 * 100/25)
    expected = [0.0, np.sqrt(0.1), np.sqrt(2.4 + 1.6)]
    np.testing.assert_allclose(eq23_pointwise(true, pred), expected, atol=TOL_EXACT)
    assert eq23(true, pred) == pytest.approx(np.mean(expected), abs=TOL_EXACT)


def test_other_metrics_hand_computed():
    true = np.array([[1.0, 0.0], [0.0, 2.0]])
    pred = np.array([[0.0, 1.0], [0.0, 2.0]])
    assert velocity_rmse(true, pred) == pytest.approx(np.sqrt(1.0), abs=TOL_EXACT)
    assert direction_error(true, pred) == pytest.approx(0.5, abs=TOL_EXACT)
    assert final_distance([[5.0, 5.0], [3.0, 4.0]], [0.0, 0.0]) == pytest.approx(5.0)
    line = np.column_stack([np.linspace(0, 1, 11), np.zeros(11)])
    assert dtw_distance(line, line) == pytest.approx(0.0, abs=TOL_EXACT)
    shifted = line + [0.0, 0.5]
    # DTW sums matched point distances: 11 points each 0.5 away
    assert dtw_distance(line, shifted) == pytest.approx(11 * 0.5, rel=1e-9)
    assert swept_error_area(line, shifted) == pytest.approx(0.5, rel=1e-6)
    with pytest.raises(InputError, match="Xd_pred with shape"):
        eq23(true, pred[:1])


def test_self_crossings_counts_loops():
    th = np.linspace(-np.pi, np.pi, 400)
    loop = np.column_stack([0.4 / (2 * np.pi) * th - 0.1 * np.sin(th), 0.1 * (1 + np.cos(th))])
    assert self_crossings(loop) == 1
    assert self_crossings(np.column_stack([th, th**2])) == 0
    assert self_crossings(np.column_stack([np.sin(2 * th + 0.6), np.sin(th + 0.3)])) == 1  # an 8
    demo = synthetic_loop(n_demos=1).demos[0]
    assert self_crossings(demo.positions) == 1


def test_a_rollout_is_read_at_the_demo_times_and_held_once_it_stopped():
    from seds_casadi.verification.measures import at_demo_times

    path = np.array([[0.0, 0.0], [1.0, 2.0]])
    out = at_demo_times(path, np.array([0.0, 1.0]), np.array([10.0, 10.5, 12.0]))
    np.testing.assert_allclose(out, [[0.0, 0.0], [0.5, 1.0], [1.0, 2.0]])
