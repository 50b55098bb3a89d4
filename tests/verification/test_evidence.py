"""Sampled evidence: Vdot samples, equilibria, speed spikes."""

import numpy as np

from seds_casadi.data.demos import Demos
from seds_casadi.model.gmm import GMM
from seds_casadi.verification.verdict import VERDICT_CERTIFIED
from seds_casadi.verification.verify import verify


def test_spurious_equilibrium_is_found_and_located():
    # 1-D: equilibria at 0 (the target, stable), 2 (unstable) and 3 (stable), inside the
    # sample box [-2, 4] (data [0, 2] enlarged 3x)
    def f(X):
        x = X[:, :1]
        return -x * (x - 2.0) * (x - 3.0) / 8.0

    demos = Demos.from_positions([np.linspace(2.0, 0.0, 50)[:, None]], target=[0.0])
    rep = verify(f, demos, attractor=np.zeros(1), n_vdot_samples=1_000, n_random_starts=16)
    locs = sorted(e["location"][0] for e in rep.spurious_equilibria)
    np.testing.assert_allclose(locs, [2.0, 3.0], atol=1e-8)
    types = {round(e["location"][0]): e["type"] for e in rep.spurious_equilibria}
    assert types == {2: "unstable", 3: "stable"}
    assert not next(c for c in rep.checks if c.name == "spurious_equilibria").passed


# ------------------------------------------------------------- pathologies the certificate misses
def _line_demos(starts, n_steps=60):
    from seds_casadi.data.synthetic import synthetic_linear

    return synthetic_linear(-np.eye(2), np.zeros(2), np.asarray(starts, float), dt=0.05,
                            n_steps=n_steps, random_state=0)


def test_certified_model_racing_between_training_points_is_flagged():
    demos = _line_demos([[1.0, 0.0], [0.0, 1.0]])
    p = demos.demos[0].positions
    c = 0.5 * (p[10] + p[11])  # between two consecutive training samples
    sx_wide, sx_thin = np.eye(2), 1e-6 * np.eye(2)

    def comp(A, sx):
        return np.block([[sx, (A @ sx).T], [A @ sx, A @ sx @ A.T + 1e-3 * np.eye(2)]])

    A1, A2 = -np.eye(2), -50.0 * np.eye(2)
    model = GMM([0.999, 0.001], [np.r_[0.5, 0.5, -0.5, -0.5], np.r_[c, A2 @ c]],
                [comp(A1, sx_wide), comp(A2, sx_thin)], np.zeros(2))
    rep = verify(model, demos, n_vdot_samples=2_000, n_random_starts=4)
    assert rep.certified
    assert rep.speed_check["flagged"] and rep.speed_check["ratio"] > 3
    assert rep.speed_check["where"] == "between training points"
    assert rep.statement.startswith(VERDICT_CERTIFIED + "; warning: speed")
    plain = verify(GMM([1.0], [np.r_[0.5, 0.5, -0.5, -0.5]], [comp(A1, sx_wide)], np.zeros(2)),
                   demos, n_vdot_samples=2_000, n_random_starts=4)
    assert not plain.speed_check["flagged"] and plain.statement == VERDICT_CERTIFIED


def test_stable_false_equilibrium_close_to_the_target_is_found():
    demos = _line_demos([[1.0, 0.0], [0.0, 1.0], [-0.7, 0.7]])
    x_false = np.array([0.004, 0.0])  # 4e-3 of the extent: inside the rollouts' 1% tolerance

    def field(X):
        w = np.exp(-np.sum((X - x_false) ** 2, axis=1, keepdims=True) / (2 * 0.001**2))
        return -(X - x_false) * w - X * (1 - w)

    rep = verify(field, demos, attractor=np.zeros(2), n_vdot_samples=2_000, n_random_starts=8)
    assert rep.rollouts["demo_converged"] >= 1  # it passes for convergence at 1% of the extent
    found = [e for e in rep.spurious_equilibria if np.linalg.norm(np.array(e["location"]) - x_false) < 1e-6]
    assert found and found[0]["type"] == "stable"
    assert "spurious_equilibria" in {c.name for c in rep.failed_checks}


def test_far_spheres_have_independent_directions():
    from seds_casadi.verification.evidence import sphere_samples

    a = sphere_samples(np.zeros(2), 1.0, 64, 101)
    b = sphere_samples(np.zeros(2), 1.0, 64, 202)
    angle_gap = np.abs(np.arctan2(a[:, 1], a[:, 0]) - np.arctan2(b[:, 1], b[:, 0])).min()
    assert angle_gap > 1e-6
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0)
    c = sphere_samples(np.zeros(4), 2.0, 64, 101)
    d = sphere_samples(np.zeros(4), 2.0, 64, 202)
    assert np.abs(c - d).max() > 0.1
