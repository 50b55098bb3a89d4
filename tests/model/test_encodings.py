"""The stability condition encoded for the solver (minors, Cholesky) and the decision-variable form of P."""

import casadi as ca
import numpy as np
import pytest

from seds_casadi.model.encodings import a_matrix, a_to_vec, metric_from_vec, metric_to_vec, minors_constraints
from seds_casadi.model.linalg import np_zeros
from seds_casadi.model.lyapunov import (
    METRIC_COND_BOUND,
    clip_metric,
    condition_matrices,
    condition_number,
    metric_floor,
    project_component,
    rate_bounds,
    start_headroom,
)
from tests.model.test_lyapunov import random_spd
from tests.tolerances import TOL_EXACT


@pytest.mark.parametrize("d", [2, 3])
def test_cholesky_encoding_with_metric_carries_the_margin(d):
    rng = np.random.default_rng(10 + d)
    P = random_spd(rng, d)
    margin, delta = 0.2, 1e-3
    v = rng.standard_normal(d * d)
    A = a_matrix(v, d, "cholesky", margin, delta, np_zeros, P)
    n = d * (d + 1) // 2
    from seds_casadi.model.linalg import lower_from_vec

    L = lower_from_vec(v[:n], d, np_zeros)
    expected = -2 * L @ L.T - margin * P - delta * np.eye(d)
    np.testing.assert_allclose(condition_matrices(A[None], P)[0], expected, atol=1e-9)
    assert rate_bounds(A[None], P)[0][0] < -margin
    back, clipped = a_to_vec(A, "cholesky", margin, delta, P)
    assert not clipped
    np.testing.assert_allclose(a_matrix(back, d, "cholesky", margin, delta, np_zeros, P), A, atol=1e-9)


def test_cholesky_encoding_without_metric_is_the_papers_form():
    v = np.array([0.5, -0.2, 0.7, 0.3])
    A = a_matrix(v, 2, "cholesky", 0.1, 1e-8, np_zeros, None)
    L = np.array([[0.5, 0.0], [-0.2, 0.7]])
    S = np.array([[0.0, 0.0], [0.3, 0.0]])
    np.testing.assert_allclose(A, -(L @ L.T + 0.5 * (0.1 + 1e-8) * np.eye(2)) + S - S.T, atol=TOL_EXACT)


def test_symbolic_encodings_equal_numpy():
    rng = np.random.default_rng(5)
    d = 3
    P = random_spd(rng, d)
    v = rng.standard_normal(d * d)
    vs, Ps = ca.SX.sym("v", d * d), ca.SX.sym("P", d, d)
    for enc in ("minors", "cholesky"):
        A_sx = a_matrix(vs, d, enc, 0.1, 1e-8, ca.SX.zeros, Ps)
        cons = ca.vertcat(*minors_constraints(A_sx, Ps, 0.1, d))
        fun = ca.Function("f", [vs, Ps], [A_sx, cons])
        A_num, c_num = (np.asarray(x) for x in fun(v, P))
        A_np = a_matrix(v, d, enc, 0.1, 1e-8, np_zeros, P)
        np.testing.assert_allclose(A_num, A_np, atol=1e-10)
        M = -(P @ A_np + A_np.T @ P) - 0.1 * P
        np.testing.assert_allclose(c_num.ravel(), [np.linalg.det(M[:j, :j]) for j in (1, 2, 3)],
                                   rtol=1e-9, atol=1e-10)


def test_metric_parametrization_round_trip_and_condition_bound():
    rng = np.random.default_rng(3)
    d = 3
    P = random_spd(rng, d, cond=50.0)
    v = metric_to_vec(P)
    np.testing.assert_allclose(metric_from_vec(v, d, np_zeros), P, atol=1e-9)
    assert np.sum(v**2) == pytest.approx(d * (1 - metric_floor(d)))
    # any factor with that trace gives trace d and a condition number within the bound
    w = rng.standard_normal(v.size)
    w *= np.sqrt(d * (1 - metric_floor(d)) / np.sum(w**2))
    Pw = metric_from_vec(w, d, np_zeros)
    assert np.trace(Pw) == pytest.approx(d)
    assert condition_number(Pw) <= METRIC_COND_BOUND * (1 + 1e-9)
    assert condition_number(clip_metric(np.diag([1.0, 1e-8, 1.0]))) <= METRIC_COND_BOUND * (1 + 1e-9)


def test_start_headroom_keeps_every_minor_above_twice_delta():
    rng = np.random.default_rng(4)
    d, delta, margin = 3, 1e-8, 1e-3
    P = random_spd(rng, d, cond=100.0)
    h = start_headroom(delta, P)
    for _ in range(20):
        A = project_component(rng.standard_normal((d, d)), P, margin + h)
        minors = minors_constraints(A, P, margin, d)
        assert min(minors) >= 2 * delta * (1 - 1e-9)
