"""Small dense linear algebra written once for numpy and CasADi."""

import casadi as ca
import numpy as np

from seds_casadi.model.linalg import (
    cholesky,
    leading_minors,
    lower_from_vec,
    lower_inverse,
    np_zeros,
    ntri,
    skew_from_vec,
)
from tests.tolerances import TOL_EXACT


def test_minors_cholesky_and_inverse_equal_numpy():
    rng = np.random.default_rng(3)
    M = rng.standard_normal((4, 4))
    S = M @ M.T + 4 * np.eye(4)
    minors = leading_minors(S, 4)
    np.testing.assert_allclose(minors, [np.linalg.det(S[:j, :j]) for j in range(1, 5)], rtol=TOL_EXACT)
    L = cholesky(S, 4, np_zeros, np.sqrt)
    np.testing.assert_allclose(L, np.linalg.cholesky(S), atol=TOL_EXACT)
    np.testing.assert_allclose(lower_inverse(L, 4, np_zeros), np.linalg.inv(L), atol=TOL_EXACT)


def test_triangles_from_vectors_for_numpy_and_casadi():
    v = np.arange(1.0, ntri(3) + 1)
    L = lower_from_vec(v, 3, np_zeros)
    assert np.allclose(np.triu(L, 1), 0) and L[2, 1] == 5.0
    W = skew_from_vec(np.array([1.0, 2.0, 3.0]), 3, np_zeros)
    np.testing.assert_allclose(W, -W.T)
    v_sym = ca.SX.sym("v", ntri(3))
    f = ca.Function("f", [v_sym], [lower_from_vec(v_sym, 3, ca.SX.zeros)])
    np.testing.assert_allclose(np.asarray(f(v)), L)
