"""Verification: Theorem 1 certificate, sampled Vdot, rollouts, spurious equilibria."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.synthetic import synthetic_linear
from seds_casadi.model.gmm import GMM
from seds_casadi.model.zoo import counterexample
from seds_casadi.verification.verdict import VERDICT_CERTIFIED
from seds_casadi.verification.verify import verify
from tests.tolerances import TOL_EXACT

FAST = {"n_vdot_samples": 2_000, "rollouts": False}


def certified_model(seed: int, K: int, d: int, target=None) -> GMM:
    """A model meeting Theorem 1, built here independently of seds_casadi.model.zoo."""
    rng = np.random.default_rng(seed)
    target = np.zeros(d) if target is None else np.asarray(target, float)
    means, covs = [], []
    for _ in range(K):
        P, S, Q = (rng.standard_normal((d, d)) for _ in range(3))
        A = -(P @ P.T + rng.uniform(0.1, 2.0) * np.eye(d)) + 2.0 * (S - S.T)
        sx = Q @ Q.T + 0.5 * np.eye(d)
        mu_x = target + 3.0 * rng.standard_normal(d)
        cov = np.block([[sx, (A @ sx).T], [A @ sx, A @ sx @ A.T + np.eye(d)]])
        covs.append(0.5 * (cov + cov.T))
        means.append(np.concatenate([mu_x, A @ (mu_x - target)]))
    priors = rng.uniform(0.2, 1.0, K)
    return GMM(priors / priors.sum(), np.array(means), np.array(covs), target)


def with_component(model: GMM, k: int, A_new=None, offset=None) -> GMM:
    """``model`` with component ``k``'s A replaced and/or its b shifted by ``offset``."""
    d = model.n_dims
    means, covs = np.array(model.means), np.array(model.covariances)
    A, _ = model.linear_systems()
    if A_new is not None:
        sx = covs[k, :d, :d]
        sdx = A_new @ sx
        covs[k, d:, :d], covs[k, :d, d:] = sdx, sdx.T
        covs[k, d:, d:] = sdx @ np.linalg.solve(sx, sdx.T) + np.eye(d)
        means[k, d:] = A_new @ (means[k, :d] - model.attractor)
    if offset is not None:
        means[k, d:] += offset
    return GMM(model.priors, means, covs, model.attractor)


# --------------------------------------------------------------- counterexample
def test_counterexample_is_refused_although_every_component_is_hurwitz():
    rep = verify(counterexample(), n_vdot_samples=4_000, n_random_starts=16)
    assert not rep.certified
    assert rep.verdict == "not certified"
    assert rep.statement != VERDICT_CERTIFIED and "theorem1_b" in rep.statement
    for comp in rep.components:
        assert comp["hurwitz"]
        eig = np.array(comp["eig_A"])
        np.testing.assert_allclose(np.sort(eig[:, 1]), [-np.sqrt(10), np.sqrt(10)], atol=1e-9)
        np.testing.assert_allclose(eig[:, 0], [-1.0, -1.0], atol=1e-9)
        assert comp["sym_eig_max"] == pytest.approx(7.0)  # A + A^T = [[-2, -9], [-9, -2]]
    failed = {c.name for c in rep.failed_checks}
    assert {"theorem1_b[0]", "theorem1_b[1]", "vdot_box", "rollouts_random_starts"} <= failed
    assert "theorem1_a[0]" not in failed and "theorem1_c[0]" not in failed


def test_counterexample_vdot_positive_and_saddle_at_origin():
    rep = verify(counterexample(), n_vdot_samples=4_000, rollouts=False)
    box = rep.vdot["box"]
    assert box["n_positive"] > 0
    # f = M xi with M symmetric and V = |e|^2, so max Vdot/V = 2 e^T M e / |e|^2 is twice M's
    # top eigenvalue (3.5, along [1, -1])
    assert box["max_ratio"] == pytest.approx(7.0, rel=1e-3)
    w = np.array(box["worst_point"])
    assert abs(w[0] + w[1]) < 0.05 * np.linalg.norm(w)
    eig = np.array(rep.attractor_jacobian["eigenvalues"])
    vecs = np.array(rep.attractor_jacobian["eigenvectors"])[..., 0]  # real parts
    i = int(np.argmax(eig[:, 0]))
    assert eig[i, 0] == pytest.approx(3.5, abs=1e-9) and eig[i, 1] == 0.0
    v = vecs[i] / np.linalg.norm(vecs[i])
    assert abs(abs(v @ np.array([1.0, -1.0]) / np.sqrt(2)) - 1.0) < 1e-9
    assert rep.attractor_jacobian["type"] == "saddle"


# ------------------------------------------------------------- random models
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), K=st.integers(1, 4), d=st.integers(1, 3))
def test_random_theorem1_model_is_certified(seed, K, d):
    model = certified_model(seed, K, d, target=np.linspace(-1.0, 1.0, d))
    rep = verify(model, **FAST)
    assert rep.certified, [c for c in rep.failed_checks]
    assert rep.statement == VERDICT_CERTIFIED
    assert all(s["n_positive"] == 0 for s in rep.vdot.values())


# ------------------------------------------------------------------ rollouts
def test_stable_field_with_demos_converges_everywhere():
    A = np.array([[-1.0, 2.0], [-2.0, -1.0]])
    demos = synthetic_linear(A, [1.0, -1.0], [[3.0, 2.0], [-2.0, 1.0]], dt=0.02, n_steps=300)
    model = certified_model(5, 2, 2, target=[1.0, -1.0])
    rep = verify(model, demos, n_vdot_samples=4_000, n_random_starts=12)
    assert rep.certified
    assert rep.rollouts["demo_converged"] == 2 and rep.rollouts["random_converged"] == 12
    assert rep.spurious_equilibria == [] and rep.rollouts["diverged"] == 0


def test_plain_callable_gets_sampled_checks_only():
    demos = synthetic_linear(-np.eye(2), [0.0, 0.0], [[1.0, 1.0], [-1.0, 0.5]], n_steps=100)
    rep = verify(lambda X: -X, demos, attractor=np.zeros(2), n_vdot_samples=2_000, n_random_starts=8)
    assert not rep.certified and not rep.is_gmm and rep.components == []
    assert rep.statement.endswith("no counter-evidence found, not certified")
    assert all(c.passed for c in rep.checks)


def test_unconstrained_gmr_on_lasa_shows_what_fails():
    from seds_casadi.data.lasa import load_lasa, protocol_p1
    from seds_casadi.fit.initial import fit_em

    demos = protocol_p1(load_lasa("Angle"))
    model = fit_em(demos.X, demos.Xd, 6, random_state=0)
    rep = verify(model, demos, n_vdot_samples=10_000, n_random_starts=16)
    assert not rep.certified
    failed = {c.name.split("[")[0] for c in rep.failed_checks}
    assert {"theorem1_a", "vdot_box", "spurious_equilibria"} <= failed
    assert rep.rollouts["demo_converged"] < rep.rollouts["n_demo"]


# ----------------------------------------------------------------- model file
HAND_WRITTEN = {
    "format": "seds-casadi/model@1",
    "dim": 2,
    "attractor": [0.5, -0.5],
    "priors": [0.25, 0.75],
    "means": [[1.0, 2.0, -0.5, -2.5], [-1.0, 0.0, 1.5, -0.5]],
    "covariances": [
        [[1.0, 0.0, -1.0, 0.0], [0.0, 2.0, 0.0, -2.0], [-1.0, 0.0, 2.0, 0.0], [0.0, -2.0, 0.0, 3.0]],
        [[2.0, 0.0, -2.0, 0.0], [0.0, 1.0, 0.0, -1.0], [-2.0, 0.0, 3.0, 0.0], [0.0, -1.0, 0.0, 2.0]],
    ],
    "meta": {"note": "A_k = -I; mu_xd = -(mu_x - xi*)"},
}


def _stable_part(rep):
    d = rep.to_dict()
    d.pop("timings")
    return d


def test_hand_written_model_file_verifies_like_the_package_writer(tmp_path):
    path = tmp_path / "hand.json"
    path.write_text(json.dumps(HAND_WRITTEN))
    loaded = GMM.load(path)
    direct = GMM(priors=np.array(HAND_WRITTEN["priors"]), means=np.array(HAND_WRITTEN["means"]),
                 covariances=np.array(HAND_WRITTEN["covariances"]),
                 attractor=np.array(HAND_WRITTEN["attractor"]))
    direct.save(tmp_path / "package.json")
    rewritten = GMM.load(tmp_path / "package.json")
    A, b = loaded.linear_systems()
    np.testing.assert_allclose(A, -np.eye(2)[None].repeat(2, 0), atol=TOL_EXACT)
    reps = [verify(m, n_vdot_samples=2_000, n_random_starts=8) for m in (loaded, direct, rewritten)]
    assert reps[0].certified
    assert _stable_part(reps[0]) == _stable_part(reps[1]) == _stable_part(reps[2])


def test_input_errors():
    with pytest.raises(InputError, match="attractor with shape \\(n_dims,\\) for a plain vector"):
        verify(lambda X: -X)
    with pytest.raises(InputError, match=r"margin \(1/time\) as a finite number >= 0"):
        verify(counterexample(), margin=-1.0)
    with pytest.raises(InputError, match=r"attractor with shape \(2,\), got \(3,\)"):
        verify(counterexample(), attractor=np.zeros(3))
    with pytest.raises(InputError, match="field to return shape"):
        demos = synthetic_linear(-np.eye(2), [0.0, 0.0], [[1.0, 1.0]], n_steps=20)
        verify(lambda X: X[:, :1], demos, attractor=np.zeros(2))
    with pytest.raises(InputError, match="Expected a GMM or a callable"):
        verify(42)
