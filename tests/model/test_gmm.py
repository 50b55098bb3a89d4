
import numpy as np
import pytest
from scipy.stats import multivariate_normal

from seds_casadi.core.exceptions import InputError
from seds_casadi.model.gmm import GMM, parameter_count
from tests.tolerances import TOL_EXACT


def random_model(rng, K=3, d=2, stable=False, attractor=None):
    """A random valid GMM; with ``stable`` it meets Theorem 1 (A_k + A_k^T < 0, b_k = -A_k xi*)."""
    D = 2 * d
    priors = rng.uniform(0.2, 1.0, K)
    priors /= priors.sum()
    attractor = np.zeros(d) if attractor is None else np.asarray(attractor, float)
    cov = np.empty((K, D, D))
    means = rng.normal(size=(K, D)) * 3
    for k in range(K):
        sx = rng.normal(size=(d, d))
        sx = sx @ sx.T + d * np.eye(d)
        if stable:
            M = rng.normal(size=(d, d))
            A = -(M @ M.T + 0.5 * np.eye(d)) + 0.7 * (rng.normal(size=(d, d)) - rng.normal(size=(d, d)))
            A = 0.5 * (A - A.T) + 0.5 * (A + A.T)
        else:
            A = rng.normal(size=(d, d))
        sdx = A @ sx
        sd = A @ sx @ A.T + np.eye(d)
        cov[k] = np.block([[sx, sdx.T], [sdx, sd]])
        if stable:
            means[k, d:] = A @ (means[k, :d] - attractor)
    return GMM(priors, means, cov, attractor)


def test_k1_gmr_is_the_hand_computed_linear_regression():
    rng = np.random.default_rng(1)
    m = random_model(rng, K=1, d=3)
    S, mu = m.covariances[0], m.means[0]
    A_hand = S[3:, :3] @ np.linalg.inv(S[:3, :3])
    X = rng.normal(size=(20, 3))
    expected = (X - mu[:3]) @ A_hand.T + mu[3:]
    np.testing.assert_allclose(m.velocity(X), expected, rtol=TOL_EXACT, atol=TOL_EXACT)


def test_log_likelihood_equals_scipy():
    rng = np.random.default_rng(2)
    m = random_model(rng, K=4, d=2)
    X, Xd = rng.normal(size=(50, 2)), rng.normal(size=(50, 2))
    Z = np.hstack([X, Xd])
    dens = sum(p * multivariate_normal(mu, S).pdf(Z)
               for p, mu, S in zip(m.priors, m.means, m.covariances, strict=True))
    np.testing.assert_allclose(m.log_likelihood(X, Xd), np.log(dens), rtol=TOL_EXACT)


def test_responsibilities_sum_to_one_and_match_direct_formula():
    rng = np.random.default_rng(3)
    m = random_model(rng, K=3, d=2)
    X = rng.normal(size=(10, 2))
    w = np.column_stack([p * multivariate_normal(mu[:2], S[:2, :2]).pdf(X)
                         for p, mu, S in zip(m.priors, m.means, m.covariances, strict=True)])
    np.testing.assert_allclose(m.responsibilities(X), w / w.sum(1, keepdims=True), rtol=1e-9)


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(4)
    m = random_model(rng, K=4, d=3)
    X = rng.normal(size=(6, 3)) * 2
    J = m.jacobian(X)
    h = 1e-6
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        fd = (m.velocity(X + e) - m.velocity(X - e)) / (2 * h)
        # central differences: truncation O(h^2) plus rounding O(eps / h) ~ 1e-7 relative
        np.testing.assert_allclose(J[:, :, j], fd, rtol=1e-6, atol=1e-6)


def test_stable_model_is_finite_and_points_to_target_far_away():
    rng = np.random.default_rng(5)
    target = np.array([1.0, -2.0])
    m = random_model(rng, K=4, d=2, stable=True, attractor=target)
    directions = rng.normal(size=(200, 2))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    for scale in (1e2, 1e4, 1e6):
        X = target + scale * directions
        F = m.velocity(X)
        assert np.all(np.isfinite(F))
        assert np.all(np.sum((X - target) * F, axis=1) < 0)
        assert np.all(np.isfinite(m.jacobian(X)))


def test_velocity_at_attractor_is_zero_for_stable_model():
    rng = np.random.default_rng(6)
    target = np.array([0.5, 0.5])
    m = random_model(rng, K=3, d=2, stable=True, attractor=target)
    np.testing.assert_allclose(m.velocity(target[None]), 0.0, atol=TOL_EXACT)


def test_parameter_counts():
    assert parameter_count(5, 2, "likelihood") == 65  # the paper's Table I figure
    assert parameter_count(1, 3, "likelihood") == 1 + 2 * 3 * 4
    assert parameter_count(2, 3, "mse") == 2 * (1 + 18)


def test_velocity_rejects_wrong_dimension():
    m = GMM(**{k: v for k, v in _valid_dict().items() if k not in ("format", "dim")})
    with pytest.raises(InputError, match=r"Expected X with shape \(n_samples, 1\), got \(3, 2\)"):
        m.velocity(np.zeros((3, 2)))


def _valid_dict():
    return {
        "format": "seds-casadi/model@1", "dim": 1, "attractor": [0.0], "priors": [1.0],
        "means": [[0.0, 0.0]], "covariances": [[[1.0, -1.0], [-1.0, 2.0]]], "meta": {},
    }


def _scaled_model():
    """K = 1, P = I certified in scaled units: A = [[-0.2, 1], [-1, -0.3]] on a 2-D state."""
    A = np.array([[-0.2, 1.0], [-1.0, -0.3]])
    Sx = np.array([[1.0, 0.2], [0.2, 0.5]])
    cov = np.block([[Sx, Sx @ A.T], [A @ Sx, A @ Sx @ A.T + 0.1 * np.eye(2)]])
    return GMM([1.0], [[0.3, -0.1, *(A @ [0.3, -0.1])]], [cov], [0.0, 0.0])
