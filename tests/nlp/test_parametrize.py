"""Parametrisation: round trips, Sylvester minors, scaling, the by-construction encoding."""

import dataclasses

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.model.linalg import leading_minors
from seds_casadi.model.lyapunov import project_component
from seds_casadi.nlp.layout import Layout
from seds_casadi.nlp.parametrize import blocks_from_theta, model_from_blocks, theta_from_model
from tests.model.test_lyapunov import random_spd
from tests.tolerances import TOL_EXACT

FLOOR, DELTA = 1e-6, 1e-8


def random_theta(layout, rng):
    theta = rng.standard_normal(layout.size)
    d = layout.n_dims
    for k in range(layout.n_components):
        sl = layout.component_slices(k)
        # keep Cholesky diagonals positive so the factor is the unique one
        for name in ("lx", "lr"):
            if sl[name].stop > sl[name].start:
                block = theta[sl[name]]
                idx = [i * (i + 1) // 2 + i for i in range(d)]
                block[idx] = np.abs(block[idx]) + 0.5
                theta[sl[name]] = block
        if layout.encoding == "cholesky":
            block = theta[sl["a"]]
            idx = [i * (i + 1) // 2 + i for i in range(d)]
            block[idx] = np.abs(block[idx]) + 0.5
            theta[sl["a"]] = block
    return theta


@pytest.mark.parametrize("objective", ["likelihood", "mse"])
@pytest.mark.parametrize("encoding", ["minors", "cholesky"])
@pytest.mark.parametrize("K,d", [(1, 1), (3, 2), (2, 3)])
def test_theta_model_round_trip(objective, encoding, K, d):
    rng = np.random.default_rng(K * 10 + d)
    layout = Layout(K, d, objective, encoding)
    theta = random_theta(layout, rng)
    margin = 0.3
    priors, mu, sx, A, sr = blocks_from_theta(theta, layout, FLOOR, margin, DELTA, np.eye(layout.n_dims))
    if sr is None:
        sr = np.stack([np.eye(d)] * K)
    xs = rng.standard_normal(d)
    model = model_from_blocks(priors, mu, sx, A, sr, xs)
    # A_k = Sigma_xd,x Sigma_x^-1 and (a) b_k = -A_k xi* hold exactly
    A_m, b_m = model.linear_systems()
    assert np.allclose(A_m, A, atol=TOL_EXACT * 100)
    assert np.allclose(b_m, -A @ xs, atol=TOL_EXACT * 100)
    back, adjusted = theta_from_model(model, layout, FLOOR, margin, DELTA)
    assert adjusted == []
    assert np.allclose(back, theta, atol=1e-8)


def test_minors_match_numpy_determinants():
    rng = np.random.default_rng(1)
    for d in (1, 2, 3, 5):
        M = rng.standard_normal((d, d))
        minors = leading_minors(M, d)
        expected = [np.linalg.det(M[:j, :j]) for j in range(1, d + 1)]
        assert np.allclose(minors, expected, rtol=TOL_EXACT, atol=TOL_EXACT)


def test_non_strict_minors_admit_indefinite_matrix():
    # docs/design.md trap 1: [[0, 0], [0, -1]] has minors (0, 0) >= 0 yet is not PSD; delta > 0
    # rejects it.
    M = np.array([[0.0, 0.0], [0.0, -1.0]])
    minors = leading_minors(M, 2)
    assert min(minors) >= 0 and np.linalg.eigvalsh(M).min() < 0
    assert min(minors) < DELTA


@pytest.mark.parametrize("d", [1, 2, 3])
def test_cholesky_encoding_is_stable_by_construction(d):
    rng = np.random.default_rng(d)
    layout = Layout(2, d, "mse", "cholesky")
    margin = 0.7
    for _ in range(20):
        theta = rng.standard_normal(layout.size) * 3
        A = blocks_from_theta(theta, layout, FLOOR, margin, DELTA, np.eye(layout.n_dims))[3]
        lam = np.linalg.eigvalsh(A + np.transpose(A, (0, 2, 1))).max()
        assert lam <= -(margin + DELTA) + TOL_EXACT


def test_theta_shape_is_checked():
    layout = Layout(2, 2, "likelihood", "minors")
    with pytest.raises(InputError, match=rf"theta with shape \({layout.size},\)"):
        blocks_from_theta(np.zeros(3), layout, FLOOR, 0.0, DELTA, np.eye(layout.n_dims))


@pytest.mark.parametrize("metric", ["fixed", "joint"])
@pytest.mark.parametrize("encoding", ["minors", "cholesky"])
def test_theta_round_trip_with_a_metric(metric, encoding):
    rng = np.random.default_rng(7)
    P = random_spd(rng, 2, cond=10.0)
    layout = Layout(2, 2, "likelihood", encoding, metric)
    A = np.stack([project_component(rng.standard_normal((2, 2)), P, 0.5) for _ in range(2)])
    mu = rng.standard_normal((2, 2))
    sx = np.stack([np.eye(2) * 0.5, np.eye(2)])
    sr = np.stack([np.eye(2) * 0.2] * 2)
    from seds_casadi.nlp.parametrize import model_from_blocks

    model = model_from_blocks(np.array([0.4, 0.6]), mu, sx, A, sr, np.zeros(2))
    theta, adjusted = theta_from_model(dataclasses.replace(model, metric=P), layout, 1e-6, 0.1, 1e-8)
    assert not adjusted
    _, _, _, A_back, _ = blocks_from_theta(theta, layout, 1e-6, 0.1, 1e-8, P)
    np.testing.assert_allclose(A_back, A, atol=1e-9)
