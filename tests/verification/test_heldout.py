"""The held-out protocol's scores and classic DTW."""

import numpy as np
import pytest
import similaritymeasures

from seds_casadi.data.demos import Demo, Demos
from seds_casadi.data.lasa import lasa_single_names, load_lasa, protocol_p2
from seds_casadi.verification.heldout import euler_paths, heldout_scores
from seds_casadi.verification.measures import dtw_distance
from tests.tolerances import TOL_EXACT


@pytest.mark.parametrize("n, m", [(1, 1), (1, 6), (6, 1), (7, 13), (40, 31)])
def test_dtw_equals_the_reference_double_loop(n, m):
    rng = np.random.default_rng(n * 100 + m)
    a, b = rng.normal(size=(n, 2)).cumsum(0), rng.normal(size=(m, 2)).cumsum(0)
    assert dtw_distance(a, b) == pytest.approx(similaritymeasures.dtw(a, b)[0], rel=TOL_EXACT)


def test_dtw_of_a_curve_with_itself_is_zero_and_repeats_cost_nothing():
    a = np.column_stack([np.linspace(0, 1, 20), np.linspace(0, 2, 20) ** 2])
    assert dtw_distance(a, a) == 0.0
    assert dtw_distance(np.repeat(a, 3, axis=0), a) == 0.0


def test_euler_paths_stop_below_the_speed_and_keep_the_start():
    paths = euler_paths(lambda X: -X, np.array([[10.0, 0.0], [0.0, 0.05]]), dt=0.1, stop_speed=0.1)
    # |f| = |x| < 0.1 stops: the second start is already slower
    assert paths[1].shape == (1, 2)
    assert np.linalg.norm(paths[0][-1]) < 0.1 <= np.linalg.norm(paths[0][-2])
    np.testing.assert_allclose(paths[0][1], [9.0, 0.0], atol=TOL_EXACT)


def test_euler_paths_end_a_diverging_rollout():
    paths = euler_paths(lambda X: X**3, np.array([[10.0, 0.0]]), dt=1.0, max_steps=50)
    assert np.all(np.isfinite(paths[0])) and len(paths[0]) < 51


def test_heldout_scores_of_the_exact_field():
    t = np.linspace(0.0, 3.0, 301)
    demos = Demos(tuple(Demo(np.outer(np.exp(-t), x0), -np.outer(np.exp(-t), x0), t)
                        for x0 in ([10.0, 5.0], [-8.0, 3.0])), np.zeros(2))
    out = heldout_scores(lambda X: -X, demos, start=0)
    assert out["vrmse_mean"] == pytest.approx(0.0, abs=TOL_EXACT)
    assert out["e_dot_mean"] == pytest.approx(0.0, abs=TOL_EXACT)
    assert all(f < 0.1 for f in out["final_distance"])
    wrong = heldout_scores(lambda X: X @ np.array([[0.0, -1.0], [1.0, 0.0]]).T - X, demos, start=0)
    assert wrong["e_dot_mean"] > 0.1 and wrong["dtwd_mean"] > out["dtwd_mean"]


def test_protocol_p2_splits_four_and_three_every_second_sample():
    assert len(lasa_single_names()) == 26 and not any(n.startswith("Multi") for n in lasa_single_names())
    full = load_lasa("Angle")
    train, test = protocol_p2(full)
    assert len(train.demos) == 4 and len(test.demos) == 3
    np.testing.assert_array_equal(test.demos[0].positions, full.demos[4].positions[::2])
    np.testing.assert_array_equal(train.demos[3].velocities, full.demos[3].velocities[::2])
