"""Synthetic demonstrations from known globally stable systems (tests and examples)."""

from __future__ import annotations

import numpy as np

from ._checks import as_array
from .data import Demo, Demos
from .exceptions import InputError


def synthetic_linear(A, target, starts, dt: float = 0.01, n_steps: int = 200,
                     noise: float = 0.0, random_state: int | None = 0) -> Demos:
    """Demos of ``xidot = A (xi - target)``, integrated exactly (matrix exponential).

    Parameters
    ----------
    A : array_like, shape (n_dims, n_dims)
    target : array_like, shape (n_dims,)
    starts : array_like, shape (n_demos, n_dims)
    noise : float
        Standard deviation of Gaussian noise added to the velocities.
    """
    from scipy.linalg import expm

    A = as_array("A", A, 2, "(n_dims, n_dims)")
    target = as_array("target", target, 1, "(n_dims,)")
    starts = as_array("starts", starts, 2, "(n_demos, n_dims)")
    d = target.shape[0]
    if A.shape != (d, d) or starts.shape[1] != d:
        raise InputError(f"Expected A ({d}, {d}) and starts (n_demos, {d}), got {A.shape}, {starts.shape}")
    rng = np.random.default_rng(random_state)
    step = expm(A * dt)
    t = dt * np.arange(n_steps)
    demos = []
    for x0 in starts:
        e = np.empty((n_steps, d))
        e[0] = x0 - target
        for i in range(1, n_steps):
            e[i] = step @ e[i - 1]
        vel = e @ A.T + noise * rng.standard_normal((n_steps, d))
        demos.append(Demo(e + target, vel, t))
    return Demos(tuple(demos), target, "synthetic_linear", {"A": A.tolist(), "noise": noise})


def curl_field(X, target, rate: float = 1.0, max_angle: float = 1.2, radius: float = 1.0) -> np.ndarray:
    """A nonlinear globally stable field: ``-rate R(theta(r)) (xi - target)`` in the first two axes.

    The rotation angle ``theta(r) = max_angle * r^2 / (r^2 + radius^2)`` stays below
    ``pi/2``, so ``Vdot = -rate cos(theta) |xi - target|^2 < 0``: trajectories curve but converge.

    Parameters
    ----------
    X : ndarray, shape (n_samples, n_dims)

    Returns
    -------
    Xd : ndarray, shape (n_samples, n_dims)
    """
    E = np.asarray(X, float) - target
    r2 = np.sum(E * E, axis=1)
    theta = max_angle * r2 / (r2 + radius**2)
    out = -rate * E
    if E.shape[1] >= 2:
        c, s = np.cos(theta), np.sin(theta)
        out[:, 0] = -rate * (c * E[:, 0] - s * E[:, 1])
        out[:, 1] = -rate * (s * E[:, 0] + c * E[:, 1])
    return out


def synthetic_nonlinear(starts, target=None, dt: float = 0.01, n_steps: int = 400,
                        noise: float = 0.0, random_state: int | None = 0, **field_kwargs) -> Demos:
    """Demos of :func:`curl_field`, integrated with RK4 at step ``dt``.

    Parameters
    ----------
    starts : array_like, shape (n_demos, n_dims)
    target : array_like, shape (n_dims,), optional
        Defaults to the origin.
    """
    starts = as_array("starts", starts, 2, "(n_demos, n_dims)")
    target = np.zeros(starts.shape[1]) if target is None else as_array("target", target, 1, "(n_dims,)")
    rng = np.random.default_rng(random_state)

    def f(x):
        return curl_field(x, target, **field_kwargs)

    x = starts.copy()
    traj = np.empty((n_steps, *x.shape))
    for i in range(n_steps):
        traj[i] = x
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    t = dt * np.arange(n_steps)
    demos = []
    for j in range(starts.shape[0]):
        vel = f(traj[:, j]) + noise * rng.standard_normal(traj[:, j].shape)
        demos.append(Demo(traj[:, j], vel, t))
    return Demos(tuple(demos), target, "synthetic_nonlinear", {"noise": noise})
