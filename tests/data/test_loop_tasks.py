"""Random loop tasks (data.loop_tasks): deterministic, at rest at both ends, one crossing."""

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.loop_tasks import (
    DURATION_RANGE,
    N_DEMOS_RANGE,
    SIZE_RANGE,
    TIMINGS,
    crossing_count,
    random_loop_spec,
    random_loop_task,
    timing_profile,
)

SEEDS = range(6)


def _in_plane(demos, demo):
    """A demo's positions relative to the target, in the loop's plane, (n, 2)."""
    return (demo.positions - demos.target) @ np.array(demos.meta["plane"]).T


def test_one_seed_is_one_task_and_another_seed_another():
    a, b = random_loop_task(7), random_loop_task(7)
    assert len(a.demos) == len(b.demos)
    for x, y in zip(a.demos, b.demos, strict=True):
        np.testing.assert_array_equal(x.positions, y.positions)
        np.testing.assert_array_equal(x.velocities, y.velocities)
        np.testing.assert_array_equal(x.times, y.times)
    assert a.meta == b.meta
    c = random_loop_task(8)
    assert c.meta["size"] != a.meta["size"]


@pytest.mark.parametrize("n_dims", [2, 3])
def test_every_clean_path_crosses_itself_exactly_once(n_dims):
    for seed in SEEDS:
        demos = random_loop_task(seed, n_dims=n_dims, noise=False)
        assert demos.n_dims == n_dims
        for demo in demos.demos:
            assert crossing_count(_in_plane(demos, demo)) == 1, seed


def test_sizes_durations_and_counts_are_in_their_ranges():
    sizes, durations = [], []
    for seed in range(16):
        spec = random_loop_spec(seed)
        demos = random_loop_task(seed, noise=False)
        assert N_DEMOS_RANGE[0] <= len(demos.demos) <= N_DEMOS_RANGE[1]
        assert spec.timing in TIMINGS
        for demo, size, duration in zip(demos.demos, demos.meta["sizes"], demos.meta["durations"],
                                        strict=True):
            extent = np.max(pdist(demo.positions))
            assert extent == pytest.approx(size, rel=0.02)  # the size is the path's diameter
            assert demo.times[-1] - demo.times[0] == pytest.approx(duration)
            sizes.append(size)
            durations.append(duration)
    assert SIZE_RANGE[0] <= min(sizes) and max(sizes) <= SIZE_RANGE[1]
    assert DURATION_RANGE[0] <= min(durations) and max(durations) <= DURATION_RANGE[1]
    # log-uniform draws: both decades of the size and of the duration are used
    assert min(sizes) < 0.05 and max(sizes) > 0.3
    assert min(durations) < 1.5 and max(durations) > 4.0


def test_path_lengths_are_the_clean_arc_lengths():
    demos = random_loop_task(3, noise=False)
    for demo, length in zip(demos.demos, demos.meta["path_lengths"], strict=True):
        arc = np.sum(np.linalg.norm(np.diff(demo.positions, axis=0), axis=1))
        assert arc == pytest.approx(length, rel=1e-3)
    assert demos.meta["path_length"] == pytest.approx(np.mean(demos.meta["path_lengths"]))


@pytest.mark.parametrize("timing", TIMINGS)
def test_timings_start_and_end_at_rest(timing):
    tau = np.linspace(0.0, 1.0, 20001)
    s = timing_profile(tau, timing, accel_share=0.2)
    speed = np.gradient(s, tau)
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0)
    assert np.all(np.diff(s) >= 0)
    assert abs(speed[0]) < 1e-3 and abs(speed[-1]) < 1e-3
    assert speed.max() > 1.0  # the speed does rise in between


def test_demos_start_and_end_at_rest_and_end_at_the_target():
    for seed in SEEDS:
        clean = random_loop_task(seed, noise=False)
        noisy = random_loop_task(seed)
        for c, n in zip(clean.demos, noisy.demos, strict=True):
            speed = np.linalg.norm(c.velocities, axis=1)
            # one sample step of a start from rest: at most a few percent of the peak speed
            assert speed[0] < 0.05 * speed.max() and speed[-1] < 0.05 * speed.max()
            np.testing.assert_allclose(c.positions[-1], clean.target, atol=1e-12)
            assert np.linalg.norm(n.positions[-1] - noisy.target) < 6 * noisy.meta["noise"]
        np.testing.assert_array_equal(clean.target, noisy.target)


def test_noise_is_measurement_noise_of_the_stated_size():
    clean, noisy = random_loop_task(5, noise=False), random_loop_task(5)
    residual = np.vstack([n.positions - c.positions for c, n in zip(clean.demos, noisy.demos,
                                                                      strict=True)])
    assert np.std(residual) == pytest.approx(noisy.meta["noise"], rel=0.15)
    assert clean.meta["noise"] == 0.0
    rel = noisy.meta["noise"] / noisy.meta["size"]
    assert 1e-4 <= rel <= 1e-3


def test_demos_of_a_task_vary_but_share_the_target():
    demos = random_loop_task(11, noise=False)
    starts = np.array([d.positions[0] for d in demos.demos])
    assert np.all(np.ptp(starts, axis=0) > 0)
    assert len(set(demos.meta["durations"])) == len(demos.demos)


def test_3d_tasks_lie_near_their_plane_and_bulge_out_of_it():
    demos = random_loop_task(4, n_dims=3, noise=False)
    plane = np.array(demos.meta["plane"])
    np.testing.assert_allclose(plane @ plane.T, np.eye(2), atol=1e-12)
    normal = np.cross(plane[0], plane[1])
    out = np.concatenate([(d.positions - demos.target) @ normal for d in demos.demos])
    assert 0 < np.max(np.abs(out)) <= 0.1 * max(demos.meta["sizes"]) + 1e-12


def test_crossing_count_counts_proper_crossings():
    figure_eight = np.array([[0, 0], [1, 1], [1, 0], [0, 1]], float)
    assert crossing_count(figure_eight) == 1
    assert crossing_count(np.array([[0, 0], [1, 0], [2, 0], [3, 0]], float)) == 0
    t = np.linspace(0, 4 * np.pi, 400)
    assert crossing_count(np.column_stack([np.cos(t) * (1 + t), np.sin(t) * (1 + t)])) == 0  # spiral


def test_bad_arguments_are_refused():
    with pytest.raises(InputError, match="n_dims 2 or 3"):
        random_loop_spec(0, n_dims=4)
    with pytest.raises(InputError, match="timing"):
        timing_profile(np.zeros(3), "linear")
