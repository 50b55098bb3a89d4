"""One data set's scaling: one scalar for positions, one for velocities."""

import numpy as np

from seds_casadi.model.gmm import GMM
from seds_casadi.model.lyapunov import (
    lyapunov_value,
)
from seds_casadi.nlp.scaling import Scaling
from tests.model.test_lyapunov import random_spd
from tests.tolerances import TOL_EXACT


def test_metric_is_unchanged_by_scaling_round_trip():
    rng = np.random.default_rng(6)
    P = random_spd(rng, 2)
    model = GMM([1.0], [[1.0, 2.0, -1.0, -2.0]], [np.diag([1.0, 1.0, 2.0, 2.0])], [0.5, 0.5],
                metric=P)
    X, Xd = rng.standard_normal((40, 2)) * 30, rng.standard_normal((40, 2)) * 5
    sc = Scaling.from_data(X, Xd, model.attractor)
    back = sc.model_to_user(sc.model_to_scaled(model))
    np.testing.assert_allclose(back.metric, P, atol=TOL_EXACT)
    # V in scaled units is V in user units / pos^2: the same P certifies both
    E = X - model.attractor
    np.testing.assert_allclose(lyapunov_value(E / sc.pos, P), lyapunov_value(E, P) / sc.pos**2,
                               rtol=TOL_EXACT)


def test_scalar_scaling_preserves_the_certificate():
    rng = np.random.default_rng(3)
    d = 2
    X = rng.standard_normal((50, d)) * 40 + 5
    Xd = rng.standard_normal((50, d)) * 7
    attractor = np.array([1.0, -2.0])
    sc = Scaling.from_data(X, Xd, attractor)
    A = np.array([[-2.0, 3.0], [-1.0, -1.0]])
    sx = np.array([[4.0, 1.0], [1.0, 3.0]])
    sdd = A @ sx @ A.T + np.eye(d)
    cov = np.block([[sx, sx @ A.T], [A @ sx, sdd]])
    mu = np.array([3.0, 4.0])
    model = GMM([1.0], [np.concatenate([mu, A @ (mu - attractor)])], [cov], attractor)
    scaled = sc.model_to_scaled(model)
    A_s = scaled.linear_systems()[0][0]
    lam_user = np.linalg.eigvalsh(A + A.T)
    lam_scaled = np.linalg.eigvalsh(A_s + A_s.T)
    assert np.allclose(lam_scaled, sc.rate * lam_user, rtol=TOL_EXACT)
    back = sc.model_to_user(scaled)
    assert np.allclose(back.means, model.means, rtol=TOL_EXACT)
    assert np.allclose(back.covariances, model.covariances, rtol=TOL_EXACT)
