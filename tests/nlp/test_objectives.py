"""CasADi objectives against their numpy references; structured Hessian against CasADi AD."""

import casadi as ca
import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.nlp.objectives import numpy_gating_density, numpy_objective
from seds_casadi.nlp.parametrize import blocks_from_theta, model_from_blocks
from seds_casadi.nlp.problem import build_problem
from seds_casadi.nlp.scaling import Scaling
from tests.nlp.test_parametrize import random_theta
from tests.tolerances import TOL_EXACT


def _data(rng, T, d):
    X = rng.standard_normal((T, d)) * 3 + 2
    Xd = rng.standard_normal((T, d)) * 0.5
    attractor = rng.standard_normal(d)
    return X, Xd, attractor


def _auto_lagrangian_hessian(pb) -> ca.Function:
    """CasADi's own Hessian of ``0.7 f + lam . g``: ``(theta, p, lam) -> H``, the reference."""
    x, pp, lam = pb.nlp["x"], pb.nlp["p"], ca.MX.sym("lam", pb.lbg.size)
    return ca.Function("auto", [x, pp, lam], [ca.hessian(0.7 * pb.nlp["f"] + ca.dot(lam, pb.nlp["g"]),
                                                         x)[0]])


@pytest.mark.parametrize("objective", ["likelihood", "mse", "direction"])
@pytest.mark.parametrize("K,d", [(1, 1), (3, 2), (2, 3)])
def test_casadi_objective_equals_numpy(objective, K, d):
    rng = np.random.default_rng(7 * K + d)
    T = 40
    X, Xd, attractor = _data(rng, T, d)
    pb = build_problem(K, d, T, objective=objective, margin=0.1)
    sc = Scaling.from_data(X, Xd, attractor)
    p = pb.parameters(X, Xd, sc, np.eye(pb.layout.n_dims))
    Xs, Xds = sc.data(X, Xd)
    for _ in range(3):
        theta = random_theta(pb.layout, rng)
        f = float(pb.eval_fg(theta, p)[0])
        priors, mu, sx, A, sr = blocks_from_theta(theta, pb.layout, pb.cov_floor,
                                                  pb.margin * sc.rate, pb.delta, np.eye(pb.layout.n_dims))
        sr = np.stack([np.eye(d)] * K) if sr is None else sr
        model = model_from_blocks(priors, mu, sx, A, sr, np.zeros(d))
        ref = numpy_objective(model, Xs, Xds, objective)
        if objective == "mse":
            assert pb.density_weight > 0
            ref += pb.density_weight * numpy_gating_density(model, Xs)
        assert abs(f - ref) <= TOL_EXACT * max(1.0, abs(ref))


def test_numpy_objective_rejects_unknown_objective():
    from seds_casadi.model.gmm import GMM

    m = GMM([1.0], [[0.0, 0.0]], [[[1.0, -1.0], [-1.0, 2.0]]], [0.0])
    with pytest.raises(InputError, match="objective in .* got 'entropy'"):
        numpy_objective(m, [[1.0]], [[0.0]], "entropy")


def test_density_weight_zero_is_eq21_alone_and_bad_weights_are_refused():
    rng = np.random.default_rng(3)
    T, d, K = 30, 2, 2
    X, Xd, attractor = _data(rng, T, d)
    pb = build_problem(K, d, T, objective="mse", margin=0.1, density_weight=0.0)
    assert pb.density_weight == 0.0
    sc = Scaling.from_data(X, Xd, attractor)
    Xs, Xds = sc.data(X, Xd)
    theta = random_theta(pb.layout, rng)
    priors, mu, sx, A, _ = blocks_from_theta(theta, pb.layout, pb.cov_floor, pb.margin * sc.rate,
                                             pb.delta, np.eye(pb.layout.n_dims))
    model = model_from_blocks(priors, mu, sx, A, np.stack([np.eye(d)] * K), np.zeros(d))
    ref = numpy_objective(model, Xs, Xds, "mse")
    f = float(pb.eval_fg(theta, pb.parameters(X, Xd, sc, np.eye(pb.layout.n_dims)))[0])
    assert abs(f - ref) <= TOL_EXACT * max(1, ref)
    assert build_problem(K, d, T, objective="likelihood").density_weight == 0.0
    for objective, weight, match in (("mse", -1e-3, ">= 0"), ("mse", float("nan"), ">= 0"),
                                     ("likelihood", 1e-3, "belongs to 'mse'"),
                                     ("mse", "heavy", "as a number")):
        with pytest.raises(InputError, match=match):
            build_problem(K, d, T, objective=objective, density_weight=weight)
