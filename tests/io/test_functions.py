"""The shared symbolic GMR and the CasADi Function export, against GMM.velocity / jacobian."""

import casadi as ca
import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.synthetic import synthetic_nonlinear
from seds_casadi.fit.initial import fit_em
from seds_casadi.io.functions import jacobian_function, load_casadi, save_casadi, velocity_function
from seds_casadi.model.zoo import random_certified
from tests.model.test_gmm import random_model
from tests.tolerances import TOL_EXACT

FAR_SCALE = 1e6  # far points: this many times the model's extent from its centre


def query_points(model, n, seed=0):
    """``n`` points: 80% in a box three times the model's extent, 20% at ``FAR_SCALE`` times it."""
    rng = np.random.default_rng(seed)
    d = model.n_dims
    mx = model.means[:, :d]
    sd = np.sqrt(np.diagonal(model.covariances[:, :d, :d], axis1=1, axis2=2))
    lo, hi = (mx - 3 * sd).min(axis=0), (mx + 3 * sd).max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    n_far = n // 5
    box = centre + 3 * half * rng.uniform(-1, 1, (n - n_far, d))
    u = rng.standard_normal((n_far, d))
    far = centre + FAR_SCALE * np.linalg.norm(half) * u / np.linalg.norm(u, axis=1, keepdims=True)
    return np.vstack([box, far])


def relative_error(F, ref):
    """Largest per-point ``|F - ref| / |ref|``."""
    return float(np.max(np.linalg.norm(F - ref, axis=1) / np.linalg.norm(ref, axis=1)))


def em_model():
    demos = synthetic_nonlinear([[2.0, 1.0], [-1.5, 2.0], [1.0, -2.0]])
    return fit_em(demos.X, demos.Xd, 4, random_state=0)


@pytest.mark.parametrize("make", [lambda: random_certified(6, 2, seed=1, attractor=[3.0, -1.0]),
                                  lambda: random_model(np.random.default_rng(2), K=3, d=3),
                                  lambda: random_certified(1, 2, seed=3), em_model],
                         ids=["certified", "random", "K=1", "EM"])
def test_function_equals_python_velocity_and_jacobian_including_far_points(make):
    model = make()
    X = query_points(model, 10_000)
    f = velocity_function(model).map(X.shape[0])
    F = np.asarray(f(X.T)).T
    ref = model.velocity(X)
    assert np.all(np.isfinite(F))
    assert relative_error(F, ref) <= TOL_EXACT
    J = jacobian_function(model)
    for x in X[::997]:
        ref_j = model.jacobian(x[None])[0]
        assert np.linalg.norm(np.asarray(J(x)) - ref_j) <= TOL_EXACT * np.linalg.norm(ref_j)


def test_em_offsets_are_kept_not_assumed_minus_a_xi_star():
    model = em_model()
    A, b = model.linear_systems()
    assert np.linalg.norm(b + A @ model.attractor) > 1e-3 * np.linalg.norm(b)  # (a) fails here
    x = model.means[0, :2] + 0.1
    expected = model.velocity(x[None])[0]
    np.testing.assert_allclose(np.asarray(velocity_function(model)(x)).ravel(), expected,
                               rtol=TOL_EXACT, atol=0)






def test_casadi_files_round_trip(tmp_path):
    model = random_certified(3, 2, seed=5)
    paths = save_casadi(model, tmp_path, "arm")
    assert sorted(p.name for p in paths.values()) == ["arm.casadi", "arm_jac.casadi"]
    f, J = load_casadi(paths["velocity"]), ca.Function.load(str(paths["jacobian"]))
    X = query_points(model, 200)
    assert relative_error(np.asarray(f.map(200)(X.T)).T, model.velocity(X)) <= TOL_EXACT
    np.testing.assert_allclose(np.asarray(J(X[0])), model.jacobian(X[:1])[0], rtol=TOL_EXACT)
    assert f.name_in() == ["x"] and f.name_out() == ["xdot"]


def test_bad_names_and_files_are_refused(tmp_path):
    with pytest.raises(InputError, match="name: expected a C identifier"):
        velocity_function(random_certified(1, 1), "1abc")
    bad = tmp_path / "bad.casadi"
    bad.write_text("not a function")
    with pytest.raises(InputError, match="bad.casadi: expected a serialised CasADi Function"):
        load_casadi(bad)
