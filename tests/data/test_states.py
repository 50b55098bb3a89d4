"""Second-order state demos [x; v] and their data [v; a]."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.demos import Demo, Demos
from seds_casadi.data.preprocess import preprocess
from seds_casadi.data.states import state_demos
from tests.tolerances import TOL_EXACT


def _quadratic_demo():
    t = np.linspace(0.0, 1.0, 21)
    pos = np.column_stack([t**2, 3 * t - t**2])  # a = (2, -2)
    return Demo.from_positions(pos, t)


# ------------------------------------------------------------------ state demos
def test_state_demos_stack_position_velocity_and_acceleration():
    demo = _quadratic_demo()
    demos = state_demos(Demos((demo,), np.array([1.0, 2.0])))
    state = demos.demos[0]
    assert demos.n_dims == 4 and demos.meta["position_dims"] == 2
    np.testing.assert_array_equal(demos.target, [1.0, 2.0, 0.0, 0.0])
    np.testing.assert_array_equal(state.positions[:, :2], demo.positions)
    np.testing.assert_array_equal(state.positions[:, 2:], demo.velocities)
    np.testing.assert_array_equal(state.velocities[:, :2], demo.velocities)
    # central differences are exact for quadratics away from the ends
    np.testing.assert_allclose(state.velocities[2:-2, 2:], np.tile([2.0, -2.0], (17, 1)), atol=1e-9)
    with pytest.raises(InputError, match="already hold"):
        state_demos(demos)


def test_preprocess_order_2_differentiates_before_subsampling_and_trims_by_speed():
    t = np.linspace(0.0, 2.0, 201)
    pos = np.column_stack([t**3, -0.5 * t**3])  # a = (6 t, -3 t)
    demos = Demos((Demo.from_positions(pos, t),), np.zeros(2))
    out = preprocess(demos, velocity="savgol", window=11, subsample=4, trim_speed=1e-3,
                     zero_final_velocity=True, motion_order=2)
    state = out.demos[0]
    assert out.n_dims == 4 and out.meta["order"] == 2
    keep = np.flatnonzero(np.linalg.norm(3 * t[::4, None]**2 * [1.0, -0.5], axis=1) >= 1e-3)
    np.testing.assert_allclose(state.times, t[::4][keep[0]:keep[-1] + 1], atol=TOL_EXACT)
    # a cubic Savitzky-Golay fit differentiates a cubic exactly, twice
    acc = state.velocities[:-1, 2:]
    np.testing.assert_allclose(acc, 6 * state.times[:-1, None] * [1.0, -0.5], atol=1e-8)
    np.testing.assert_array_equal(state.velocities[-1], 0.0)
    np.testing.assert_array_equal(state.positions[-1, 2:], 0.0)
    with pytest.raises(InputError, match="order >= 2 for accelerations"):
        preprocess(demos, velocity="savgol", window=11, order=1, motion_order=2)
    with pytest.raises(InputError, match=r"Expected motion_order as 1 \(first-order motion\)"):
        preprocess(demos, motion_order=3)
