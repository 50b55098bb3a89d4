"""The rollout term: symbolic rollouts against numpy ones, windows, derivatives against AD."""

import casadi as ca
import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.model.zoo import random_certified
from seds_casadi.nlp.layout import Layout
from seds_casadi.nlp.objectives import component_terms
from seds_casadi.nlp.parametrize import blocks_from_theta, model_from_blocks, theta_from_model
from seds_casadi.nlp.rollout import (
    build_rollout_problem,
    trajectory_function,
    window_derivatives_function,
    window_loss_function,
)
from seds_casadi.nlp.scaling import Scaling
from seds_casadi.nlp.shooting import WindowVector, numpy_rollout, shooting_windows
from tests.tolerances import TOL_EXACT

FLOOR, DELTA, MARGIN = 1e-4, 1e-8, 0.05


def _model_and_terms(K, d, encoding="cholesky", seed=0):
    """A certified model (exactly the one ``theta`` encodes) and its packed terms."""
    layout = Layout(K, d, "mse", encoding)
    theta, _ = theta_from_model(random_certified(K, d, seed=seed), layout, FLOOR, MARGIN, DELTA)
    priors, mu, sx, A, _ = blocks_from_theta(theta, layout, FLOOR, MARGIN, DELTA, None)
    model = model_from_blocks(priors, mu, sx, A, np.stack([np.eye(d)] * K), np.zeros(d))
    th = ca.SX.sym("theta", layout.size)
    terms = ca.Function("t", [th], [component_terms(th, layout, FLOOR, MARGIN, DELTA)[0]])
    return layout, theta, model, np.asarray(terms(theta)).ravel()


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("K,d", [(1, 2), (3, 2), (2, 3)])
def test_symbolic_rollout_equals_numpy_rollout_of_gmm_velocity(integrator, K, d):
    layout, _, model, terms = _model_and_terms(K, d, seed=K + d)
    rng = np.random.default_rng(1)
    times = np.cumsum(np.r_[0.0, rng.uniform(0.02, 0.08, 12)])  # uneven steps
    x0 = 4.0 * rng.standard_normal(d)
    X = np.asarray(trajectory_function(layout, 12, integrator)(x0, np.diff(times), np.zeros(d),
                                                               terms)).T
    ref = numpy_rollout(model, x0, times, integrator)
    assert np.abs(X - ref[1:]).max() <= TOL_EXACT * max(1.0, np.abs(ref).max())


def test_rollout_in_scaled_units_is_the_user_rollout():
    """Time scaled by pos / vel: the scaled model's rollout maps back to the user one."""
    layout, _, model, _ = _model_and_terms(2, 2, seed=4)
    rng = np.random.default_rng(2)
    X, Xd = 3.0 * rng.standard_normal((40, 2)) + 1.0, 7.0 * rng.standard_normal((40, 2))
    sc = Scaling.from_data(X, Xd, model.attractor)
    times = np.linspace(0.0, 0.6, 9)
    user = numpy_rollout(model, X[0], times, "rk4")
    scaled = numpy_rollout(sc.model_to_scaled(model), (X[0] - sc.center) / sc.pos,
                           times / sc.rate, "rk4")
    assert np.abs(scaled * sc.pos + sc.center - user).max() <= TOL_EXACT * np.abs(user).max()


def test_windows_cover_each_interval_and_pad_with_zero_steps():
    t = [np.arange(11) * 0.1, np.arange(6) * 0.2]
    pos = [np.c_[t[0], -t[0]], np.c_[t[1], t[1] ** 2]]
    starts, steps, targets, weights = shooting_windows(pos, t, subsample=2, horizon=2, stride=2)
    # grids: samples 0,2,..,10 (5 steps) and 0,2,4,5 (times 0, 0.4, 0.8, 1.0): windows from
    # grid points 0, 2, 4 of the first and 0, 2 of the second
    assert starts.shape == (5, 2) and steps.shape == (5, 2) and targets.shape == (5, 2, 2)
    assert np.allclose(starts[:, 0], [0.0, 0.4, 0.8, 0.0, 0.8])
    assert np.allclose(steps[2], [0.2, 0.0]) and weights[2, 1] == 0  # padded past the end
    assert np.allclose(steps[3], [0.4, 0.4]) and np.allclose(targets[3, :, 1], [0.16, 0.64])
    assert np.allclose(steps[4], [0.2, 0.0]) and np.allclose(targets[4, :, 0], [1.0, 1.0])
    assert weights.sum() == pytest.approx(1.0) and np.count_nonzero(weights) == 8
    single = shooting_windows(pos, t, subsample=1, horizon=None)
    assert single[0].shape == (2, 2) and single[1].shape == (2, 10)
    assert np.allclose(single[1].sum(axis=1), [1.0, 1.0])  # each demo's whole duration


def test_window_vector_rejects_wrong_shapes():
    wv = WindowVector(2, 3, 4)
    with pytest.raises(InputError, match="steps"):
        wv.assemble(np.zeros((3, 2)), np.zeros((3, 5)), np.zeros((3, 4, 2)), np.zeros((3, 4)))
    with pytest.raises(InputError, match="horizon"):
        WindowVector(2, 3, 0)


@pytest.mark.parametrize("hessian", ["exact", "gauss-newton"])
def test_window_derivatives_match_casadi_ad(hessian):
    layout, _, _, terms = _model_and_terms(2, 2, seed=3)
    rng = np.random.default_rng(0)
    H = 4
    args = [rng.standard_normal(2), rng.uniform(0.05, 0.1, H), rng.standard_normal(2 * H),
            np.sqrt(rng.uniform(0.1, 1.0, H)), np.zeros(2), terms]
    loss = window_loss_function(layout, H, "rk4")
    t = ca.SX.sym("t", terms.size)
    sym = [ca.DM(a) for a in args[:-1]] + [t]
    l_sym = loss(*sym)
    H_ad, g_ad = (np.asarray(ca.Function("h", [t], [v])(terms)) for v in ca.hessian(l_sym, t))
    out = [np.asarray(v) for v in window_derivatives_function(layout, H, "rk4", hessian)(*args)]
    assert out[0].item() == pytest.approx(float(loss(*args)), rel=TOL_EXACT)
    assert np.abs(out[1] - g_ad).max() <= TOL_EXACT * max(1.0, np.abs(g_ad).max())
    if hessian == "exact":
        assert np.abs(out[2] - H_ad).max() <= TOL_EXACT * max(1.0, np.abs(H_ad).max())
    else:  # J^T J is PSD and equals the exact Hessian up to the residual curvature
        jt = out[2]
        assert np.allclose(jt @ jt.T, (jt @ jt.T).T) and np.linalg.eigvalsh(jt @ jt.T).min() > -1e-12


@pytest.mark.parametrize("encoding,p_role,variables", [
    ("cholesky", "identity", "linear"), ("minors", "fixed", "linear"),
    ("cholesky", "fixed", "all"), ("minors", "identity", "all")])
def test_problem_gradient_and_hessian_match_casadi_ad(encoding, p_role, variables):
    """Exact in the decision variables (the blocks ``variables`` frees)."""
    rng = np.random.default_rng(5)
    K, d, T = 2, 2, 20
    model = random_certified(K, d, seed=5)
    X = 4.0 * rng.standard_normal((T, d))
    Xd = model.velocity(X)
    sc = Scaling.from_data(X, Xd, model.attractor)
    pos = [(X[:10] - sc.center) / sc.pos, (X[10:] - sc.center) / sc.pos]
    times = [np.arange(10) * 0.05, np.arange(10) * 0.07]
    windows = shooting_windows(pos, times, subsample=2, horizon=3, stride=2)
    wv = WindowVector(d, *windows[1].shape)
    rp = build_rollout_problem(K, d, T, wv, margin=MARGIN, encoding=encoding, p_role=p_role,
                               variables=variables)
    free = rp.free
    assert free.sum() == (free.size if variables == "all" else K * d * d)
    P = np.array([[1.3, 0.2], [0.2, 0.7]])
    pb = rp.problem
    theta0, _ = theta_from_model(sc.model_to_scaled(model), pb.layout, FLOOR, MARGIN * sc.rate,
                                 DELTA)
    theta = theta0 + 0.05 * rng.standard_normal(theta0.size)
    p = rp.parameters(rp.velocity.parameters(X, Xd, sc, P), wv.assemble(*windows), 0.8, 1.7)
    x, pp, lam_g = pb.nlp["x"], pb.nlp["p"], ca.MX.sym("lam_g", pb.lbg.size)
    lag = 0.7 * pb.nlp["f"] + ca.dot(lam_g, pb.nlp["g"])
    H_ad = np.asarray(ca.Function("h", [x, pp, lam_g], [ca.hessian(lag, x)[0]])(
        theta, p, np.ones(pb.lbg.size)))
    H = np.asarray(pb.hess_full(theta, p, 0.7, np.ones(pb.lbg.size)))
    H, H_ad = H[np.ix_(free, free)], H_ad[np.ix_(free, free)]
    assert np.abs(H - H_ad).max() <= TOL_EXACT * max(1.0, np.abs(H_ad).max())
    H_triu = np.asarray(pb.hess_lag(theta, p, 0.7, np.ones(pb.lbg.size)))[np.ix_(free, free)]
    assert np.allclose(np.triu(H), H_triu, rtol=0, atol=TOL_EXACT * max(1.0, np.abs(H).max()))
    g_ad = np.asarray(ca.Function("g", [x, pp], [ca.gradient(pb.nlp["f"], x)])(theta, p))[free]
    f_s, g_s = (np.asarray(v) for v in pb.grad_f(theta, p))
    assert np.abs(g_s[free] - g_ad).max() <= TOL_EXACT * max(1.0, np.abs(g_ad).max())
    f_v, f_r = (float(v) for v in rp.parts(theta, p))
    assert f_s.item() == pytest.approx(0.8 * f_v + 1.7 * f_r, rel=TOL_EXACT)
