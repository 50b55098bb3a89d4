"""Speed and stiffness over the data box."""

import numpy as np
import pytest

from seds_casadi.data.synthetic import synthetic_linear
from seds_casadi.verification.stiffness import euler_step_limit, speed_and_stiffness, stiffness_flags


def test_euler_step_limit():
    assert euler_step_limit(200.0) == pytest.approx(0.01)
    assert euler_step_limit(0.0) == float("inf")


def test_a_linear_field_has_its_own_spectral_radius_everywhere():
    A = np.array([[-50.0, 0.0], [0.0, -2.0]])
    demos = synthetic_linear(A, [0.0, 0.0], [[1.0, 1.0], [-1.0, 0.5]], dt=0.01, n_steps=100)
    X = demos.X
    out = speed_and_stiffness(lambda Z: Z @ A.T, X.min(0), X.max(0), demos, 1.5)
    assert out["spectral_radius"] == pytest.approx(50.0, rel=1e-6)
    assert out["euler_step_max"] == pytest.approx(0.04, rel=1e-6)
    assert out["control_period"] == pytest.approx(0.01) and out["flags"] == []
    # a controller at 20 Hz cannot integrate it
    slow = speed_and_stiffness(lambda Z: Z @ A.T, X.min(0), X.max(0), demos, 1.5, control_period=0.05)
    assert len(slow["flags"]) == 1 and "unstable" in slow["flags"][0]


def test_flags_are_pure_and_name_the_ratio():
    stats = {"peak_ratio": 10.0, "peak_speed": 500.0, "demo_peak_speed": 50.0, "speed_factor": 3.0,
             "control_period": None, "euler_step_max": 1.0}
    flags = stiffness_flags(stats)
    assert len(flags) == 1 and "10x the demos' peak speed" in flags[0]
    assert stiffness_flags({**stats, "peak_ratio": 2.0}) == []
