"""The one symbolic GMR velocity field."""

import casadi as ca
import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.nlp.gmr import gmr_expression
from tests.model.test_gmm import random_model
from tests.tolerances import TOL_EXACT


def test_origin_shifts_the_frame_of_the_offsets():
    rng = np.random.default_rng(4)
    model = random_model(rng, K=2, d=2)
    A, b, Linv, mu, log_c = model._gmr_terms
    x, o = ca.SX.sym("x", 2), rng.standard_normal(2)
    plain = gmr_expression(x, list(log_c), list(mu), list(Linv), list(A), list(b))
    shifted = gmr_expression(x, list(log_c), list(mu), list(Linv), list(A),
                             [b[k] + A[k] @ o for k in range(2)], origin=o)
    g = ca.Function("g", [x], [plain - shifted])
    assert np.abs(np.asarray(g(rng.standard_normal(2)))).max() <= TOL_EXACT


def test_expression_rejects_mismatched_component_lists():
    x = ca.SX.sym("x", 2)
    with pytest.raises(InputError, match="Expected K >= 1 entries"):
        gmr_expression(x, [0.0], [np.zeros(2)], [np.eye(2)], [np.eye(2), np.eye(2)], [np.zeros(2)])


def test_expression_is_the_models_velocity():
    import casadi as ca

    from seds_casadi.model.zoo import random_certified

    model = random_certified(3, 2, seed=4, attractor=[1.0, -1.0])
    A, b, Linv, mu, log_c = model._gmr_terms
    x = ca.SX.sym("x", 2)
    f = ca.Function("f", [x], [gmr_expression(x, list(log_c), [ca.DM(m) for m in mu],
                                              [ca.DM(L) for L in Linv], [ca.DM(a) for a in A],
                                              [ca.DM(v) for v in b])])
    X = np.random.default_rng(0).standard_normal((5, 2)) * 3
    np.testing.assert_allclose(np.hstack([np.asarray(f(p)) for p in X]).T, model.velocity(X),
                               rtol=1e-12, atol=1e-12)
