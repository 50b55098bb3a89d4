"""A rollout batch's outcome."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.simulate.plan import RolloutResult


def test_end_points_stalled_and_final_targets():
    paths = [np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([[2.0, 2.0], [1.0, 1.0]])]
    result = RolloutResult(paths, [np.array([0.0, 1.0])] * 2, np.array([True, False]),
                           np.array([False, False]), np.array([0.0, 1.4]), 0.1, 0.5, 1.0, 100.0,
                           "euler")
    np.testing.assert_array_equal(result.end_points, [[0.0, 0.0], [1.0, 1.0]])
    assert result.stalled.tolist() == [False, True]
    with pytest.raises(InputError, match="no target path"):
        _ = result.final_targets
    result.targets = [np.zeros((2, 2)), np.ones((2, 2))]
    np.testing.assert_array_equal(result.final_targets, [[0.0, 0.0], [1.0, 1.0]])
