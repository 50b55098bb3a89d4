"""The NLP built once per structure: its constraints."""

import numpy as np

from seds_casadi.nlp.parametrize import blocks_from_theta
from seds_casadi.nlp.problem import build_problem
from seds_casadi.nlp.scaling import Scaling
from tests.nlp.test_objectives import _data
from tests.nlp.test_parametrize import random_theta
from tests.tolerances import TOL_EXACT


def test_minor_constraints_match_numpy():
    rng = np.random.default_rng(2)
    X, Xd, attractor = _data(rng, 20, 3)
    pb = build_problem(2, 3, 20, objective="mse", margin=0.2, encoding="minors")
    sc = Scaling.from_data(X, Xd, attractor)
    theta = random_theta(pb.layout, rng)
    g = np.asarray(pb.eval_fg(theta, pb.parameters(X, Xd, sc, np.eye(pb.layout.n_dims)))[1]).ravel()
    eye = np.eye(pb.layout.n_dims)
    A = blocks_from_theta(theta, pb.layout, pb.cov_floor, 0.2 * sc.rate, pb.delta, eye)[3]
    expected = []
    for k in range(2):
        M = -(A[k] + A[k].T) - 0.2 * sc.rate * np.eye(3)
        expected += [np.linalg.det(M[:j, :j]) for j in (1, 2, 3)]
    assert np.allclose(g, expected, rtol=TOL_EXACT, atol=TOL_EXACT)
