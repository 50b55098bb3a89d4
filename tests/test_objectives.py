"""CasADi objectives against their numpy references; structured Hessian against CasADi AD."""

import casadi as ca
import numpy as np
import pytest

from seds_casadi.exceptions import InputError
from seds_casadi.objectives import numpy_gating_density, numpy_objective
from seds_casadi.parametrize import Scaling, blocks_from_theta, model_from_blocks
from seds_casadi.problem import build_problem
from tests.test_parametrize import random_theta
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
    p = pb.parameters(X, Xd, sc)
    Xs, Xds = sc.data(X, Xd)
    for _ in range(3):
        theta = random_theta(pb.layout, rng)
        f = float(pb.eval_fg(theta, p)[0])
        priors, mu, sx, A, sr = blocks_from_theta(theta, pb.layout, pb.cov_floor,
                                                  pb.margin * sc.rate, pb.delta)
        sr = np.stack([np.eye(d)] * K) if sr is None else sr
        model = model_from_blocks(priors, mu, sx, A, sr, np.zeros(d))
        ref = numpy_objective(model, Xs, Xds, objective)
        if objective == "mse":
            assert pb.density_weight > 0
            ref += pb.density_weight * numpy_gating_density(model, Xs)
        assert abs(f - ref) <= TOL_EXACT * max(1.0, abs(ref))


def test_minor_constraints_match_numpy():
    rng = np.random.default_rng(2)
    X, Xd, attractor = _data(rng, 20, 3)
    pb = build_problem(2, 3, 20, objective="mse", margin=0.2, encoding="minors")
    sc = Scaling.from_data(X, Xd, attractor)
    theta = random_theta(pb.layout, rng)
    g = np.asarray(pb.eval_fg(theta, pb.parameters(X, Xd, sc))[1]).ravel()
    A = blocks_from_theta(theta, pb.layout, pb.cov_floor, 0.2 * sc.rate, pb.delta)[3]
    expected = []
    for k in range(2):
        M = -(A[k] + A[k].T) - 0.2 * sc.rate * np.eye(3)
        expected += [np.linalg.det(M[:j, :j]) for j in (1, 2, 3)]
    assert np.allclose(g, expected, rtol=TOL_EXACT, atol=TOL_EXACT)


@pytest.mark.parametrize("K,d,objective,encoding,metric", [
    (1, 2, "likelihood", "minors", "identity"), (3, 2, "likelihood", "minors", "identity"),
    (2, 1, "likelihood", "minors", "identity"),
    (2, 2, "likelihood", "minors", "fixed"), (2, 2, "likelihood", "cholesky", "fixed"),
    (2, 2, "likelihood", "minors", "joint"), (2, 3, "likelihood", "cholesky", "joint"),
    (2, 2, "mse", "minors", "identity"), (2, 2, "mse", "cholesky", "fixed"),
    (2, 2, "mse", "minors", "joint"), (2, 2, "mse", "cholesky", "joint"),
    (2, 2, "direction", "minors", "joint"),
])
def test_structured_hessian_equals_casadi_ad(K, d, objective, encoding, metric):
    rng = np.random.default_rng(K + 5 * d)
    T = 30
    X, Xd, attractor = _data(rng, T, d)
    pb = build_problem(K, d, T, objective=objective, margin=0.05, encoding=encoding, metric=metric)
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


def test_numpy_objective_rejects_unknown_objective():
    from seds_casadi.model import GMM

    m = GMM([1.0], [[0.0, 0.0]], [[[1.0, -1.0], [-1.0, 2.0]]], [0.0])
    with pytest.raises(InputError, match="objective in .* got 'entropy'"):
        numpy_objective(m, [[1.0]], [[0.0]], "entropy")


@pytest.mark.parametrize("encoding", ["minors", "cholesky"])
def test_gauss_newton_hessian_is_the_exact_one_at_zero_residual(encoding):
    """At data the model reproduces exactly, the dropped residual-curvature term vanishes, so
    the Gauss-Newton Hessian must equal CasADi's automatic Hessian of the MSE Lagrangian."""
    from seds_casadi.solve import _Setup
    from seds_casadi.zoo import random_certified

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
                                             pb.delta)
    model = model_from_blocks(priors, mu, sx, A, np.stack([np.eye(d)] * K), np.zeros(d))
    ref = numpy_objective(model, Xs, Xds, "mse")
    assert abs(float(pb.eval_fg(theta, pb.parameters(X, Xd, sc))[0]) - ref) <= TOL_EXACT * max(1, ref)
    assert build_problem(K, d, T, objective="likelihood").density_weight == 0.0
    for objective, weight, match in (("mse", -1e-3, ">= 0"), ("mse", float("nan"), ">= 0"),
                                     ("likelihood", 1e-3, "belongs to 'mse'"),
                                     ("mse", "heavy", "as a number")):
        with pytest.raises(InputError, match=match):
            build_problem(K, d, T, objective=objective, density_weight=weight)


def test_gauss_newton_hessian_without_the_density_term_is_exact_at_zero_residual():
    from seds_casadi.solve import _Setup
    from seds_casadi.zoo import random_certified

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


def test_distinct_quartic_monomials_are_counted_and_indexed_consistently():
    """psi_a psi_b products are stored once per distinct quartic monomial of u:
    C(n_u + 3, 4) of them (70 for the 2-D likelihood's u of 5 entries, not 120)."""
    from math import comb

    from seds_casadi.natural import _quartic_index

    for n_u in range(2, 8):
        reps, index = _quartic_index(n_u)
        assert len(reps) == comb(n_u + 3, 4)
        n_f = n_u * (n_u + 1) // 2
        assert len(index) == n_f * (n_f + 1) // 2 and set(index.values()) == set(range(len(reps)))
        u = np.random.default_rng(n_u).standard_normal(n_u)
        psi = np.array([u[i] * u[j] for i in range(n_u) for j in range(i, n_u)])
        for (a, b), q in index.items():  # every pair maps to the product its representative has
            ra, rb = reps[q]
            assert abs(psi[a] * psi[b] - psi[ra] * psi[rb]) <= 1e-12
    assert len(_quartic_index(5)[0]) == 70 and len(_quartic_index(7)[0]) == 210
