"""Second-order rollouts from (x0, v0)."""

import dataclasses

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.states import positions
from seds_casadi.simulate.states import rollout_states
from tests.model.test_gmm import _scaled_model


# ------------------------------------------------------------------ rollouts, loops
def test_rollout_states_start_from_x0_v0_and_positions_are_the_first_half():
    model = dataclasses.replace(_scaled_model(), order=2)
    result = rollout_states(model, [[1.0], [-1.0]], [[0.0], [2.0]], dt=0.01, max_time=5.0)
    np.testing.assert_array_equal(result.trajectories[1][0], [-1.0, 2.0])
    assert positions(result.trajectories[0]).shape[1] == 1
    with pytest.raises(InputError, match="x0 and v0"):
        rollout_states(model, [[1.0]], [[0.0, 1.0]])
