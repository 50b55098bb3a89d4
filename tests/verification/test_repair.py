"""Repair: projection onto Theorem 1 with a margin, bounded change, certificate after."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.synthetic import synthetic_nonlinear
from seds_casadi.model.gmm import GMM
from seds_casadi.model.joint import joint_covariance, schur_complement
from seds_casadi.model.lyapunov import rate_bounds
from seds_casadi.model.zoo import random_certified
from seds_casadi.verification.certificate import is_certified
from seds_casadi.verification.repair import repair
from tests.io.test_functions import em_model
from tests.tolerances import TOL_EXACT, TOL_SOLVER

TARGET = np.array([1.0, -0.5])


def violate(model, excess, components=(0,), metric=None):
    """``model`` with ``lambda_max(A_k + A_k^T) = +excess`` for ``components``, (a) kept."""
    d, target = model.n_dims, model.attractor
    A, _ = model.linear_systems()
    means, covs = model.means.copy(), model.covariances.copy()
    for k in components:
        w, V = np.linalg.eigh(A[k] + A[k].T)
        A[k] = A[k] + 0.5 * (excess - w[-1]) * np.outer(V[:, -1], V[:, -1])
        covs[k] = joint_covariance(covs[k][:d, :d], A[k], np.eye(d))
        means[k, d:] = A[k] @ (means[k, :d] - target)
    return GMM(model.priors, means, covs, target, meta={"verification": "stale"}, metric=metric)


def violating(excess=1e-8, components=(0,), metric=None, seed=0):
    """A random certified model (attractor ``TARGET``) made to violate (b) by ``excess``."""
    return violate(random_certified(3, 2, seed=seed, attractor=TARGET), excess, components, metric)


def demos_near(model):
    starts = TARGET + 4.0 * np.array([[1.0, 0.5], [-1.0, 1.0], [0.5, -1.0]])
    return synthetic_nonlinear(starts, target=model.attractor, n_steps=150)


def test_violation_of_1e8_is_repaired_with_margin_0_and_the_field_barely_moves():
    model = violating(1e-8)
    demos = demos_near(model)
    assert not is_certified(model, 0.0, demos)
    result = repair(model, 0.0, demos=demos)
    assert result.within_bound and result.certified
    assert is_certified(result.model, 0.0, demos)
    assert [c["projected"] for c in result.components] == [True, False, False]
    assert result.data["velocity_change_rel"] < TOL_SOLVER
    before, after = model.velocity(demos.X), result.model.velocity(demos.X)
    assert np.linalg.norm(after - before) < TOL_SOLVER * np.linalg.norm(before)
    assert "verification" not in result.model.meta and result.model.meta["repair"]["projected"] == [0]


def test_repair_keeps_schur_complements_and_resets_offsets():
    model = violating(0.3, components=(0, 2))
    result = repair(model, 0.1)
    A, b = result.model.linear_systems()
    np.testing.assert_allclose(b, -A @ TARGET, atol=TOL_EXACT * np.abs(A @ TARGET).max())
    for k in (0, 2):
        np.testing.assert_allclose(schur_complement(result.model.covariances[k], 2),
                                   schur_complement(model.covariances[k], 2), atol=1e-9)
    np.testing.assert_array_equal(result.model.covariances[1], model.covariances[1])
    assert max(c["rate_after"] for c in result.components) <= -0.1


def test_margin_moves_every_component_to_the_margin():
    model = random_certified(4, 3, seed=3)
    margin = 5.0
    result = repair(model, margin, max_change=10.0)
    lam, _ = rate_bounds(result.model.linear_systems()[0], result.model.metric)
    assert np.all(lam <= -margin) and result.certified
    assert is_certified(result.model, margin)
    already = rate_bounds(model.linear_systems()[0], model.metric)[0] <= -margin * (1 + 1e-6)
    assert [not c["projected"] for c in result.components] == already.tolist()


def test_learned_metric_projects_in_the_p_norm():
    P = np.array([[3.0, 0.4], [0.4, 0.6]])
    model = violating(0.2, components=(1,), metric=P)
    result = repair(model, 0.05)
    lam, _ = rate_bounds(result.model.linear_systems()[0], P)
    assert np.all(lam <= -0.05)
    R = np.linalg.cholesky(P)
    dA = result.model.linear_systems()[0][1] - model.linear_systems()[0][1]
    expected = np.linalg.norm(R.T @ dA @ np.linalg.inv(R.T))
    assert abs(result.components[1]["a_change"] - expected) <= 1e-9 * expected
    assert not result.model.metric_is_identity


def test_em_model_cannot_be_repaired_within_the_default_bound():
    result = repair(em_model())
    assert not result.within_bound
    assert result.largest_change > result.max_change
    assert "NOT within the bound" in result.summary()


def test_bad_arguments_are_refused():
    with pytest.raises(InputError, match="Expected margin as a finite number >= 0"):
        repair(random_certified(1, 2), -1.0)
    with pytest.raises(InputError, match="Expected demos with 3 dimensions"):
        repair(random_certified(1, 3), 0.0, demos=demos_near(random_certified(1, 2)))


def test_repair_keeps_the_motion_order():
    import dataclasses

    model = dataclasses.replace(random_certified(2, 4, seed=3), order=2)
    assert repair(model, margin=0.1).model.order == 2
