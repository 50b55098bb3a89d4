"""Finding a Lyapunov metric: from the data, and by search for a given model; the CLI search."""


import numpy as np
import pytest

from seds_casadi.data.synthetic import synthetic_linear
from seds_casadi.fit.metric import metric_from_data
from seds_casadi.model.gmm import GMM
from seds_casadi.model.lyapunov import METRIC_COND_BOUND, condition_number, fraction_away
from seds_casadi.verification.verify import verify

NON_NORMAL = np.array([[-1.0, 10.0], [0.0, -1.0]])


def linear_model(A, target=(0.0, 0.0)) -> GMM:
    """One component with ``f(xi) = A (xi - target)``: ``Sigma_xd,x = A Sigma_x``."""
    A = np.asarray(A, float)
    d = A.shape[0]
    sx = np.eye(d)
    cov = np.block([[sx, (A @ sx).T], [A @ sx, A @ sx @ A.T + np.eye(d)]])
    t = np.asarray(target, float)
    return GMM([1.0], [np.concatenate([np.zeros(d) + t, A @ (np.zeros(d))])], [cov], t)


def test_linear_model_helper_is_the_linear_field():
    m = linear_model(NON_NORMAL)
    X = np.random.default_rng(0).standard_normal((5, 2))
    np.testing.assert_allclose(m.velocity(X), X @ NON_NORMAL.T, atol=1e-12)


def test_non_normal_field_refused_with_identity_certified_with_a_metric_that_proves_it():
    model = linear_model(NON_NORMAL)
    assert not verify(model, n_vdot_samples=2_000, rollouts=False).certified
    P = np.diag([1.0, 100.0])
    rep = verify(GMM(model.priors, model.means, model.covariances, model.attractor, metric=P),
                 n_vdot_samples=2_000, rollouts=False)
    assert rep.certified, rep.statement
    assert "learned Lyapunov metric" in rep.statement
    assert rep.vdot["box"]["n_positive"] == 0


def test_metric_from_data_follows_a_non_normal_motion():
    starts = np.array([[0.5, 1.0], [-1.0, 0.8], [1.0, -0.6]])
    demos = synthetic_linear(NON_NORMAL, np.zeros(2), starts, dt=0.01, n_steps=400)
    E = demos.X - demos.target
    away_identity = fraction_away(E, demos.Xd, np.eye(2))
    P = metric_from_data(demos.X, demos.Xd, demos.target)
    assert away_identity > 0.2
    assert fraction_away(E, demos.Xd, P) < 0.02
    assert np.trace(P) == pytest.approx(2.0)
    assert condition_number(P) <= METRIC_COND_BOUND * (1 + 1e-9)


def test_plan_metric_refuses_misspelt_modes():
    from seds_casadi.core.exceptions import InputError
    from seds_casadi.fit.metric import plan_metric

    X = np.random.default_rng(0).standard_normal((20, 2))
    with pytest.raises(InputError, match="Expected lyapunov as one of 'identity', 'learned'"):
        plan_metric("learnt", "joint", X, -X, np.zeros(2))
    with pytest.raises(InputError, match="Expected lyapunov_solve as one of 'joint', 'two-stage'"):
        plan_metric("learned", "jiont", X, -X, np.zeros(2))
