"""Synthetic demos with known answers."""

import numpy as np

from seds_casadi.data.synthetic import curl_field, synthetic_linear, synthetic_nonlinear
from tests.tolerances import TOL_EXACT


def test_synthetic_demos_follow_their_systems():
    A = np.array([[-1.0, 2.0], [-2.0, -1.0]])
    lin = synthetic_linear(A, [0.5, 0.0], [[2.0, 1.0]], dt=0.01, n_steps=300)
    d = lin.demos[0]
    np.testing.assert_allclose(d.velocities, (d.positions - [0.5, 0.0]) @ A.T, atol=TOL_EXACT)
    assert np.linalg.norm(d.positions[-1] - [0.5, 0.0]) < 0.1
    non = synthetic_nonlinear([[2.0, 0.0], [0.0, -2.0]], n_steps=800)
    for demo in non.demos:
        e = demo.positions
        assert np.all(np.sum(e * curl_field(e, np.zeros(2)), axis=1) <= 0)
        assert np.linalg.norm(e[-1]) < 0.01
