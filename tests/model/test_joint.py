"""Joint covariances from Sigma_x, A_k and a conditional covariance."""

import numpy as np

from seds_casadi.model.gmm import GMM
from seds_casadi.model.joint import (
    is_positive_definite,
    joint_covariance,
    schur_complement,
    velocity_epsilon,
)
from tests.tolerances import TOL_EXACT


def test_joint_covariance_has_the_regression_matrix_and_the_schur_complement():
    rng = np.random.default_rng(0)
    sx = np.array([[2.0, 0.3], [0.3, 1.0]])
    A = rng.standard_normal((2, 2))
    S = np.diag([0.5, 0.1])
    cov = joint_covariance(sx, A, S)
    assert is_positive_definite(cov) and np.allclose(cov, cov.T)
    np.testing.assert_allclose(cov[2:, :2] @ np.linalg.inv(sx), A, atol=TOL_EXACT)
    np.testing.assert_allclose(schur_complement(cov, 2), S, atol=TOL_EXACT)
    assert not is_positive_definite(joint_covariance(sx, A, -S))


def test_the_velocity_field_does_not_depend_on_the_conditional_covariance():
    sx, A = np.eye(2), np.array([[-1.0, 0.5], [-0.5, -1.0]])
    X = np.random.default_rng(1).standard_normal((20, 2))
    fields = [GMM([1.0], [[0.0] * 4], [joint_covariance(sx, A, s * np.eye(2))], [0.0, 0.0]).velocity(X)
              for s in (1e-6, 1.0)]
    np.testing.assert_allclose(fields[0], fields[1], atol=TOL_EXACT)
    assert velocity_epsilon(A[None], sx[None], np.zeros((1, 2))) > 0
