"""The Lyapunov maths (model.lyapunov): V, Vdot, the per-component condition, its encodings, the metric."""


import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.model.lyapunov import (
    check_metric,
    condition_number,
    lyapunov_rate,
    lyapunov_value,
    normalize_metric,
    project_component,
    rate_bounds,
)
from tests.tolerances import TOL_EXACT

NON_NORMAL = np.array([[-1.0, 10.0], [0.0, -1.0]])  # Hurwitz, but A + A^T is indefinite


def random_spd(rng, d, cond=20.0):
    Q, _ = np.linalg.qr(rng.standard_normal((d, d)))
    return normalize_metric((Q * np.geomspace(1.0, cond, d)) @ Q.T)


def test_v_and_vdot_for_identity_are_the_papers():
    rng = np.random.default_rng(0)
    E, F = rng.standard_normal((50, 3)), rng.standard_normal((50, 3))
    eye = np.eye(3)
    np.testing.assert_allclose(lyapunov_value(E, eye), np.sum(E * E, axis=1), rtol=TOL_EXACT)
    np.testing.assert_allclose(lyapunov_rate(E, F, eye), 2 * np.sum(E * F, axis=1), rtol=TOL_EXACT)


def test_rate_bound_is_the_largest_ratio_of_vdot_to_v():
    rng = np.random.default_rng(1)
    A = rng.standard_normal((1, 3, 3)) - 2 * np.eye(3)
    P = random_spd(rng, 3)
    lam, _ = rate_bounds(A, P)
    E = rng.standard_normal((20_000, 3))
    ratio = lyapunov_rate(E, E @ A[0].T, P) / lyapunov_value(E, P)
    assert ratio.max() <= lam[0] + TOL_EXACT
    assert ratio.max() >= lam[0] - 0.05 * abs(lam[0])  # dense samples come close to the bound


def test_identity_rate_bound_is_lambda_max_of_the_symmetric_part():
    A = np.array([NON_NORMAL])
    # exactly: the identity's whitening is exact in floating point
    assert rate_bounds(A, np.eye(2))[0].tolist() == [np.linalg.eigvalsh(A[0] + A[0].T)[-1]]


def test_non_normal_matrix_fails_with_identity_and_passes_with_a_metric():
    A = np.array([NON_NORMAL])
    assert rate_bounds(A, np.eye(2))[0][0] > 0
    P = normalize_metric(np.diag([1.0, 100.0]))  # cond 100: V weighs the second axis
    assert condition_number(P) == pytest.approx(100.0)
    assert rate_bounds(A, P)[0][0] < 0


@pytest.mark.parametrize("d", [1, 2, 3])
def test_projection_meets_the_condition_and_is_idempotent(d):
    rng = np.random.default_rng(d)
    P = random_spd(rng, d) if d > 1 else np.eye(1)
    A = rng.standard_normal((d, d)) + 2 * np.eye(d)  # unstable on purpose
    Ap = project_component(A, P, 0.3)
    assert rate_bounds(Ap[None], P)[0][0] <= -0.3 + TOL_EXACT
    np.testing.assert_allclose(project_component(Ap, P, 0.3), Ap, atol=TOL_EXACT)
    stable = project_component(-np.eye(d), P, 0.3)
    np.testing.assert_allclose(stable, -np.eye(d), atol=TOL_EXACT)  # already feasible: unchanged


@pytest.mark.parametrize("bad, match", [
    ([[1.0, 0.5], [0.0, 1.0]], "symmetric"),
    ([[1.0, 0.0], [0.0, -1.0]], "positive definite"),
    ([[1.0, np.nan], [np.nan, 1.0]], "finite"),
    ([[1.0, 0.0, 0.0]], "shape"),
    ("identity", "numeric"),
])
def test_check_metric_refuses_bad_matrices(bad, match):
    with pytest.raises(InputError, match=match):
        check_metric(bad, 2)
