"""Obstacle modulation (simulate.obstacles): Gamma, normals, the paper's E D E^-1, weights,
impenetrability, moving obstacles, and the refusals."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.model.zoo import random_certified
from seds_casadi.simulate.obstacles import (
    Obstacle,
    check_outside,
    min_gamma,
    modulate,
    modulated,
    modulation_matrix,
    rotation_2d,
    rotation_quaternion,
    weights,
)
from seds_casadi.simulate.rollout import rollout
from tests.tolerances import TOL_EXACT

FD_TOL = 1e-6  # central differences of Gamma with step 1e-6: truncation and rounding ~1e-8


def _tilted():
    return Obstacle([2.0, 0.3], [0.5, 0.8], angle=0.6, power=[1, 2], safety=1.2)


def test_gamma_is_one_on_the_boundary_and_grows_outside():
    ob = _tilted()
    B = ob.boundary(50)
    np.testing.assert_allclose(ob.gamma(B), 1.0, atol=TOL_EXACT)
    assert np.all(ob.gamma(ob.center + 1.5 * (B - ob.center)) > 1)
    assert np.all(ob.gamma(ob.center + 0.5 * (B - ob.center)) < 1)
    tip = ob.center + 1.2 * 0.5 * rotation_2d(0.6)[:, 0]  # the first semi-axis, rotated
    assert ob.gamma(tip)[0] == pytest.approx(1.0, abs=TOL_EXACT)


def test_the_normal_is_the_gradient_direction():
    q = np.array([0.9, 0.1, -0.3, 0.2]) / np.sqrt(0.95)
    ob = Obstacle([0.5, -1.0, 2.0], [1.0, 0.6, 1.5], quaternion=q, power=2)
    X = np.random.default_rng(0).normal(size=(20, 3)) * 2 + ob.center
    h = 1e-6
    grad = np.stack([(ob.gamma(X + h * e) - ob.gamma(X - h * e)) / (2 * h) for e in np.eye(3)], 1)
    np.testing.assert_allclose(ob.normal(X), grad / np.linalg.norm(grad, axis=1, keepdims=True),
                               atol=FD_TOL)


def test_the_quaternion_is_scalar_first():
    theta = 0.7
    R = rotation_quaternion([np.cos(theta / 2), 0.0, 0.0, np.sin(theta / 2)])
    np.testing.assert_allclose(R[:2, :2], rotation_2d(theta), atol=TOL_EXACT)
    assert R[2, 2] == pytest.approx(1.0)


@pytest.mark.parametrize("d", [2, 3, 4])
def test_the_closed_form_is_the_papers_E_D_E_inverse(d):
    rng = np.random.default_rng(d)
    ob = Obstacle(rng.normal(size=d), rng.uniform(0.5, 2.0, d), power=2, reactivity=1.7)
    for _ in range(5):
        x = ob.center + rng.normal(size=d) * 3
        v = rng.normal(size=d)
        g, n = ob.gamma(x)[0], ob.normal(x)[0]
        s = 1 / g ** (1 / 1.7)
        expected = modulation_matrix(n, 1 - s, 1 + s) @ v
        np.testing.assert_allclose(modulate(x, v, [ob])[0], expected,
                                   atol=TOL_EXACT * np.linalg.norm(v))


def test_weights_of_one_and_two_obstacles():
    assert np.array_equal(weights(np.array([[3.0], [1.0]])), np.ones((2, 1)))
    W = weights(np.array([[2.0, 4.0], [1.0, 5.0], [1.0, 1.0]]))
    np.testing.assert_allclose(W, [[3 / 4, 1 / 4], [1.0, 0.0], [0.5, 0.5]], atol=TOL_EXACT)
    W3 = weights(np.array([[2.0, 3.0, 5.0]]))
    np.testing.assert_allclose(W3[0], [2 / 3 * 4 / 5, 1 / 3 * 4 / 6, 1 / 5 * 2 / 6])


def test_no_velocity_into_the_boundary_and_none_changed_far_away():
    model = random_certified(3, 2, seed=1)
    obstacles = [_tilted(), Obstacle([-2.0, 1.0], [0.4, 0.4])]
    f = modulated(model, obstacles)
    B = obstacles[0].boundary(40)
    along = np.sum(obstacles[0].normal(B) * f(B), axis=1)
    assert np.abs(along).max() <= TOL_EXACT * np.abs(model.velocity(B)).max()
    far = np.array([[400.0, -300.0]])
    np.testing.assert_allclose(f(far), model.velocity(far), rtol=1e-4)  # Gamma ~ 1e6 there


def test_a_moving_obstacle_is_met_by_the_relative_velocity():
    model = random_certified(2, 2, seed=3)
    ob = Obstacle([1.0, 1.0], [0.5, 0.3], velocity=[0.4, -0.2])
    f = modulated(model, [ob])
    t = 1.5
    B = ob.boundary(30) + ob.velocity * t
    rel = f(B, t) - ob.velocity
    assert np.abs(np.sum(ob.normal(B, t) * rel, axis=1)).max() <= TOL_EXACT * 10
    assert f.time_varying and not modulated(model, [_tilted()]).time_varying


def test_rollouts_go_around_instead_of_through():
    model = random_certified(3, 2, seed=1, attractor=[0.0, 0.0])
    ob = _tilted()
    starts = np.array([[4.0, 0.5], [4.0, 1.0], [3.5, -1.0]])
    plain = rollout(model, starts, attractor=model.attractor)
    assert min(min_gamma(p, [ob]) for p in plain.trajectories) < 1  # the obstacle is in the way
    avoid = rollout(modulated(model, [ob]), starts, attractor=model.attractor)
    assert avoid.converged.all()
    assert min(min_gamma(p, [ob]) for p in avoid.trajectories) > 1


def test_a_rollout_sees_a_moving_obstacle_where_it_is():
    model = random_certified(3, 2, seed=1, attractor=[0.0, 0.0])
    still = rollout(model, [[4.0, 0.5]], attractor=[0.0, 0.0])
    k = int(np.argmin(np.abs(still.trajectories[0][:, 0] - 1.0)))  # where the path meets x = 1
    meet, t_meet = still.trajectories[0][k], still.times[0][k]
    velocity = np.array([0.0, -1.5])
    ob = Obstacle(meet - velocity * t_meet, [0.3, 0.3], velocity=velocity)  # there just then
    assert min_gamma(still.trajectories[0], [ob], still.times[0]) < 1  # unmodulated: it is hit
    result = rollout(modulated(model, [ob]), [[4.0, 0.5]], attractor=[0.0, 0.0])
    assert result.converged.all()
    assert min_gamma(result.trajectories[0], [ob], result.times[0]) > 1


def test_starts_inside_and_moving_targets_are_refused():
    model = random_certified(2, 2, seed=1)
    f = modulated(model, [_tilted()])
    with pytest.raises(InputError, match=r"start \[2.0, 0.3\]: expected outside obstacle #1"):
        rollout(f, [[2.0, 0.3]], attractor=model.attractor)
    with pytest.raises(InputError, match="fixed target with obstacles"):
        rollout(f, [[4.0, 0.5]], attractor=lambda t: model.attractor + t)
    check_outside([[5.0, 5.0]], [_tilted()])


@pytest.mark.parametrize("kwargs, message", [
    ({"center": [0, 0], "axes": [1, 0]}, "axes: expected 2 numbers > 0"),
    ({"center": [0, 0], "axes": [1]}, "axes: expected 2 finite numbers"),
    ({"center": [0, 0], "axes": [1, 1], "safety": 0.9}, "safety: expected a number >= 1"),
    ({"center": [0, 0], "axes": [1, 1], "safety": "big"}, "safety: expected a number >= 1"),
    ({"center": "here", "axes": [1, 1]}, "center: expected a vector of finite numbers"),
    ({"center": [], "axes": []}, "center: expected a vector of finite numbers"),
    ({"center": [0, 0], "axes": [1, 1], "reactivity": 0}, "reactivity: expected a number > 0"),
    ({"center": [0, 0], "axes": [1, 1], "power": 1.5}, "power: expected an integer >= 1"),
    ({"center": [0, 0, 0], "axes": [1, 1, 1], "angle": 0.3}, "angle: expected a finite number "
                                                              "for d = 2"),
    ({"center": [0, 0, 0], "axes": [1, 1, 1], "quaternion": [1, 0, 0, 1]}, "norm 1.41421"),
    ({"center": [0, 0], "axes": [1, 1], "rotation": [[1, 1], [0, 1]]}, "rotation matrix"),
    ({"center": [0, 0], "axes": [1, 1], "angle": 0.1, "rotation": np.eye(2)}, "at most one"),
])
def test_bad_obstacles_are_refused(kwargs, message):
    with pytest.raises(InputError, match=message):
        Obstacle(**kwargs)


def test_dimensions_must_agree():
    with pytest.raises(InputError, match="expected the field's dimension 2"):
        modulated(random_certified(2, 2, seed=1), [Obstacle([0, 0, 0], [1, 1, 1])])


def _linear(rates):
    """``f(x) = -diag(rates) x``: the target at the origin, lateral contraction ``rates[1]``."""
    return lambda X: -np.asarray(X, float) * np.asarray(rates, float)


def test_a_boundary_point_facing_the_flow_is_a_saddle_or_a_trap():
    """docs/theory.md 9: where f points into the boundary the modulated field stops. If f
    spreads around the obstacle there (lateral rate * radius < speed) the point is a saddle and
    a start off the axis slides past; if f contracts onto its streamline faster, the point
    attracts and the rollout stops on the obstacle."""
    ob = Obstacle([3.0, 0.0], [1.0, 1.0])  # the front point (4, 0) meets the flow at speed 4
    for rate, reaches in ((0.5, True), (10.0, False)):
        res = rollout(modulated(_linear([1.0, rate]), [ob]), [[6.0, 0.3]], attractor=[0.0, 0.0],
                      dt=0.01, max_time=15.0)
        assert bool(res.converged[0]) is reaches, rate
        end = res.trajectories[0][-1]
        if not reaches:
            assert ob.gamma(end)[0] == pytest.approx(1.0, abs=1e-6)  # stopped on the boundary
            np.testing.assert_allclose(end, [4.0, 0.0], atol=1e-6)  # at the front point
