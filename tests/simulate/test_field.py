"""A model or a callable as a velocity field."""

import numpy as np

from seds_casadi.model.zoo import random_certified
from seds_casadi.simulate.field import GMRField, numerical_jacobian


def test_gmr_field_jacobian_matches_finite_differences():
    model = random_certified(4, 3, seed=3)
    X = np.random.default_rng(0).normal(scale=5.0, size=(50, 3))
    field = GMRField(model)
    num = numerical_jacobian(field, X[:5], 5.0)
    np.testing.assert_allclose(field.jacobian(X[:5]), num, rtol=1e-4, atol=1e-5)


def test_far_from_data_stays_finite():
    field = GMRField(random_certified(3, 2, seed=1))
    V = field(np.array([[1e6, -1e6], [-3e7, 2e5]]))
    assert np.all(np.isfinite(V))
