"""Models with known answers."""

import numpy as np

from seds_casadi.model.lyapunov import rate_bounds
from seds_casadi.model.zoo import counterexample, random_certified


def test_counterexample_has_hurwitz_components_and_a_saddle_mixture():
    model = counterexample()
    A, b = model.linear_systems()
    assert np.all(np.linalg.eigvals(A).real < 0)
    X = np.random.default_rng(0).standard_normal((10, 2))
    np.testing.assert_allclose(model.velocity(X), X @ np.array([[-1.0, -4.5], [-4.5, -1.0]]).T,
                               atol=1e-10)


def test_random_certified_meets_theorem_1():
    model = random_certified(4, 3, rate=(0.5, 3.0), seed=2)
    A, b = model.linear_systems()
    assert np.all(rate_bounds(A, model.metric)[0] <= -0.5 * (1 - 1e-9))
    np.testing.assert_allclose(b, -np.einsum("kij,j->ki", A, model.attractor), atol=1e-10)
