"""Structured gradients and exact Hessians of the Lagrangian against CasADi's AD."""

import casadi as ca
import numpy as np
import pytest

from seds_casadi.nlp.objectives import numpy_gating_density
from seds_casadi.nlp.problem import build_problem
from seds_casadi.nlp.scaling import Scaling
from tests.nlp.test_objectives import _auto_lagrangian_hessian, _data
from tests.nlp.test_parametrize import random_theta
from tests.tolerances import TOL_EXACT


@pytest.mark.parametrize("K,d,objective,encoding,metric", [
    (1, 2, "likelihood", "minors", "identity"), (3, 2, "likelihood", "minors", "identity"),
    (2, 1, "likelihood", "minors", "identity"),
    (2, 2, "likelihood", "minors", "fixed"), (2, 2, "likelihood", "cholesky", "fixed"),
    (2, 2, "likelihood", "minors", "joint"), (2, 3, "likelihood", "cholesky", "joint"),
    (2, 2, "mse", "minors", "identity"), (2, 2, "mse", "cholesky", "fixed"),
    (2, 2, "mse", "minors", "joint"), (2, 2, "mse", "cholesky", "joint"),
    (2, 3, "mse", "cholesky", "joint"),  # d >= 3: the products over the samples on BLAS
    (2, 2, "direction", "minors", "joint"),
])
def test_structured_hessian_equals_casadi_ad(K, d, objective, encoding, metric):
    rng = np.random.default_rng(K + 5 * d)
    T = 30
    X, Xd, attractor = _data(rng, T, d)
    pb = build_problem(K, d, T, objective=objective, margin=0.05, encoding=encoding, p_role=metric)
    Q, _ = np.linalg.qr(rng.standard_normal((d, d)))
    P = (Q * np.linspace(1.0, 5.0, d)) @ Q.T  # a fixed metric in p (unused unless "fixed")
    p = pb.parameters(X, Xd, Scaling.from_data(X, Xd, attractor), P * d / np.trace(P))
    x, pp = pb.nlp["x"], pb.nlp["p"]
    auto = _auto_lagrangian_hessian(pb)
    theta = random_theta(pb.layout, rng)
    lam_g = rng.standard_normal(pb.lbg.size)
    H_auto = np.asarray(auto(theta, p, lam_g))
    H = np.asarray(pb.hess_lag(theta, p, 0.7, lam_g))
    H = H + np.triu(H, 1).T
    # summation order differs: exact algebra up to the Hessian's magnitude
    assert np.abs(H - H_auto).max() <= TOL_EXACT * max(1.0, np.abs(H_auto).max())
    H_full = np.asarray(pb.hess_full(theta, p, 0.7, lam_g))
    assert np.allclose(H_full, H, rtol=0, atol=TOL_EXACT * max(1.0, np.abs(H).max()))
    if pb.grad_f is not None:  # the structured gradient handed to Ipopt
        f_ref = float(pb.eval_fg(theta, p)[0])
        g_auto = np.asarray(ca.Function("g", [x, pp], [ca.gradient(pb.nlp["f"], x)])(theta, p))
        f_s, g_s = (np.asarray(v) for v in pb.grad_f(theta, p))
        f_s = f_s.item()
        assert abs(f_s - f_ref) <= TOL_EXACT * max(1.0, abs(f_ref))
        assert np.abs(g_s - g_auto).max() <= TOL_EXACT * max(1.0, np.abs(g_auto).max())
    else:
        assert objective == "direction"


@pytest.mark.parametrize("encoding", ["minors", "cholesky"])
def test_gauss_newton_hessian_is_the_exact_one_at_zero_residual(encoding):
    """At data the model reproduces exactly, the dropped residual-curvature term vanishes, so
    the Gauss-Newton Hessian must equal CasADi's automatic Hessian of the MSE Lagrangian."""
    from seds_casadi.fit.solve import _Setup
    from seds_casadi.model.zoo import random_certified

    rng = np.random.default_rng(4)
    model = random_certified(2, 2, seed=5)
    T = 40
    X = rng.standard_normal((T, 2)) * 3
    Xd = model.velocity(X)
    pb = build_problem(2, 2, T, objective="mse", margin=1e-3, encoding=encoding)
    setup = _Setup.create(pb, X, Xd, model.attractor, model, 1e-3)
    assert not setup.adjusted  # theta0 is the model itself: zero residual
    auto = _auto_lagrangian_hessian(pb)
    lam_g = rng.standard_normal(pb.lbg.size)
    H_auto = np.asarray(auto(setup.theta0, setup.p, lam_g))
    H_gn = np.asarray(pb.gauss_newton[1](setup.theta0, setup.p, 0.7, lam_g))
    density = pb.density_weight * numpy_gating_density(setup.scaling.model_to_scaled(model),
                                                       setup.Xs)
    assert pb.density_weight > 0 and density != 0  # the density term's exact Hessian is in H_gn
    residual_part = float(setup.eval_fg(setup.theta0)[0]) - density
    assert abs(residual_part) <= 1e-12  # the residual really is zero
    assert np.abs(H_gn - H_auto).max() <= TOL_EXACT * max(1.0, np.abs(H_auto).max())
    # away from zero residual they differ: the test above is not comparing a thing to itself
    theta = setup.theta0 + 0.3 * rng.standard_normal(setup.theta0.size)
    gap = np.abs(np.asarray(pb.gauss_newton[1](theta, setup.p, 0.7, lam_g))
                 - np.asarray(auto(theta, setup.p, lam_g))).max()
    assert gap > 1e3 * TOL_EXACT


def test_gauss_newton_hessian_without_the_density_term_is_exact_at_zero_residual():
    from seds_casadi.fit.solve import _Setup
    from seds_casadi.model.zoo import random_certified

    rng = np.random.default_rng(6)
    model = random_certified(2, 2, seed=5)
    X = rng.standard_normal((30, 2)) * 3
    pb = build_problem(2, 2, 30, objective="mse", margin=1e-3, encoding="minors",
                       density_weight=0.0)
    setup = _Setup.create(pb, X, model.velocity(X), model.attractor, model, 1e-3)
    assert float(setup.eval_fg(setup.theta0)[0]) <= 1e-20  # eq. 21 alone: zero at the model
    auto = _auto_lagrangian_hessian(pb)
    lam_g = rng.standard_normal(pb.lbg.size)
    H_auto = np.asarray(auto(setup.theta0, setup.p, lam_g))
    H_gn = np.asarray(pb.gauss_newton[1](setup.theta0, setup.p, 0.7, lam_g))
    assert np.abs(H_gn - H_auto).max() <= TOL_EXACT * max(1.0, np.abs(H_auto).max())


@pytest.mark.parametrize("block", [7, 10])  # 30 samples: blocks and a rest of 2, blocks only
def test_likelihood_summed_in_sample_blocks_equals_casadi_ad(block, monkeypatch):
    from seds_casadi.nlp import lagrangian

    monkeypatch.setattr(lagrangian, "SAMPLE_BLOCK", block)
    test_structured_hessian_equals_casadi_ad(2, 2, "likelihood", "cholesky", "joint")


@pytest.mark.parametrize("T,block", [(30, 7), (30, 10), (30, 30)])
def test_sample_block_sums_equal_the_sums_over_all_samples(T, block):
    from seds_casadi.nlp.lagrangian import _sample_sums, blocked_sample_sums
    from seds_casadi.nlp.natural import data_feature_rows, n_features

    K, d = 3, 2
    rows = data_feature_rows("likelihood", d)
    rng = np.random.default_rng(T + block)
    ins = [ca.MX.sym("vr", n_features(d) * K), ca.MX.sym("psi", rows[0], T),
           ca.MX.sym("psi4", rows[1], T)]
    vals = [0.1 * rng.standard_normal(v.shape) for v in ins]
    whole = ca.Function("whole", ins, list(_sample_sums(*ins, d, K, T)))(*vals)
    blocked = ca.Function("blocked", ins, list(blocked_sample_sums(*ins, d, K, T, block)))(*vals)
    for a, b in zip(whole, blocked, strict=True):
        a, b = np.asarray(a), np.asarray(b)
        assert a.shape == b.shape and np.abs(a - b).max() <= TOL_EXACT * max(1.0, np.abs(a).max())
