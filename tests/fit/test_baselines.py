"""The GPR baseline: a plain velocity field that fits its data and has no certificate."""

import numpy as np
import pytest
from sklearn.base import clone

from seds_casadi.core.exceptions import InputError, NotFittedError
from seds_casadi.data.synthetic import synthetic_nonlinear
from seds_casadi.fit.baselines import GPRBaseline
from seds_casadi.verification.measures import eq23, velocity_rmse
from seds_casadi.verification.verify import verify

DEMOS = synthetic_nonlinear([[3.0, 0.5], [-1.0, 3.0], [2.0, -2.5]], n_steps=150, dt=0.02)


@pytest.fixture(scope="module")
def gpr():
    return GPRBaseline(max_points=120).fit(DEMOS)


def test_gpr_predicts_the_training_data_closely(gpr):
    pred = gpr.predict(DEMOS.X)
    scale = np.sqrt(np.mean(np.sum(DEMOS.Xd ** 2, axis=1)))
    assert velocity_rmse(DEMOS.Xd, pred) < 1e-2 * scale
    assert eq23(DEMOS.Xd, pred) < 1e-2


def test_gpr_subsamples_evenly_and_counts_its_parameters(gpr):
    assert gpr.n_train_ == 120 < DEMOS.n_samples
    X_used = gpr.regressors_[0].X_train_
    assert np.array_equal(X_used[0], DEMOS.X[0]) and np.array_equal(X_used[-1], DEMOS.X[-1])
    n_hyper = sum(len(r.kernel_.theta) for r in gpr.regressors_)
    assert gpr.parameter_count == n_hyper + 120 * 2 * 2


def test_gpr_field_equals_sklearn_predict(gpr):
    X = DEMOS.X[::7] + 0.1
    expected = np.column_stack([r.predict(X) for r in gpr.regressors_])
    np.testing.assert_allclose(gpr(X), expected, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(gpr.predict(X), expected, rtol=1e-10, atol=1e-12)


def test_gpr_field_returns_nan_rows_for_non_finite_states(gpr):
    out = gpr(np.array([[np.inf, 0.0], [1.0, 1.0]]))
    assert np.all(np.isnan(out[0])) and np.all(np.isfinite(out[1]))


def test_gpr_has_no_certificate_and_its_sampled_evidence_is_reported(gpr):
    rep = verify(gpr, DEMOS, attractor=DEMOS.target, n_vdot_samples=1000, rollouts=False)
    assert not rep.certified and not rep.is_gmm
    assert rep.statement.startswith("not certified (a plain vector field has no Theorem 1")
    assert all(c.kind == "sampled" for c in rep.checks) and not rep.components
    # GPR does not place an equilibrium at the target, and V = |xi - xi*|^2 grows somewhere
    failed = {c.name for c in rep.failed_checks}
    assert {"attractor_equilibrium", "vdot_box"} <= failed
    assert rep.vdot["box"]["n_positive"] > 0
    assert rep.to_dict()["certified"] is False


@pytest.mark.slow
def test_gpr_rollout_evidence_is_reported(gpr):
    rep = verify(gpr, DEMOS, attractor=DEMOS.target, n_vdot_samples=256, n_random_starts=4)
    assert not rep.certified and rep.rollouts["n_demo"] == 3
    # Far from the data the zero-mean GPR stops: random starts in the box stall, and the
    # verification finds and reports it.
    assert "rollouts_random_starts" in {c.name for c in rep.failed_checks}
    assert rep.rollouts["stalled"] > 0 and "rollouts_random_starts" in rep.statement
    assert rep.to_dict()["rollouts"]["stalled"] == rep.rollouts["stalled"]


def test_gpr_follows_the_estimator_contract():
    est = GPRBaseline(max_points=50, random_state=3)
    assert clone(est).get_params() == {"max_points": 50, "n_restarts_optimizer": 0, "random_state": 3}
    with pytest.raises(NotFittedError, match="not fitted"):
        est.predict(DEMOS.X)
    with pytest.raises(InputError, match="Xd"):
        est.fit(DEMOS.X)
    with pytest.raises(InputError, match="max_points"):
        GPRBaseline(max_points=0).fit(DEMOS)
    with pytest.raises(InputError, match="random_state"):
        GPRBaseline(random_state=-1).fit(DEMOS)
    fitted = GPRBaseline(max_points=30).fit(DEMOS.X, DEMOS.Xd)
    assert fitted.attractor_ is None and fitted.n_dims == 2
    with pytest.raises(InputError, match=r"shape \(n_samples, 2\)"):
        fitted.predict(np.zeros((3, 3)))
