import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from seds_casadi.data import load_lasa, protocol_p1
from seds_casadi.exceptions import InputError
from seds_casadi.init import bic, fit_em, select_k_bic, stabilize
from seds_casadi.metrics import (
    direction_error,
    dtw_distance,
    eq23,
    eq23_pointwise,
    final_distance,
    swept_error_area,
    velocity_rmse,
)
from seds_casadi.model import parameter_count
from seds_casadi.synthetic import synthetic_nonlinear
from tests.tolerances import TOL_EXACT


def theorem1_violation(model, margin):
    """Largest violation of (a) and of (b) with margin, computed directly."""
    A, b = model.linear_systems()
    a_err = np.abs(b + np.einsum("kij,j->ki", A, model.attractor)).max()
    b_max = max(np.linalg.eigvalsh(Ak + Ak.T).max() for Ak in A)
    return a_err, b_max + margin


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), K=st.integers(1, 5), d=st.integers(1, 3),
       margin=st.sampled_from([0.0, 0.01, 0.5, 3.0]),
       shift=st.floats(-5, 5))
def test_algorithm1_meets_theorem1_with_margin(seed, K, d, margin, shift):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(60, d)) * rng.uniform(0.1, 10, d)
    Xd = rng.normal(size=(60, d)) + 0.3 * X[:, ::-1]
    target = np.full(d, shift)
    gmm = fit_em(X, Xd, K, random_state=seed)
    stable = stabilize(gmm, target, margin=margin)
    a_err, b_viol = theorem1_violation(stable, margin)
    assert a_err <= TOL_EXACT * max(1.0, np.abs(stable.means).max())
    assert b_viol <= 0
    np.testing.assert_array_equal(stable.priors, gmm.priors)
    np.testing.assert_array_equal(stable.means[:, :d], gmm.means[:, :d])


def test_em_fit_is_reproducible_and_converges():
    demos = synthetic_nonlinear([[2.0, 0.0], [0.0, 2.0], [-2.0, 0.5]], n_steps=200)
    a = fit_em(demos.X, demos.Xd, 3, random_state=1)
    b = fit_em(demos.X, demos.Xd, 3, random_state=1)
    np.testing.assert_array_equal(a.means, b.means)
    assert a.meta["converged"]


def test_bic_matches_eq22_and_picks_a_k():
    demos = protocol_p1(load_lasa("Sine"))
    best, curve, fits = select_k_bic(demos.X, demos.Xd, range(1, 5))
    T = demos.n_samples
    g = fits[2]
    J = -np.mean(g.log_likelihood(demos.X, demos.Xd))
    assert curve[2] == pytest.approx(T * J + 0.5 * parameter_count(2, 2, "em") * np.log(T))
    assert curve[2] == pytest.approx(bic(g, demos.X, demos.Xd))
    assert best == min(curve, key=curve.get)
    assert curve[best] < curve[1]  # Sine is far from a single linear system


def test_em_bad_inputs():
    X = np.zeros((5, 2))
    with pytest.raises(InputError, match="n_components <= n_samples"):
        fit_em(X, X, 6)
    with pytest.raises(InputError, match="n_components >= 1"):
        fit_em(X, X, 0)
    with pytest.raises(InputError, match="Xd with shape"):
        fit_em(X, X[:4], 2)
    with pytest.raises(InputError, match="at least 2 samples"):
        fit_em(X[:1], X[:1], 1)
    with pytest.raises(InputError, match="margin >= 0"):
        stabilize(fit_em(np.random.default_rng(0).normal(size=(9, 2)), X[:1].repeat(9, 0), 1),
                  margin=-1.0)


def test_eq23_hand_computed():
    true = np.array([[1.0, 0.0], [0.0, 2.0], [3.0, 4.0]])
    pred = np.array([[1.0, 0.0], [0.0, 1.0], [-3.0, -4.0]])
    # point 1 exact: 0; point 2 same direction, half speed: sqrt(0.4 * 1/4);
    # point 3 reversed: sqrt(0.6 * 2^2 + 0.4 * 100/25)
    expected = [0.0, np.sqrt(0.1), np.sqrt(2.4 + 1.6)]
    np.testing.assert_allclose(eq23_pointwise(true, pred), expected, atol=TOL_EXACT)
    assert eq23(true, pred) == pytest.approx(np.mean(expected), abs=TOL_EXACT)


def test_other_metrics_hand_computed():
    true = np.array([[1.0, 0.0], [0.0, 2.0]])
    pred = np.array([[0.0, 1.0], [0.0, 2.0]])
    assert velocity_rmse(true, pred) == pytest.approx(np.sqrt(1.0), abs=TOL_EXACT)
    assert direction_error(true, pred) == pytest.approx(0.5, abs=TOL_EXACT)
    assert final_distance([[5.0, 5.0], [3.0, 4.0]], [0.0, 0.0]) == pytest.approx(5.0)
    line = np.column_stack([np.linspace(0, 1, 11), np.zeros(11)])
    assert dtw_distance(line, line) == pytest.approx(0.0, abs=TOL_EXACT)
    shifted = line + [0.0, 0.5]
    # DTW sums matched point distances: 11 points each 0.5 away
    assert dtw_distance(line, shifted) == pytest.approx(11 * 0.5, rel=1e-9)
    assert swept_error_area(line, shifted) == pytest.approx(0.5, rel=1e-6)
    with pytest.raises(InputError, match="Xd_pred with shape"):
        eq23(true, pred[:1])
