"""The Theorem 1 certificate: each condition and its tolerance."""

import numpy as np
import pytest

from seds_casadi.model.gmm import GMM
from seds_casadi.model.zoo import counterexample
from seds_casadi.verification.verify import verify
from tests.verification.test_verify import FAST, certified_model, with_component


@pytest.mark.parametrize("k", [0, 2])
def test_one_component_violating_b_by_1e3_is_refused(k):
    model = certified_model(7, 3, 2)
    assert verify(model, **FAST).certified
    A, _ = model.linear_systems()
    lam = np.linalg.eigvalsh(A[k] + A[k].T)[-1]
    A_bad = A[k] - 0.5 * (lam - 1e-3) * np.eye(2)  # lambda_max(A + A^T) = +1e-3
    bad = with_component(model, k, A_new=A_bad)
    Ab, _ = bad.linear_systems()
    assert np.linalg.eigvalsh(Ab[k] + Ab[k].T)[-1] == pytest.approx(1e-3, abs=1e-9)
    rep = verify(bad, **FAST)
    assert not rep.certified
    assert [c.name for c in rep.failed_checks if c.kind == "certificate"] == [f"theorem1_b[{k}]"]


def test_offset_violating_a_by_1e3_is_refused():
    model = certified_model(11, 3, 2)
    rep = verify(with_component(model, 1, offset=np.array([1e-3, 0.0])), **FAST)
    assert not rep.certified
    failed = [c for c in rep.failed_checks if c.kind == "certificate"]
    assert [c.name for c in failed] == ["theorem1_a[1]"]
    assert failed[0].value == pytest.approx(1e-3, rel=1e-6)


def test_margin_is_in_user_units():
    model = certified_model(3, 2, 2)
    A, _ = model.linear_systems()
    worst = max(np.linalg.eigvalsh(a + a.T)[-1] for a in A)  # < 0
    assert verify(model, margin=0.9 * -worst, **FAST).certified
    rep = verify(model, margin=1.1 * -worst, **FAST)
    assert not rep.certified
    assert all(c.name.startswith("theorem1_b") for c in rep.failed_checks if c.kind == "certificate")


def _one_component(A, sx, sr):
    d = A.shape[0]
    cov = np.block([[sx, sx @ A.T], [A @ sx, A @ sx @ A.T + sr]])
    return GMM([1.0], [np.zeros(2 * d)], [cov], np.zeros(d))


def test_condition_c_is_about_definiteness_not_conditioning():
    # |A| = 1e4 makes the joint covariance's condition number ~1e16, yet both blocks
    # (Sigma_x = I and the Schur complement Sigma_r = I) are perfectly definite.
    stiff = _one_component(np.diag([-1e4, -2.0]), np.eye(2), np.eye(2))
    assert np.linalg.cond(stiff.covariances[0]) > 1e15
    assert verify(stiff, rollouts=False).certified
    # a Schur complement at 1e-14 of its own scale is numerically singular: refused
    flat = _one_component(np.diag([-1.0, -2.0]), np.eye(2), np.diag([1.0, 1e-14]))
    report = verify(flat, rollouts=False)
    assert not report.certified
    assert [c.name for c in report.failed_checks if c.kind == "certificate"] == ["theorem1_c[0]"]


def test_is_certified_agrees_with_verify():
    from seds_casadi.model.zoo import random_certified
    from seds_casadi.verification.certificate import is_certified

    for model in (counterexample(), random_certified(3, 2, seed=5), random_certified(2, 3, seed=6)):
        assert is_certified(model) == verify(model, rollouts=False).certified
        assert is_certified(model, margin=50.0) == verify(model, margin=50.0, rollouts=False).certified
    assert not is_certified(random_certified(2, 2, seed=1), margin=1e6)
