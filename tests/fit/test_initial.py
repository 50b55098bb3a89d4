import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.synthetic import synthetic_nonlinear
from seds_casadi.fit.initial import fit_em, stabilize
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


def test_em_bad_inputs():
    X = np.zeros((5, 2))
    with pytest.raises(InputError, match="n_components <= n_samples"):
        fit_em(X, X, 6)
    with pytest.raises(InputError, match="n_components as an integer >= 1, got 0"):
        fit_em(X, X, 0)
    with pytest.raises(InputError, match="Xd with shape"):
        fit_em(X, X[:4], 2)
    with pytest.raises(InputError, match="at least 2 samples"):
        fit_em(X[:1], X[:1], 1)
    with pytest.raises(InputError, match="margin as a finite number >= 0"):
        Z = np.random.default_rng(0).normal(size=(9, 2))
        stabilize(fit_em(Z, -Z, 1), margin=-1.0)


def test_em_fit_is_kept_for_the_same_seed_and_drawn_afresh_without_one():
    from seds_casadi.fit import initial

    demos = synthetic_nonlinear([[2.0, 0.0], [0.0, 2.0], [-2.0, 0.5]], n_steps=100)
    X, Xd = demos.X, demos.Xd
    initial._EM_FITS.clear()
    a = initial.fit_em(X, Xd, 3, random_state=1)
    b = initial.fit_em(X, Xd, 3, random_state=1)
    assert len(initial._EM_FITS) == 1 and a.meta is not b.meta
    np.testing.assert_array_equal(a.means, b.means)
    initial.fit_em(X, Xd, 3, random_state=None)
    initial.fit_em(X + 1.0, Xd, 3, random_state=1)
    assert len(initial._EM_FITS) == 2
