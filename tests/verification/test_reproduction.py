"""The reproduction verdict: rollouts from each demo's start and near it."""

import numpy as np
import pytest

from seds_casadi.data.synthetic import synthetic_linear
from seds_casadi.verification.reproduction import (
    perturbed_starts,
    poor_reasons,
    reach_radii,
    reproduction_check,
)
from seds_casadi.verification.tolerances import REPRO_DTW_REL, REPRO_PERTURB_REL
from seds_casadi.verification.verify import verify
from tests.tolerances import TOL_EXACT

A = np.array([[-2.0, 1.0], [-1.0, -2.0]])


def _demos():
    return synthetic_linear(A, [0.0, 0.0], [[3.0, 1.0], [-2.0, 2.5]], dt=0.01, n_steps=400)


def _row(**changes):
    row = {"reached": True, "dtw_rel": 0.01, "perturbed_reached": 4, "n_perturbed": 4}
    return {**row, **changes}


def test_poor_reasons_is_pure_and_names_each_failure():
    assert poor_reasons(_row()) == []
    assert "does not reach" in poor_reasons(_row(reached=False))[0]
    assert "DTW" in poor_reasons(_row(dtw_rel=2 * REPRO_DTW_REL))[0]
    assert "1 of 4 nearby" in poor_reasons(_row(perturbed_reached=3))[0]
    assert len(poor_reasons(_row(reached=False, dtw_rel=1.0, perturbed_reached=0))) == 3


def test_perturbed_starts_move_only_the_positions_by_the_radius():
    s = perturbed_starts(np.array([1.0, 2.0, 5.0, 6.0]), 2, 0.3, 5, seed=1)
    np.testing.assert_allclose(np.linalg.norm(s[:, :2] - [1.0, 2.0], axis=1), 0.3, atol=TOL_EXACT)
    np.testing.assert_array_equal(s[:, 2:], np.tile([5.0, 6.0], (5, 1)))


def test_reach_radius_allows_for_a_demo_cut_short():
    demos = synthetic_linear(A, [0.0, 0.0], [[3.0, 1.0]], dt=0.01, n_steps=50)
    end = np.linalg.norm(demos.demos[0].positions[-1])
    assert reach_radii(demos, 2, 0.1) == pytest.approx([0.1 + end])


def test_the_true_field_reproduces_and_a_wrong_one_is_named():
    demos = _demos()
    good = reproduction_check(lambda X: X @ A.T, demos, np.zeros(2), 3.2)
    assert good["ok"] and good["poor"] == [] and all(r["dtw_rel"] < 0.01 for r in good["demos"])
    # stable, but ten times too slow: it crawls and does not reach the target in time
    slow = reproduction_check(lambda X: 0.1 * X @ A.T, demos, np.zeros(2), 3.2)
    assert not slow["ok"] and slow["poor"] == [0, 1]
    assert all(not r["reached"] for r in slow["demos"])


def test_verify_reports_poor_reproduction_of_a_certified_model_in_its_statement():
    from seds_casadi.model.gmm import GMM

    demos = _demos()
    # one component, A = A / 10: certified (A + A^T < 0), but it crawls
    slow = GMM(np.ones(1), np.zeros((1, 4)),
               np.block([[np.eye(2), (0.1 * A).T], [0.1 * A, np.eye(2)]])[None] * 1.0,
               np.zeros(2))
    rep = verify(slow, demos, n_vdot_samples=400, n_random_starts=4)
    assert rep.certified and rep.reproduces is False and rep.poor_demos == [0, 1]
    assert "reproduction poor on demos 0, 1" in rep.statement
    assert any(line.startswith("certified; reproduction poor on demos 0, 1") for line in rep.quality_lines)
    assert rep.to_dict()["reproduces"] is False
    assert REPRO_PERTURB_REL > 0
